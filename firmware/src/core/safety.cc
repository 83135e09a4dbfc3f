#include "aclm/firmware/core/safety.h"

#include <cmath>
#include <cstdio>

namespace aclm::firmware {

const char* ToString(Mode m) noexcept {
  switch (m) {
    case Mode::kBoot: return "boot";
    case Mode::kPassive: return "passive";
    case Mode::kDamping: return "damping";
    case Mode::kStandUp: return "stand-up";
    case Mode::kReady: return "ready";
    case Mode::kCarry: return "carry";
    case Mode::kFault: return "fault";
  }
  return "unknown";
}

const char* ToString(Trigger t) noexcept {
  switch (t) {
    case Trigger::kNone: return "none";
    case Trigger::kHalActive: return "HAL active";
    case Trigger::kOperatorEnable: return "operator enable";
    case Trigger::kOperatorStand: return "operator stand";
    case Trigger::kStandUpDone: return "stand-up done";
    case Trigger::kOperatorCarry: return "operator carry";
    case Trigger::kOperatorHold: return "operator hold";
    case Trigger::kOperatorStop: return "operator stop";
    case Trigger::kOperatorReset: return "operator reset";
    case Trigger::kStalePlan: return "stale plan";
    case Trigger::kMpcOverruns: return "MPC overruns";
    case Trigger::kNaN: return "NaN";
    case Trigger::kJointLimit: return "joint limit";
    case Trigger::kBaseTilt: return "base tilt";
    case Trigger::kCanFault: return "CAN fault ladder";
    case Trigger::kHalFault: return "HAL fault";
    case Trigger::kTeammateFault: return "teammate fault";
    case Trigger::kLinkSilent: return "link silent";
    case Trigger::kLinkDegraded: return "link degraded";
  }
  return "unknown";
}

TeamSafety::TeamSafety(int robots, const SafetyConfig& config) noexcept
    : robots_(robots < 1 ? 1 : (robots > hal::kMaxRobots ? hal::kMaxRobots : robots)),
      config_(config) {
  modes_.fill(Mode::kBoot);
  last_.fill(Trigger::kNone);
}

bool TeamSafety::AllIn(Mode m) const noexcept {
  for (int i = 0; i < robots_; ++i) {
    if (modes_[static_cast<std::size_t>(i)] != m) return false;
  }
  return true;
}

void TeamSafety::Set(std::int64_t t_ns, int robot, Mode to, Trigger why, const RobotSafetyInputs& in,
                     const TeamSafetyInputs& team, int teammate) noexcept {
  const auto i = static_cast<std::size_t>(robot);
  if (modes_[i] == to) return;
  Transition tr{t_ns, static_cast<std::int8_t>(robot), modes_[i], to, why};
  FormatReason(why, robot, in, team, config_, teammate, tr.reason.data(), kReasonChars);
  last_reason_[i] = tr.reason;
  (void)transitions_.Push(tr);
  ++transition_count_;
  modes_[i] = to;
  last_[i] = why;
}

void FormatReason(Trigger why, int robot, const RobotSafetyInputs& in, const TeamSafetyInputs& team,
                  const SafetyConfig& cfg, int teammate, char* out, int out_chars) noexcept {
  if (out == nullptr || out_chars <= 0) return;
  const auto n = static_cast<std::size_t>(out_chars);
  const char* name = ToString(why);
  switch (why) {
    case Trigger::kJointLimit: {
      const bool known = in.limit_joint >= 0 && in.limit_joint < hal::kJoints;
      std::snprintf(out, n, "%s: robot %d %s q = %.3f rad, limit %.3f", name, robot,
                    known ? hal::kJointNames[static_cast<std::size_t>(in.limit_joint)] : "(joint unknown)",
                    in.limit_q, in.limit_bound);
      break;
    }
    case Trigger::kBaseTilt: {
      const bool roll = std::abs(in.roll) >= std::abs(in.pitch);
      std::snprintf(out, n, "%s: robot %d %s = %.3f rad, limit %.3f", name, robot, roll ? "roll" : "pitch",
                    roll ? in.roll : in.pitch, cfg.max_tilt);
      break;
    }
    case Trigger::kNaN: {
      const char* what = in.nonfinite_what.data();
      if (what[0] == '\0') what = !std::isfinite(in.roll) || !std::isfinite(in.pitch) ? "attitude" : "value";
      std::snprintf(out, n, "%s: robot %d non-finite %s", name, robot, what);
      break;
    }
    case Trigger::kCanFault:
    case Trigger::kHalFault:
      std::snprintf(out, n, "%s: robot %d %s", name, robot,
                    in.hal_detail[0] != '\0' ? in.hal_detail.data() : "(no detail from the HAL)");
      break;
    case Trigger::kTeammateFault:
      std::snprintf(out, n, "%s: robot %d damps, robot %d faulted", name, robot, teammate);
      break;
    case Trigger::kStalePlan:
      if (team.plan_valid) {
        std::snprintf(out, n, "%s: plan age %.3f s, limit %.3f s", name, team.plan_age, cfg.plan_stale_after);
      } else {
        std::snprintf(out, n, "%s: no plan received", name);
      }
      break;
    case Trigger::kMpcOverruns:
      std::snprintf(out, n, "%s: %d consecutive, limit %d", name, team.mpc_consecutive_overruns,
                    cfg.mpc_overrun_limit);
      break;
    case Trigger::kLinkSilent:
      std::snprintf(out, n, "%s: robot %d not heard for %.3f s, limit %.3f s", name, team.link_silent_robot,
                    team.link_silent_s, team.link_silence_limit);
      break;
    case Trigger::kLinkDegraded:
      std::snprintf(out, n, "%s: robot %d's messages miss their iteration %.0f %% of the time, limit %.0f %%", name,
                    team.link_degraded_robot, team.link_miss_share * 100.0, team.link_miss_limit * 100.0);
      break;
    default:
      std::snprintf(out, n, "%s", name);
      break;
  }
}

int FirstJointBeyondLimits(const hal::RobotState& s, const double* q_min, const double* q_max,
                           double margin, double* q, double* bound) noexcept {
  for (int j = 0; j < hal::kJoints; ++j) {
    const double v = s.joints[static_cast<std::size_t>(j)].q;
    const double lo = q_min[j] - margin, hi = q_max[j] + margin;
    if (v < lo || v > hi) {
      *q = v;
      *bound = v < lo ? lo : hi;
      return j;
    }
  }
  return -1;
}

Trigger TeamSafety::FaultCause(const RobotSafetyInputs& in, const SafetyConfig& cfg) noexcept {
  if (!in.finite || !std::isfinite(in.roll) || !std::isfinite(in.pitch)) return Trigger::kNaN;
  // The CAN backend's lifecycle fault is its fault ladder: name the ladder, not "HAL".
  if (in.can_damping) return Trigger::kCanFault;
  if (in.hal_fault) return Trigger::kHalFault;
  if (in.joint_limit_exceeded) return Trigger::kJointLimit;
  if (std::abs(in.roll) > cfg.max_tilt || std::abs(in.pitch) > cfg.max_tilt) {
    return Trigger::kBaseTilt;
  }
  return Trigger::kNone;
}

void TeamSafety::Step(std::int64_t t, const TeamSafetyInputs& team,
                      const std::array<RobotSafetyInputs, hal::kMaxRobots>& in) noexcept {
  // 1. Faults, per robot. Tilt, joint limits and the CAN ladder matter only once the robot
  //    is commanded (a robot lying in boot/passive is not a fault); NaN and HAL faults
  //    matter always.
  bool any_new_fault = false;
  int first_faulted = -1;
  for (int i = 0; i < robots_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (modes_[k] == Mode::kFault) continue;
    const Trigger cause = FaultCause(in[k], config_);
    const bool commanded = modes_[k] == Mode::kStandUp || modes_[k] == Mode::kReady ||
                           modes_[k] == Mode::kCarry;
    const bool always = cause == Trigger::kNaN || cause == Trigger::kHalFault ||
                        cause == Trigger::kCanFault;
    if (cause != Trigger::kNone && (commanded || always)) {
      Set(t, i, Mode::kFault, cause, in[k], team);
      if (!any_new_fault) first_faulted = i;
      any_new_fault = true;
    }
  }
  // 2. A fault anywhere: every other commanded robot goes to damping.
  bool any_fault = false;
  for (int i = 0; i < robots_; ++i) any_fault = any_fault || modes_[static_cast<std::size_t>(i)] == Mode::kFault;
  if (any_new_fault) {
    for (int i = 0; i < robots_; ++i) {
      const Mode m = modes_[static_cast<std::size_t>(i)];
      if (m == Mode::kStandUp || m == Mode::kReady || m == Mode::kCarry) {
        Set(t, i, Mode::kDamping, Trigger::kTeammateFault, in[static_cast<std::size_t>(i)], team, first_faulted);
      }
    }
  }

  // 3. Operator stop: everyone not in fault (and past boot) to damping.
  if (team.request == OperatorRequest::kStop) {
    for (int i = 0; i < robots_; ++i) {
      const Mode m = modes_[static_cast<std::size_t>(i)];
      if (m != Mode::kFault && m != Mode::kBoot) Set(t, i, Mode::kDamping, Trigger::kOperatorStop, in[static_cast<std::size_t>(i)], team);
    }
    return;
  }

  // 4. Team-level carry / hold.
  const bool plan_fresh = team.plan_valid && team.plan_age <= config_.plan_stale_after;
  const bool overrun = team.mpc_consecutive_overruns >= config_.mpc_overrun_limit;
  const bool silent = team.link_silent_robot >= 0;
  const bool degraded = team.link_degraded_robot >= 0;
  if (AllIn(Mode::kCarry)) {
    Trigger hold = Trigger::kNone;
    if (!plan_fresh) hold = Trigger::kStalePlan;
    else if (overrun) hold = Trigger::kMpcOverruns;
    else if (silent) hold = Trigger::kLinkSilent;
    else if (degraded) hold = Trigger::kLinkDegraded;
    else if (team.request == OperatorRequest::kHold) hold = Trigger::kOperatorHold;
    if (hold != Trigger::kNone) {
      for (int i = 0; i < robots_; ++i) Set(t, i, Mode::kReady, hold, in[static_cast<std::size_t>(i)], team);
    }
  } else if (team.request == OperatorRequest::kCarry && AllIn(Mode::kReady) && plan_fresh &&
             !overrun && !silent && !degraded && !any_fault) {
    for (int i = 0; i < robots_; ++i) Set(t, i, Mode::kCarry, Trigger::kOperatorCarry, in[static_cast<std::size_t>(i)], team);
  }

  // 5. Per-robot progress.
  for (int i = 0; i < robots_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    switch (modes_[k]) {
      case Mode::kBoot:
        if (in[k].hal_active) Set(t, i, Mode::kPassive, Trigger::kHalActive, in[k], team);
        break;
      case Mode::kPassive:
        if (team.request == OperatorRequest::kEnable && !any_fault) {
          Set(t, i, Mode::kDamping, Trigger::kOperatorEnable, in[k], team);
        }
        break;
      case Mode::kDamping:
        if (team.request == OperatorRequest::kStand && !any_fault) {
          Set(t, i, Mode::kStandUp, Trigger::kOperatorStand, in[k], team);
        }
        break;
      case Mode::kStandUp:
        if (in[k].stand_up_done) Set(t, i, Mode::kReady, Trigger::kStandUpDone, in[k], team);
        break;
      case Mode::kFault:
        if (team.request == OperatorRequest::kReset &&
            FaultCause(in[k], config_) == Trigger::kNone) {
          Set(t, i, Mode::kDamping, Trigger::kOperatorReset, in[k], team);
        }
        break;
      case Mode::kReady:
      case Mode::kCarry:
        break;
    }
  }
}

bool SafetyCommand(Mode m, double damping_kd, hal::RobotCommand* out) noexcept {
  switch (m) {
    case Mode::kBoot:
    case Mode::kPassive:
      *out = hal::DampingCommand(0.0);  // zero gains, zero torque
      return true;
    case Mode::kDamping:
    case Mode::kFault:
      *out = hal::DampingCommand(damping_kd);
      return true;
    default:
      return false;
  }
}

}  // namespace aclm::firmware
