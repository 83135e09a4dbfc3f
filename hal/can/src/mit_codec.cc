#include "aclm/hal/can/mit_codec.h"

#include <cmath>

namespace aclm::hal::can {

namespace {

bool ValidPair(double lo, double hi) noexcept {
  return std::isfinite(lo) && std::isfinite(hi) && lo < hi;
}

// Clamps x into [lo, hi]; sets *clamped when it had to.
double Clamp(double x, double lo, double hi, bool* clamped) noexcept {
  if (x < lo) {
    *clamped = true;
    return lo;
  }
  if (x > hi) {
    *clamped = true;
    return hi;
  }
  return x;
}

}  // namespace

bool IsValidRange(const MotorRange& r) noexcept {
  return ValidPair(r.p_min, r.p_max) && ValidPair(r.v_min, r.v_max) &&
         ValidPair(r.kp_min, r.kp_max) && ValidPair(r.kd_min, r.kd_max) &&
         ValidPair(r.t_min, r.t_max) && r.kp_min >= 0.0 && r.kd_min >= 0.0;
}

std::uint32_t FloatToUint(double x, double min, double max, int bits) noexcept {
  const double full = static_cast<double>((1u << bits) - 1u);
  if (!(x > min)) return 0u;  // also maps NaN to 0; callers refuse NaN before this
  if (x >= max) return (1u << bits) - 1u;
  // The 1e-6-code nudge makes uint → float → uint the identity despite floating rounding.
  const double scaled = std::floor((x - min) * full / (max - min) + 1e-6);
  const std::uint32_t u = static_cast<std::uint32_t>(scaled);
  return u > (1u << bits) - 1u ? (1u << bits) - 1u : u;
}

double UintToFloat(std::uint32_t u, double min, double max, int bits) noexcept {
  const double full = static_cast<double>((1u << bits) - 1u);
  return static_cast<double>(u) * (max - min) / full + min;
}

CodecStatus MitCodec::EncodeCommand(const MotorRange& r, const JointCommand& c, std::uint8_t* out,
                                    std::uint8_t* len) const noexcept {
  if (!std::isfinite(c.q_des) || !std::isfinite(c.dq_des) || !std::isfinite(c.kp) ||
      !std::isfinite(c.kd) || !std::isfinite(c.tau_ff)) {
    return CodecStatus::kNonFinite;
  }
  if (!IsValidRange(r)) return CodecStatus::kBadRange;
  bool clamped = false;
  const std::uint32_t p = FloatToUint(Clamp(c.q_des, r.p_min, r.p_max, &clamped), r.p_min, r.p_max, kPositionBits);
  const std::uint32_t v = FloatToUint(Clamp(c.dq_des, r.v_min, r.v_max, &clamped), r.v_min, r.v_max, kVelocityBits);
  const std::uint32_t kp = FloatToUint(Clamp(c.kp, r.kp_min, r.kp_max, &clamped), r.kp_min, r.kp_max, kKpBits);
  const std::uint32_t kd = FloatToUint(Clamp(c.kd, r.kd_min, r.kd_max, &clamped), r.kd_min, r.kd_max, kKdBits);
  const std::uint32_t t = FloatToUint(Clamp(c.tau_ff, r.t_min, r.t_max, &clamped), r.t_min, r.t_max, kTorqueBits);
  out[0] = static_cast<std::uint8_t>(p >> 8);
  out[1] = static_cast<std::uint8_t>(p & 0xFFu);
  out[2] = static_cast<std::uint8_t>(v >> 4);
  out[3] = static_cast<std::uint8_t>(((v & 0xFu) << 4) | (kp >> 8));
  out[4] = static_cast<std::uint8_t>(kp & 0xFFu);
  out[5] = static_cast<std::uint8_t>(kd >> 4);
  out[6] = static_cast<std::uint8_t>(((kd & 0xFu) << 4) | (t >> 8));
  out[7] = static_cast<std::uint8_t>(t & 0xFFu);
  *len = kCommandBytes;
  // A command at the top of every range would read as an enter/exit/zero frame: move its
  // torque one LSB down so the driver never mistakes it for a mode change.
  SpecialFrame unused;
  if (IsSpecial(out, kCommandBytes, &unused)) {
    out[7] = 0xFB;
    clamped = true;
  }
  return clamped ? CodecStatus::kClamped : CodecStatus::kOk;
}

CodecStatus MitCodec::DecodeCommand(const MotorRange& r, const std::uint8_t* d, std::uint8_t len,
                                    JointCommand* c) const noexcept {
  if (len != kCommandBytes) return CodecStatus::kWrongLength;
  if (!IsValidRange(r)) return CodecStatus::kBadRange;
  const std::uint32_t p = (std::uint32_t{d[0]} << 8) | d[1];
  const std::uint32_t v = (std::uint32_t{d[2]} << 4) | (std::uint32_t{d[3]} >> 4);
  const std::uint32_t kp = ((std::uint32_t{d[3]} & 0xFu) << 8) | d[4];
  const std::uint32_t kd = (std::uint32_t{d[5]} << 4) | (std::uint32_t{d[6]} >> 4);
  const std::uint32_t t = ((std::uint32_t{d[6]} & 0xFu) << 8) | d[7];
  c->q_des = UintToFloat(p, r.p_min, r.p_max, kPositionBits);
  c->dq_des = UintToFloat(v, r.v_min, r.v_max, kVelocityBits);
  c->kp = UintToFloat(kp, r.kp_min, r.kp_max, kKpBits);
  c->kd = UintToFloat(kd, r.kd_min, r.kd_max, kKdBits);
  c->tau_ff = UintToFloat(t, r.t_min, r.t_max, kTorqueBits);
  return CodecStatus::kOk;
}

CodecStatus MitCodec::EncodeReply(const MotorRange& r, const MotorReply& m, std::uint8_t* out,
                                  std::uint8_t* len) const noexcept {
  if (!std::isfinite(m.q) || !std::isfinite(m.dq) || !std::isfinite(m.tau)) {
    return CodecStatus::kNonFinite;
  }
  if (!IsValidRange(r)) return CodecStatus::kBadRange;
  bool clamped = false;
  const std::uint32_t p = FloatToUint(Clamp(m.q, r.p_min, r.p_max, &clamped), r.p_min, r.p_max, kPositionBits);
  const std::uint32_t v = FloatToUint(Clamp(m.dq, r.v_min, r.v_max, &clamped), r.v_min, r.v_max, kVelocityBits);
  const std::uint32_t t = FloatToUint(Clamp(m.tau, r.t_min, r.t_max, &clamped), r.t_min, r.t_max, kTorqueBits);
  out[0] = m.motor_id;
  out[1] = static_cast<std::uint8_t>(p >> 8);
  out[2] = static_cast<std::uint8_t>(p & 0xFFu);
  out[3] = static_cast<std::uint8_t>(v >> 4);
  out[4] = static_cast<std::uint8_t>(((v & 0xFu) << 4) | (t >> 8));
  out[5] = static_cast<std::uint8_t>(t & 0xFFu);
  *len = kReplyBytes;
  return clamped ? CodecStatus::kClamped : CodecStatus::kOk;
}

CodecStatus MitCodec::DecodeReply(const MotorRange& r, const std::uint8_t* d, std::uint8_t len,
                                  MotorReply* m) const noexcept {
  if (len != kReplyBytes) return CodecStatus::kWrongLength;
  if (!IsValidRange(r)) return CodecStatus::kBadRange;
  const std::uint32_t p = (std::uint32_t{d[1]} << 8) | d[2];
  const std::uint32_t v = (std::uint32_t{d[3]} << 4) | (std::uint32_t{d[4]} >> 4);
  const std::uint32_t t = ((std::uint32_t{d[4]} & 0xFu) << 8) | d[5];
  m->motor_id = d[0];
  m->q = UintToFloat(p, r.p_min, r.p_max, kPositionBits);
  m->dq = UintToFloat(v, r.v_min, r.v_max, kVelocityBits);
  m->tau = UintToFloat(t, r.t_min, r.t_max, kTorqueBits);
  return CodecStatus::kOk;
}

void MitCodec::EncodeSpecial(SpecialFrame which, std::uint8_t* out, std::uint8_t* len) const noexcept {
  for (int i = 0; i < 7; ++i) out[i] = 0xFF;
  out[7] = static_cast<std::uint8_t>(which);
  *len = kCommandBytes;
}

bool MitCodec::IsSpecial(const std::uint8_t* d, std::uint8_t len, SpecialFrame* which) const noexcept {
  if (len != kCommandBytes) return false;
  for (int i = 0; i < 7; ++i) {
    if (d[i] != 0xFF) return false;
  }
  if (d[7] == 0xFC || d[7] == 0xFD || d[7] == 0xFE) {
    *which = static_cast<SpecialFrame>(d[7]);
    return true;
  }
  return false;
}

const MitCodec& DefaultMitCodec() noexcept {
  static const MitCodec codec;
  return codec;
}

}  // namespace aclm::hal::can
