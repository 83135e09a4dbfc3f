# aclm_sim_hal: the MuJoCo backend of RobotHal, models, scene builder, rendering.
aclm_library(NAME aclm_sim_hal DEPS Eigen3::Eigen aclm_hal mujoco::mujoco)

# The motor-driver emulator (aclm-motor-emulator), from the SocketCAN issue.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/emulator/CMakeLists.txt)
  add_subdirectory(emulator)
endif()
