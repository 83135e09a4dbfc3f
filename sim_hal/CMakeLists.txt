# aclm_sim_hal: the MuJoCo backend of RobotHal, models, scene builder, rendering.
aclm_library(NAME aclm_sim_hal DEPS Eigen3::Eigen aclm_hal mujoco::mujoco)

if(TARGET aclm_sim_hal)
  get_target_property(aclm_sim_hal_type aclm_sim_hal TYPE)
  if(NOT aclm_sim_hal_type STREQUAL "INTERFACE_LIBRARY")
    # Where the shipped models live (used when ACLM_SOURCE_DIR is not set at run time).
    target_compile_definitions(aclm_sim_hal PRIVATE
      ACLM_SIM_HAL_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
    # Headless offscreen rendering through OSMesa (libosmesa6-dev), optional.
    find_library(ACLM_OSMESA_LIBRARY OSMesa)
    find_path(ACLM_OSMESA_INCLUDE_DIR GL/osmesa.h)
    if(ACLM_OSMESA_LIBRARY AND ACLM_OSMESA_INCLUDE_DIR)
      target_compile_definitions(aclm_sim_hal PRIVATE ACLM_HAVE_OSMESA=1)
      target_include_directories(aclm_sim_hal SYSTEM PRIVATE ${ACLM_OSMESA_INCLUDE_DIR})
      target_link_libraries(aclm_sim_hal PRIVATE ${ACLM_OSMESA_LIBRARY})
    endif()
    find_package(ZLIB QUIET)
    if(ZLIB_FOUND)
      target_compile_definitions(aclm_sim_hal PRIVATE ACLM_HAVE_ZLIB=1)
      target_link_libraries(aclm_sim_hal PRIVATE ZLIB::ZLIB)
    endif()
  endif()
endif()

# The motor-driver emulator (aclm-motor-emulator), from the SocketCAN issue.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/emulator/CMakeLists.txt)
  add_subdirectory(emulator)
endif()

# aclm-sim-scene: write a scene's MJCF, render it to PNG, time the physics step.
if(TARGET aclm_sim_hal AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tools/sim_scene_tool.cc)
  add_executable(aclm-sim-scene tools/sim_scene_tool.cc)
  target_link_libraries(aclm-sim-scene PRIVATE aclm_sim_hal aclm_warnings)
endif()
