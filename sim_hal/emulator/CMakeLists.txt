# The motor-driver emulator: a core library (the per-frame responder with a motor-and-inertia
# model and fault injection, usable over any CanTransport — SocketCAN or the socketpair test
# transport) and the `aclm-motor-emulator` binary that serves it on (v)CAN interfaces.
# No MuJoCo, no LCM: the binary is copied into the qemu initramfs for the vcan tests.
add_library(aclm_motor_emulator_core STATIC src/motor_emulator.cc)
target_include_directories(aclm_motor_emulator_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(aclm_motor_emulator_core PUBLIC aclm_hal_can PRIVATE aclm_warnings)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cc)
  # The CAN config loader comes from aclm_config (firmware/src/config; no MuJoCo, no LCM).
  add_executable(aclm-motor-emulator src/main.cc)
  target_link_libraries(aclm-motor-emulator PRIVATE aclm_motor_emulator_core aclm_config CLI11::CLI11 aclm_warnings)
  set_target_properties(aclm-motor-emulator PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
  # --robot NAME looks in config/can/ next to the binary.
  add_custom_command(TARGET aclm-motor-emulator POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${PROJECT_SOURCE_DIR}/firmware/config/can
            ${PROJECT_BINARY_DIR}/config/can)
endif()
