#include "aclm/firmware/core/command_validation.h"

#include <cmath>
#include <cstdarg>
#include <cstdio>

namespace aclm::firmware {

const char* ToString(CommandRefusal r) noexcept {
  switch (r) {
    case CommandRefusal::kAccepted: return "accepted";
    case CommandRefusal::kNonFinite: return "non-finite value";
    case CommandRefusal::kOutOfWorkspace: return "outside the workspace";
    case CommandRefusal::kSpeedOutOfRange: return "speed out of range";
    case CommandRefusal::kUnknownRobot: return "unknown robot";
    case CommandRefusal::kUnknownRequest: return "unknown request";
    case CommandRefusal::kRateLimited: return "rate limited";
    case CommandRefusal::kDuplicate: return "duplicate or out-of-order";
    case CommandRefusal::kWrongMode: return "not allowed in this mode";
    case CommandRefusal::kBadSequence: return "bad sequence number";
    case CommandRefusal::kStale: return "stale or future utime";
    case CommandRefusal::kQueueFull: return "queue full";
    case CommandRefusal::kDecodeFailed: return "does not decode";
    case CommandRefusal::kIgnored: return "not acted on";
    case CommandRefusal::kBadMac: return "MAC does not verify";
    case CommandRefusal::kUnauthenticated: return "not authenticated";
    case CommandRefusal::kBadSender: return "bad sender";
    case CommandRefusal::kNotPersisted: return "sequence not stored";
  }
  return "unknown";
}

namespace {
__attribute__((format(printf, 2, 3))) ValidationResult Refuse(CommandRefusal r, const char* fmt,
                                                              ...) noexcept {
  ValidationResult v;
  v.refusal = r;
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(v.text, sizeof(v.text), fmt, args);
  va_end(args);
  return v;
}
}  // namespace

ValidationResult CommandValidator::RateAndOrder(KindState* k, std::int64_t seq, double now_s,
                                                bool check_order) noexcept {
  if (seq < 1 || seq > kMaxCommandSeq) {
    return Refuse(CommandRefusal::kBadSequence, "seq %lld outside [1, 2^53]", static_cast<long long>(seq));
  }
  if (!check_order) {
    if (k->any && now_s - k->last_time < limits_.min_interval) {
      return Refuse(CommandRefusal::kRateLimited, "%.3f s after the last accepted command (min %.3f s)",
                    now_s - k->last_time, limits_.min_interval);
    }
    return {};
  }
  if (k->any && seq <= k->last_seq) {
    return Refuse(CommandRefusal::kDuplicate, "seq %lld is not newer than %lld",
                  static_cast<long long>(seq), static_cast<long long>(k->last_seq));
  }
  if (k->any && seq - k->last_seq > limits_.max_seq_jump) {
    return Refuse(CommandRefusal::kBadSequence, "seq %lld jumps more than %lld past %lld",
                  static_cast<long long>(seq), static_cast<long long>(limits_.max_seq_jump),
                  static_cast<long long>(k->last_seq));
  }
  if (k->any && now_s - k->last_time < limits_.min_interval) {
    return Refuse(CommandRefusal::kRateLimited, "%.3f s after the last accepted command (min %.3f s)",
                  now_s - k->last_time, limits_.min_interval);
  }
  return {};
}

ValidationResult CommandValidator::Fresh(std::int64_t utime, std::int64_t wall_utime) const noexcept {
  if (limits_.max_clock_skew_s <= 0.0) return {};
  const double skew = (static_cast<double>(utime) - static_cast<double>(wall_utime)) * 1e-6;
  if (!(std::abs(skew) <= limits_.max_clock_skew_s)) {
    return Refuse(CommandRefusal::kStale, "utime %lld is %.1f s from the controller's clock (max %.1f s)",
                  static_cast<long long>(utime), skew, limits_.max_clock_skew_s);
  }
  return {};
}

void CommandValidator::Unaccept(bool goal) noexcept {
  if (goal) goal_ = goal_before_;
  else mode_ = mode_before_;
}

ValidationResult CommandValidator::ValidateGoal(const GoalCommand& g, double now_s, std::int64_t wall_utime,
                                                double current_yaw, bool authenticated) noexcept {
  static const char* kAxis[3] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(g.position[i])) {
      return Refuse(CommandRefusal::kNonFinite, "position.%s is not finite", kAxis[i]);
    }
  }
  if (!std::isfinite(g.yaw)) return Refuse(CommandRefusal::kNonFinite, "yaw is not finite");
  if (!std::isfinite(g.max_speed)) {
    return Refuse(CommandRefusal::kNonFinite, "max_speed is not finite");
  }
  for (int i = 0; i < 3; ++i) {
    if (g.position[i] < limits_.workspace_min[i] || g.position[i] > limits_.workspace_max[i]) {
      return Refuse(CommandRefusal::kOutOfWorkspace, "position.%s = %.3f m outside [%.3f, %.3f]",
                    kAxis[i], g.position[i], limits_.workspace_min[i], limits_.workspace_max[i]);
    }
  }
  if (std::abs(g.yaw - current_yaw) > limits_.max_yaw_change) {
    return Refuse(CommandRefusal::kOutOfWorkspace, "yaw change %.3f rad exceeds %.3f rad",
                  g.yaw - current_yaw, limits_.max_yaw_change);
  }
  if (g.max_speed < 0.0 || g.max_speed > limits_.max_speed) {
    return Refuse(CommandRefusal::kSpeedOutOfRange, "max_speed %.3f m/s outside [0, %.3f]",
                  g.max_speed, limits_.max_speed);
  }
  ValidationResult r = Fresh(g.utime, wall_utime);
  if (!r.ok()) return r;
  r = RateAndOrder(&goal_, g.seq, now_s, !authenticated);
  if (!r.ok()) return r;
  goal_before_ = goal_;
  // A signed command leaves the unsigned senders' order where it was.
  goal_ = {true, now_s, authenticated ? goal_.last_seq : g.seq};
  return r;
}

ValidationResult CommandValidator::ValidateMode(const ModeCommand& m, double now_s,
                                                std::int64_t wall_utime, bool authenticated) noexcept {
  if (m.robot < -1 || m.robot >= limits_.robots) {
    return Refuse(CommandRefusal::kUnknownRobot, "robot %d is not in the team (0..%d, or -1)",
                  m.robot, limits_.robots - 1);
  }
  if (m.request < static_cast<int>(OperatorRequest::kEnable) ||
      m.request > static_cast<int>(OperatorRequest::kBlackBox)) {
    return Refuse(CommandRefusal::kUnknownRequest, "request %d is not one of 1..7", m.request);
  }
  // The safety state machine acts on the team; a per-robot id is accepted only for stop
  // (which stops everyone: one robot stopping alone would tear the grasp).
  if (m.robot != -1 && m.request != static_cast<int>(OperatorRequest::kStop)) {
    return Refuse(CommandRefusal::kWrongMode,
                  "request %d applies to the whole team: send robot = -1", m.request);
  }
  // A stop is accepted from anyone, always (any seq, any utime), and never moves the order
  // state: a stop with seq = INT64_MIN must not re-open replay of old requests.
  if (m.request == static_cast<int>(OperatorRequest::kStop)) return {};
  ValidationResult r = Fresh(m.utime, wall_utime);
  if (!r.ok()) return r;
  r = RateAndOrder(&mode_, m.seq, now_s, !authenticated);
  if (!r.ok()) return r;
  mode_before_ = mode_;
  mode_ = {true, now_s, authenticated ? mode_.last_seq : m.seq};
  return {};
}

}  // namespace aclm::firmware
