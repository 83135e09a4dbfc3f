add_subdirectory(base)

# aclm_hal: the RobotHal interface and its types, header-only.
add_library(aclm_hal INTERFACE)
target_include_directories(aclm_hal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(aclm_hal INTERFACE aclm_base)

# aclm_hal_can: the SocketCAN backend (hal/can/).
if(NOT ACLM_CROSS_SUBSET AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/can/CMakeLists.txt)
  add_subdirectory(can)
endif()
