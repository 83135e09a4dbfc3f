#pragma once
// The MIT-Cheetah motor-driver CAN protocol (bgkatz/motorcontrol), behind a codec interface so
// that another driver family can be added. docs/can.md has the frame layouts and a worked
// example.
//
//   command, 8 bytes, big-endian bit-packed: p 16 | v 12 | kp 12 | kd 12 | τ 12
//   reply,   6 bytes:                        id 8 | p 16 | v 12 | τ 12
//   special, 8 bytes: FF FF FF FF FF FF FF {FC enter motor mode, FD exit, FE set zero}
//
// Each value x is clamped to [min, max] of its motor model and mapped to an unsigned integer
// u = floor((x − min) · (2^bits − 1) / (max − min) + 1e-6) (truncation, as the driver firmware
// does; the 1e-6-code nudge only makes decode → encode the identity);
// decoding is x = u · (max − min) / (2^bits − 1) + min. Round trip error < 1 LSB.
// Pure functions: no allocation, no state, noexcept.

#include <cstdint>

#include "aclm/hal/types.h"

namespace aclm::hal::can {

inline constexpr int kPositionBits = 16;
inline constexpr int kVelocityBits = 12;
inline constexpr int kKpBits = 12;
inline constexpr int kKdBits = 12;
inline constexpr int kTorqueBits = 12;
inline constexpr int kCommandBytes = 8;
inline constexpr int kReplyBytes = 6;

// Encoding ranges of one motor model (config: firmware/config/can/*.toml, [models.*]).
struct MotorRange {
  double p_min = -12.5, p_max = 12.5;  // rad
  double v_min = -65.0, v_max = 65.0;  // rad/s
  double kp_min = 0.0, kp_max = 500.0; // N·m/rad
  double kd_min = 0.0, kd_max = 5.0;   // N·m·s/rad
  double t_min = -18.0, t_max = 18.0;  // N·m
};

// True when every range is finite with min < max and the gain ranges start at ≥ 0.
bool IsValidRange(const MotorRange& r) noexcept;

// One decoded reply.
struct MotorReply {
  std::uint8_t motor_id = 0;
  double q = 0.0;    // rad
  double dq = 0.0;   // rad/s
  double tau = 0.0;  // N·m
};

// Stable values (counted in telemetry).
enum class [[nodiscard]] CodecStatus : std::int32_t {
  kOk = 0,
  kNonFinite = 1,    // NaN or Inf in a command: refused, nothing packed
  kWrongLength = 2,  // reply frame of the wrong length
  kBadRange = 3,     // invalid MotorRange
  kClamped = 4,      // packed, but at least one value was clamped to its range (not an error)
};

constexpr const char* ToString(CodecStatus s) noexcept {
  switch (s) {
    case CodecStatus::kOk: return "ok";
    case CodecStatus::kNonFinite: return "non-finite value";
    case CodecStatus::kWrongLength: return "wrong length";
    case CodecStatus::kBadRange: return "bad range";
    case CodecStatus::kClamped: return "clamped";
  }
  return "unknown";
}

// Raw fixed-point mapping (exposed for tests and the emulator).
std::uint32_t FloatToUint(double x, double min, double max, int bits) noexcept;
double UintToFloat(std::uint32_t u, double min, double max, int bits) noexcept;
// One least-significant bit of a field in physical units.
inline double Lsb(double min, double max, int bits) noexcept {
  return (max - min) / static_cast<double>((1u << bits) - 1u);
}

enum class SpecialFrame : std::uint8_t { kEnterMotorMode = 0xFC, kExitMotorMode = 0xFD, kSetZero = 0xFE };

// The driver family seam. A codec turns joint-space numbers into a frame payload and back;
// the backend and the emulator only talk to this interface.
class MotorCodec {
 public:
  virtual ~MotorCodec() = default;
  // Packs a command into out[0..len). Refuses non-finite input (kNonFinite, out untouched).
  virtual CodecStatus EncodeCommand(const MotorRange& range, const JointCommand& cmd,
                                    std::uint8_t* out, std::uint8_t* len) const noexcept = 0;
  virtual CodecStatus DecodeCommand(const MotorRange& range, const std::uint8_t* data,
                                    std::uint8_t len, JointCommand* cmd) const noexcept = 0;
  virtual CodecStatus EncodeReply(const MotorRange& range, const MotorReply& reply,
                                  std::uint8_t* out, std::uint8_t* len) const noexcept = 0;
  virtual CodecStatus DecodeReply(const MotorRange& range, const std::uint8_t* data,
                                  std::uint8_t len, MotorReply* reply) const noexcept = 0;
  virtual void EncodeSpecial(SpecialFrame which, std::uint8_t* out, std::uint8_t* len) const noexcept = 0;
  // True (and *which set) if the payload is one of the special frames.
  virtual bool IsSpecial(const std::uint8_t* data, std::uint8_t len, SpecialFrame* which) const noexcept = 0;
  // Payload length of a reply (the backend's wrong-length check).
  virtual std::uint8_t reply_length() const noexcept = 0;
  virtual std::uint8_t command_length() const noexcept = 0;
};

class MitCodec final : public MotorCodec {
 public:
  CodecStatus EncodeCommand(const MotorRange& range, const JointCommand& cmd, std::uint8_t* out,
                            std::uint8_t* len) const noexcept override;
  CodecStatus DecodeCommand(const MotorRange& range, const std::uint8_t* data, std::uint8_t len,
                            JointCommand* cmd) const noexcept override;
  CodecStatus EncodeReply(const MotorRange& range, const MotorReply& reply, std::uint8_t* out,
                          std::uint8_t* len) const noexcept override;
  CodecStatus DecodeReply(const MotorRange& range, const std::uint8_t* data, std::uint8_t len,
                          MotorReply* reply) const noexcept override;
  void EncodeSpecial(SpecialFrame which, std::uint8_t* out, std::uint8_t* len) const noexcept override;
  bool IsSpecial(const std::uint8_t* data, std::uint8_t len, SpecialFrame* which) const noexcept override;
  std::uint8_t reply_length() const noexcept override { return kReplyBytes; }
  std::uint8_t command_length() const noexcept override { return kCommandBytes; }
};

// The process-wide MIT codec instance (stateless).
const MitCodec& DefaultMitCodec() noexcept;

}  // namespace aclm::hal::can
