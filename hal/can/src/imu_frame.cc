#include "aclm/hal/can/imu_frame.h"

#include <cmath>

namespace aclm::hal::can {

namespace {

void PutI16(std::int16_t v, std::uint8_t* out) noexcept {
  const std::uint16_t u = static_cast<std::uint16_t>(v);
  out[0] = static_cast<std::uint8_t>(u >> 8);
  out[1] = static_cast<std::uint8_t>(u & 0xFFu);
}

std::int16_t GetI16(const std::uint8_t* in) noexcept {
  const std::uint16_t u = static_cast<std::uint16_t>((std::uint16_t{in[0]} << 8) | in[1]);
  return static_cast<std::int16_t>(u);
}

std::uint16_t GetU16(const std::uint8_t* in) noexcept {
  return static_cast<std::uint16_t>((std::uint16_t{in[0]} << 8) | in[1]);
}

}  // namespace

std::int16_t ToFixed16(double x, double lsb) noexcept {
  if (!std::isfinite(x)) return 0;
  const double r = std::round(x / lsb);
  if (r > 32767.0) return 32767;
  if (r < -32767.0) return -32767;
  return static_cast<std::int16_t>(r);
}

void EncodeImuPart(ImuPart part, const ImuState& imu, std::uint8_t* out) noexcept {
  const std::uint16_t seq = static_cast<std::uint16_t>(imu.seq & 0xFFFFu);
  switch (part) {
    case ImuPart::kQuat:
      for (int i = 0; i < 4; ++i) PutI16(ToFixed16(imu.quat_wxyz[i], kQuatLsb), out + 2 * i);
      break;
    case ImuPart::kGyro:
      for (int i = 0; i < 3; ++i) PutI16(ToFixed16(imu.gyro[i], kGyroLsb), out + 2 * i);
      out[6] = static_cast<std::uint8_t>(seq >> 8);
      out[7] = static_cast<std::uint8_t>(seq & 0xFFu);
      break;
    case ImuPart::kAccel:
      for (int i = 0; i < 3; ++i) PutI16(ToFixed16(imu.accel[i], kAccelLsb), out + 2 * i);
      out[6] = static_cast<std::uint8_t>(seq >> 8);
      out[7] = static_cast<std::uint8_t>(seq & 0xFFu);
      break;
  }
}

bool DecodeImuPart(ImuPart part, const std::uint8_t* d, std::uint8_t len, ImuAssembly* a) noexcept {
  if (len != kImuReplyBytes) return false;
  switch (part) {
    case ImuPart::kQuat:
      for (int i = 0; i < 4; ++i) a->quat[i] = GetI16(d + 2 * i) * kQuatLsb;
      break;
    case ImuPart::kGyro:
      for (int i = 0; i < 3; ++i) a->gyro[i] = GetI16(d + 2 * i) * kGyroLsb;
      a->seq_gyro = GetU16(d + 6);
      break;
    case ImuPart::kAccel:
      for (int i = 0; i < 3; ++i) a->accel[i] = GetI16(d + 2 * i) * kAccelLsb;
      a->seq_accel = GetU16(d + 6);
      break;
  }
  a->have = static_cast<std::uint8_t>(a->have | (1u << static_cast<unsigned>(part)));
  return true;
}

ImuDecodeStatus FinishImu(const ImuAssembly& a, ImuState* out) noexcept {
  if (a.have != 0x7u) return ImuDecodeStatus::kIncomplete;
  if (a.seq_gyro != a.seq_accel) return ImuDecodeStatus::kSeqMismatch;
  const double n = std::sqrt(a.quat[0] * a.quat[0] + a.quat[1] * a.quat[1] +
                             a.quat[2] * a.quat[2] + a.quat[3] * a.quat[3]);
  if (!(std::fabs(n - 1.0) <= kQuatNormTolerance)) return ImuDecodeStatus::kBadQuaternion;
  for (int i = 0; i < 4; ++i) out->quat_wxyz[i] = a.quat[i] / n;
  out->gyro = a.gyro;
  out->accel = a.accel;
  out->seq = a.seq_gyro;
  out->valid = true;
  return ImuDecodeStatus::kOk;
}

}  // namespace aclm::hal::can
