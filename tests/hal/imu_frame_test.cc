// IMU-on-CAN frames: hand-computed bytes, round trip, validity checks.
#include "aclm/hal/can/imu_frame.h"

#include <gtest/gtest.h>

#include <cmath>

namespace aclm::hal::can {
namespace {

TEST(ImuFrame, HandComputedBytes) {
  ImuState s;
  s.quat_wxyz = {1.0, 0.0, -0.5, 0.0};
  s.gyro = {0.1, -0.2, 32.767};
  s.accel = {0.0, 0.0, 9.81};
  s.seq = 0x12345;  // sent modulo 2^16 → 0x2345
  std::uint8_t q[8], g[8], a[8];
  EncodeImuPart(ImuPart::kQuat, s, q);
  EncodeImuPart(ImuPart::kGyro, s, g);
  EncodeImuPart(ImuPart::kAccel, s, a);
  // w 1 → 32767 = 0x7FFF; y −0.5 → round(−16383.5) = −16384 = 0xC000.
  const std::uint8_t eq[8] = {0x7F, 0xFF, 0x00, 0x00, 0xC0, 0x00, 0x00, 0x00};
  // 0.1 → 100 = 0x0064; −0.2 → −200 = 0xFF38; 32.767 → 32767 = 0x7FFF; seq 0x2345.
  const std::uint8_t eg[8] = {0x00, 0x64, 0xFF, 0x38, 0x7F, 0xFF, 0x23, 0x45};
  // 9.81 / 0.005 = 1962 = 0x07AA.
  const std::uint8_t ea[8] = {0x00, 0x00, 0x00, 0x00, 0x07, 0xAA, 0x23, 0x45};
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(q[i], eq[i]) << i;
    EXPECT_EQ(g[i], eg[i]) << i;
    EXPECT_EQ(a[i], ea[i]) << i;
  }
}

TEST(ImuFrame, RoundTripAndRenormalise) {
  ImuState s;
  const double h = std::sqrt(0.5);
  s.quat_wxyz = {h, 0.0, 0.0, h};  // yaw 90°
  s.gyro = {1.0, -2.0, 3.0};
  s.accel = {-1.0, 2.0, 9.81};
  s.seq = 77;
  ImuAssembly a;
  for (int p = 0; p < kImuReplyFrames; ++p) {
    std::uint8_t d[8];
    EncodeImuPart(static_cast<ImuPart>(p), s, d);
    ASSERT_TRUE(DecodeImuPart(static_cast<ImuPart>(p), d, 8, &a));
  }
  ImuState out;
  ASSERT_EQ(FinishImu(a, &out), ImuDecodeStatus::kOk);
  EXPECT_TRUE(out.valid);
  EXPECT_EQ(out.seq, 77u);
  double n = 0;
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(out.quat_wxyz[i], s.quat_wxyz[i], 1e-4);
    n += out.quat_wxyz[i] * out.quat_wxyz[i];
  }
  EXPECT_NEAR(n, 1.0, 1e-12);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(out.gyro[i], s.gyro[i], kGyroLsb / 2 + 1e-12);
    EXPECT_NEAR(out.accel[i], s.accel[i], kAccelLsb / 2 + 1e-12);
  }
}

TEST(ImuFrame, IncompleteMismatchedOrBadQuaternionRefused) {
  ImuState s;
  s.seq = 5;
  std::uint8_t q[8], g[8], acc[8];
  EncodeImuPart(ImuPart::kQuat, s, q);
  EncodeImuPart(ImuPart::kGyro, s, g);
  EncodeImuPart(ImuPart::kAccel, s, acc);
  ImuAssembly a;
  ASSERT_TRUE(DecodeImuPart(ImuPart::kQuat, q, 8, &a));
  ASSERT_TRUE(DecodeImuPart(ImuPart::kGyro, g, 8, &a));
  ImuState out;
  EXPECT_EQ(FinishImu(a, &out), ImuDecodeStatus::kIncomplete);
  EXPECT_FALSE(DecodeImuPart(ImuPart::kAccel, acc, 6, &a));  // wrong length
  acc[7] = 6;                                                // seq 6 ≠ 5
  ASSERT_TRUE(DecodeImuPart(ImuPart::kAccel, acc, 8, &a));
  EXPECT_EQ(FinishImu(a, &out), ImuDecodeStatus::kSeqMismatch);
  acc[7] = 5;
  ASSERT_TRUE(DecodeImuPart(ImuPart::kAccel, acc, 8, &a));
  const std::uint8_t bad_q[8] = {0x40, 0x00, 0, 0, 0, 0, 0, 0};  // norm 0.5
  ASSERT_TRUE(DecodeImuPart(ImuPart::kQuat, bad_q, 8, &a));
  EXPECT_EQ(FinishImu(a, &out), ImuDecodeStatus::kBadQuaternion);
}

TEST(ImuFrame, ClampsOutOfRangeAndNonFinite) {
  EXPECT_EQ(ToFixed16(1000.0, kGyroLsb), 32767);
  EXPECT_EQ(ToFixed16(-1000.0, kGyroLsb), -32767);
  EXPECT_EQ(ToFixed16(std::nan(""), kGyroLsb), 0);
}

}  // namespace
}  // namespace aclm::hal::can
