# Tests of the SocketCAN backend (hal/can) and the motor-driver emulator core.
aclm_gtest(NAME can_codec_test
  SOURCES mit_codec_test.cc imu_frame_test.cc bus_map_test.cc
  LIBS aclm_hal_can)

aclm_gtest(NAME can_backend_test
  SOURCES can_backend_test.cc
  LIBS aclm_hal_can aclm_motor_emulator_core)
