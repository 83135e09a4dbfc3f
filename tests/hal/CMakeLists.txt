# Tests of the SocketCAN backend (hal/can) and the motor-driver emulator core.
aclm_gtest(NAME can_codec_test
  SOURCES mit_codec_test.cc imu_frame_test.cc bus_map_test.cc
  LIBS aclm_hal_can)

aclm_gtest(NAME can_backend_test
  SOURCES can_backend_test.cc motor_emulator_test.cc can_clock_test.cc
  LIBS aclm_hal_can aclm_motor_emulator_core)

# The TOML loader of firmware/config/can (aclm_config: no need for the whole aclm_firmware
# library and its MuJoCo/LCM dependencies).
aclm_gtest(NAME can_config_test
  SOURCES can_config_test.cc
  LIBS aclm_config)

# Real SocketCAN (vcan) cases: a plain executable (not discovered on the host, which has no
# AF_CAN); tests/vcan runs it inside the qemu VM. Every case skips cleanly without AF_CAN.
add_executable(can_vcan_test can_vcan_test.cc)
target_link_libraries(can_vcan_test PRIVATE aclm_hal_can aclm_motor_emulator_core aclm_alloc_guard
                      GTest::gtest_main aclm_warnings)

# Smoke run of `aclm bench can` (Release only; times nothing, checks the rows appear).
if(ACLM_RELEASE_BUILD AND NOT ACLM_CROSS_SUBSET)
  add_test(NAME bench_can_smoke
    COMMAND $<TARGET_FILE:aclm> bench can --ticks 200 --json ${CMAKE_CURRENT_BINARY_DIR}/bench_can.json)
  set_tests_properties(bench_can_smoke PROPERTIES LABELS bench TIMEOUT 120
    PASS_REGULAR_EXPRESSION "can_send.*\n.*can_collect.*\n.*can_tick")
endif()
