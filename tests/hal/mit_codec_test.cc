// MIT-Cheetah codec: bit-exactness against hand-computed frames, clamping, NaN refusal,
// round trip within 1 LSB, special frames.
#include "aclm/hal/can/mit_codec.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <random>

namespace aclm::hal::can {
namespace {

// The MIT default ranges with a ±18 N·m motor (FACTS.md).
MotorRange Mit18() { return MotorRange{-12.5, 12.5, -65.0, 65.0, 0.0, 500.0, 0.0, 5.0, -18.0, 18.0}; }

using Bytes8 = std::array<std::uint8_t, 8>;

Bytes8 Encode(const JointCommand& c, CodecStatus* st = nullptr) {
  Bytes8 out;
  out.fill(0xAA);
  std::uint8_t len = 0;
  const CodecStatus s = DefaultMitCodec().EncodeCommand(Mit18(), c, out.data(), &len);
  if (st != nullptr) *st = s;
  if (s == CodecStatus::kOk || s == CodecStatus::kClamped) {
    EXPECT_EQ(len, 8);
  }
  return out;
}

TEST(MitCodec, ZeroCommandHandComputed) {
  // p = ⌊12.5·65535/25⌋ = 32767 = 0x7FFF; v = ⌊65·4095/130⌋ = 2047 = 0x7FF; kp = kd = 0;
  // τ = ⌊18·4095/36⌋ = 2047 = 0x7FF.
  CodecStatus s;
  const Bytes8 b = Encode(JointCommand{0.0, 0.0, 0.0, 0.0, 0.0}, &s);
  EXPECT_EQ(s, CodecStatus::kOk);
  const Bytes8 expected{0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x07, 0xFF};
  EXPECT_EQ(b, expected);
}

TEST(MitCodec, CommandHandComputed) {
  // q 1.0 → ⌊13.5·65535/25⌋ = 35388 = 0x8A3C; dq −2 → ⌊63·4095/130⌋ = 1984 = 0x7C0;
  // kp 100 → ⌊100·4095/500⌋ = 819 = 0x333; kd 1.5 → ⌊1.5·4095/5⌋ = 1228 = 0x4CC;
  // τ 3 → ⌊21·4095/36⌋ = 2388 = 0x954.
  const Bytes8 b = Encode(JointCommand{1.0, -2.0, 100.0, 1.5, 3.0});
  const Bytes8 expected{0x8A, 0x3C, 0x7C, 0x03, 0x33, 0x4C, 0xC9, 0x54};
  EXPECT_EQ(b, expected);
  JointCommand d;
  ASSERT_EQ(DefaultMitCodec().DecodeCommand(Mit18(), b.data(), 8, &d), CodecStatus::kOk);
  EXPECT_NEAR(d.q_des, 1.0, 25.0 / 65535.0);
  EXPECT_NEAR(d.dq_des, -2.0, 130.0 / 4095.0);
  EXPECT_NEAR(d.kp, 100.0, 500.0 / 4095.0);
  EXPECT_NEAR(d.kd, 1.5, 5.0 / 4095.0);
  EXPECT_NEAR(d.tau_ff, 3.0, 36.0 / 4095.0);
}

TEST(MitCodec, ReplyHandComputed) {
  // id 3; q −1 → ⌊11.5·65535/25⌋ = 30146 = 0x75C2; dq 0.5 → ⌊65.5·4095/130⌋ = 2063 = 0x80F;
  // τ −2 → ⌊16·4095/36⌋ = 1820 = 0x71C.
  std::array<std::uint8_t, 8> out{};
  std::uint8_t len = 0;
  ASSERT_EQ(DefaultMitCodec().EncodeReply(Mit18(), MotorReply{3, -1.0, 0.5, -2.0}, out.data(), &len),
            CodecStatus::kOk);
  EXPECT_EQ(len, 6);
  const std::array<std::uint8_t, 6> expected{0x03, 0x75, 0xC2, 0x80, 0xF7, 0x1C};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(out[static_cast<std::size_t>(i)], expected[static_cast<std::size_t>(i)]) << i;
  MotorReply r;
  ASSERT_EQ(DefaultMitCodec().DecodeReply(Mit18(), expected.data(), 6, &r), CodecStatus::kOk);
  EXPECT_EQ(r.motor_id, 3);
  EXPECT_DOUBLE_EQ(r.q, 30146.0 * 25.0 / 65535.0 - 12.5);
  EXPECT_DOUBLE_EQ(r.dq, 2063.0 * 130.0 / 4095.0 - 65.0);
  EXPECT_DOUBLE_EQ(r.tau, 1820.0 * 36.0 / 4095.0 - 18.0);
}

TEST(MitCodec, WrongReplyLengthRefused) {
  const std::array<std::uint8_t, 8> d{};
  MotorReply r;
  EXPECT_EQ(DefaultMitCodec().DecodeReply(Mit18(), d.data(), 5, &r), CodecStatus::kWrongLength);
  EXPECT_EQ(DefaultMitCodec().DecodeReply(Mit18(), d.data(), 8, &r), CodecStatus::kWrongLength);
  JointCommand c;
  EXPECT_EQ(DefaultMitCodec().DecodeCommand(Mit18(), d.data(), 6, &c), CodecStatus::kWrongLength);
}

TEST(MitCodec, SpecialFrames) {
  const std::array<std::pair<SpecialFrame, std::uint8_t>, 3> cases{
      {{SpecialFrame::kEnterMotorMode, 0xFC}, {SpecialFrame::kExitMotorMode, 0xFD}, {SpecialFrame::kSetZero, 0xFE}}};
  for (const auto& [which, last] : cases) {
    Bytes8 b;
    std::uint8_t len = 0;
    DefaultMitCodec().EncodeSpecial(which, b.data(), &len);
    EXPECT_EQ(len, 8);
    const Bytes8 expected{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, last};
    EXPECT_EQ(b, expected);
    SpecialFrame got;
    ASSERT_TRUE(DefaultMitCodec().IsSpecial(b.data(), 8, &got));
    EXPECT_EQ(got, which);
  }
  const Bytes8 not_special{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFB};
  SpecialFrame got;
  EXPECT_FALSE(DefaultMitCodec().IsSpecial(not_special.data(), 8, &got));
}

TEST(MitCodec, CommandAtTopOfEveryRangeIsNeverASpecialFrame) {
  // p, v, kp, kd at max and τ = 17.98 → ⌊35.98·4095/36⌋ = 4092 = 0xFFC: the bytes would read
  // FF FF FF FF FF FF FF FC, the enter-motor-mode frame.
  CodecStatus s;
  const Bytes8 b = Encode(JointCommand{12.5, 65.0, 500.0, 5.0, 17.98}, &s);
  SpecialFrame got;
  EXPECT_FALSE(DefaultMitCodec().IsSpecial(b.data(), 8, &got));
  EXPECT_EQ(b[7], 0xFB);
  EXPECT_EQ(s, CodecStatus::kClamped);
}

TEST(MitCodec, ClampsToRange) {
  CodecStatus s;
  const Bytes8 hi = Encode(JointCommand{100.0, 1000.0, 9000.0, 50.0, 1e6}, &s);
  EXPECT_EQ(s, CodecStatus::kClamped);
  JointCommand d;
  ASSERT_EQ(DefaultMitCodec().DecodeCommand(Mit18(), hi.data(), 8, &d), CodecStatus::kOk);
  EXPECT_DOUBLE_EQ(d.q_des, 12.5);
  EXPECT_DOUBLE_EQ(d.dq_des, 65.0);
  EXPECT_DOUBLE_EQ(d.kp, 500.0);
  EXPECT_DOUBLE_EQ(d.kd, 5.0);
  EXPECT_NEAR(d.tau_ff, 18.0, 36.0 / 4095.0 + 1e-12);  // one LSB down (special-frame guard)
  const Bytes8 lo = Encode(JointCommand{-100.0, -1000.0, -1.0, -1.0, -1e6}, &s);
  EXPECT_EQ(s, CodecStatus::kClamped);
  const Bytes8 expected{0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
  EXPECT_EQ(lo, expected);
}

TEST(MitCodec, NonFiniteRefusedBeforePacking) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const std::array<JointCommand, 6> bad{JointCommand{nan, 0, 0, 0, 0}, JointCommand{0, nan, 0, 0, 0},
                                        JointCommand{0, 0, inf, 0, 0}, JointCommand{0, 0, 0, -inf, 0},
                                        JointCommand{0, 0, 0, 0, nan}, JointCommand{inf, 0, 0, 0, 0}};
  for (const JointCommand& c : bad) {
    CodecStatus s;
    const Bytes8 b = Encode(c, &s);
    EXPECT_EQ(s, CodecStatus::kNonFinite);
    for (std::uint8_t v : b) EXPECT_EQ(v, 0xAA);  // untouched
  }
  std::array<std::uint8_t, 8> out{};
  std::uint8_t len = 0;
  EXPECT_EQ(DefaultMitCodec().EncodeReply(Mit18(), MotorReply{1, nan, 0, 0}, out.data(), &len), CodecStatus::kNonFinite);
}

TEST(MitCodec, BadRangeRefused) {
  MotorRange r = Mit18();
  r.t_min = 5.0;
  r.t_max = -5.0;
  Bytes8 b;
  std::uint8_t len = 0;
  EXPECT_EQ(DefaultMitCodec().EncodeCommand(r, JointCommand{}, b.data(), &len), CodecStatus::kBadRange);
  EXPECT_FALSE(IsValidRange(r));
  EXPECT_TRUE(IsValidRange(Mit18()));
}

TEST(MitCodec, RoundTripWithinOneLsb) {
  const MotorRange r = Mit18();
  std::mt19937 gen(42);
  auto U = [&gen](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(gen); };
  const double lp = Lsb(r.p_min, r.p_max, 16), lv = Lsb(r.v_min, r.v_max, 12), lkp = Lsb(r.kp_min, r.kp_max, 12);
  const double lkd = Lsb(r.kd_min, r.kd_max, 12), lt = Lsb(r.t_min, r.t_max, 12);
  for (int i = 0; i < 20000; ++i) {
    const JointCommand c{U(-12.5, 12.5), U(-65, 65), U(0, 500), U(0, 5), U(-18, 17.9)};
    Bytes8 b;
    std::uint8_t len = 0;
    ASSERT_EQ(DefaultMitCodec().EncodeCommand(r, c, b.data(), &len), CodecStatus::kOk);
    JointCommand d;
    ASSERT_EQ(DefaultMitCodec().DecodeCommand(r, b.data(), len, &d), CodecStatus::kOk);
    // Truncation: the decoded value is at most one LSB below the input, never above it.
    EXPECT_LE(c.q_des - d.q_des, lp * (1 + 1e-9));
    EXPECT_GE(c.q_des - d.q_des, -1e-9);
    EXPECT_LE(std::fabs(c.dq_des - d.dq_des), lv * (1 + 1e-9));
    EXPECT_LE(std::fabs(c.kp - d.kp), lkp * (1 + 1e-9));
    EXPECT_LE(std::fabs(c.kd - d.kd), lkd * (1 + 1e-9));
    EXPECT_LE(std::fabs(c.tau_ff - d.tau_ff), lt * (1 + 1e-9));
    const MotorReply m{7, U(-12.5, 12.5), U(-65, 65), U(-18, 18)};
    std::uint8_t rb[8];
    ASSERT_EQ(DefaultMitCodec().EncodeReply(r, m, rb, &len), CodecStatus::kOk);
    MotorReply md;
    ASSERT_EQ(DefaultMitCodec().DecodeReply(r, rb, len, &md), CodecStatus::kOk);
    EXPECT_EQ(md.motor_id, 7);
    EXPECT_LE(std::fabs(m.q - md.q), lp * (1 + 1e-9));
    EXPECT_LE(std::fabs(m.dq - md.dq), lv * (1 + 1e-9));
    EXPECT_LE(std::fabs(m.tau - md.tau), lt * (1 + 1e-9));
  }
}

TEST(MitCodec, EveryPositionCodeSurvivesDecodeEncode) {
  // uint → float → uint is the identity for every 16-bit position code (no drift at the
  // driver/backend boundary).
  const MotorRange r = Mit18();
  for (std::uint32_t u = 0; u < 65536; ++u) {
    const double x = UintToFloat(u, r.p_min, r.p_max, 16);
    const std::uint32_t back = FloatToUint(x, r.p_min, r.p_max, 16);
    ASSERT_EQ(back, u);
  }
}

}  // namespace
}  // namespace aclm::hal::can
