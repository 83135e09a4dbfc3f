#pragma once
// The IMU-on-CAN frame layout this project defines (docs/can.md "IMU frames"). The IMU is
// polled like the motors, so every tick has a fixed frame count on its bus:
//
//   request  id = request_id,     DLC 1: [counter u8]
//   reply A  id = reply_base + 0, DLC 8: quaternion w, x, y, z    int16 BE, LSB 1/32767
//   reply B  id = reply_base + 1, DLC 8: gyro x, y, z (rad/s)      int16 BE, LSB 1e-3, seq u16 BE
//   reply C  id = reply_base + 2, DLC 8: accel x, y, z (m/s², specific force, trunk frame)
//                                                                  int16 BE, LSB 5e-3, seq u16 BE
//
// A sample is valid when A, B and C all arrived in the same tick, B and C carry the same
// sequence number, and the quaternion's norm is within kQuatNormTolerance of 1 (it is then
// renormalised). Ranges: gyro ±32.767 rad/s, accel ±163.8 m/s² (16.7 g); values beyond are
// clamped by the sender. Pure functions, no allocation.

#include <cstdint>

#include "aclm/hal/types.h"

namespace aclm::hal::can {

inline constexpr double kQuatLsb = 1.0 / 32767.0;
inline constexpr double kGyroLsb = 1e-3;   // rad/s
inline constexpr double kAccelLsb = 5e-3;  // m/s²
inline constexpr double kQuatNormTolerance = 0.01;
inline constexpr int kImuReplyFrames = 3;
inline constexpr std::uint8_t kImuRequestBytes = 1;
inline constexpr std::uint8_t kImuReplyBytes = 8;

enum class ImuPart : std::uint8_t { kQuat = 0, kGyro = 1, kAccel = 2 };

// Rounds x / lsb to the nearest integer, clamped to ±32767 (non-finite → 0).
std::int16_t ToFixed16(double x, double lsb) noexcept;

// Encodes reply part `part` of `imu` (seq taken modulo 2^16) into out[8].
void EncodeImuPart(ImuPart part, const ImuState& imu, std::uint8_t* out) noexcept;

// Accumulates the three parts of one tick.
struct ImuAssembly {
  std::array<double, 4> quat{};
  std::array<double, 3> gyro{};
  std::array<double, 3> accel{};
  std::uint16_t seq_gyro = 0, seq_accel = 0;
  std::uint8_t have = 0;  // bit i: part i arrived
  void Clear() noexcept { have = 0; }
};

// Decodes one part into the assembly. False on a wrong length (the caller counts it).
bool DecodeImuPart(ImuPart part, const std::uint8_t* data, std::uint8_t len, ImuAssembly* a) noexcept;

enum class [[nodiscard]] ImuDecodeStatus : std::int32_t {
  kOk = 0,
  kIncomplete = 1,    // not all three parts arrived
  kSeqMismatch = 2,   // B and C carry different sequence numbers
  kBadQuaternion = 3, // norm not within tolerance of 1
};

// Completes a sample: on kOk, *out holds the renormalised orientation, rates and seq.
ImuDecodeStatus FinishImu(const ImuAssembly& a, ImuState* out) noexcept;

}  // namespace aclm::hal::can
