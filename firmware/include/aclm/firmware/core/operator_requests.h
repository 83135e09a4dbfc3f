#pragma once
// What the supervisor asks the safety state machine each period (docs/firmware.md "State
// machine"): the operator's LCM request, the latched operator stop, and the automatic
// sequencer (boot → passive → damping → stand-up → ready → carry).
//
//   - An operator stop latches: every later request (stand, carry, hold, enable) becomes a
//     stop until the local, explicit release (`local_release`: SIGUSR1 to the process, which
//     only someone on the robot's computer can send). A reset still passes (fault → damping).
//   - After any robot was in fault, the sequencer stays off: a reset brings the robot to
//     damping and no further, unless re-arming is opted into (`auto_rearm`).
//   - The sequencer resumes carrying after a hold (the planner late, a plan stale, the link
//     silent) at most `resume_limit` times within `resume_window_periods`. A team that keeps
//     being held is not sent back into carry over and over (seen under an overloaded host:
//     the MPC over its deadline, nine holds and resumes in 3 s, then a robot tipped): it
//     stays in ready until the operator asks for carry (which clears the count).
//   - A reset is held for `reset_periods` periods while a robot is still in fault: the HAL's
//     own fault (the CAN ladder) is cleared by its wbc thread (ResetFault + Activate) a few
//     periods after the request, and the state machine's reset needs the cause cleared.
// Decide() is an RT entry point: no allocation, no locks.

#include <array>
#include <atomic>
#include <cstdint>

#include "aclm/firmware/core/safety.h"

namespace aclm::firmware {

struct RequestArbiterSettings {
  bool auto_carry = true;   // sequence the team to carry by itself
  bool auto_rearm = false;  // ... also again after a fault and a reset
  int reset_periods = 250;  // periods a reset request stays in force (0.5 s at 500 Hz)
  // Automatic resumes of carry after a hold: at most this many within the window (0: no limit).
  int resume_limit = 3;
  int resume_window_periods = 5000;  // 10 s at 500 Hz
};
inline constexpr int kMaxResumeLimit = 16;

// Whether a robot's reset must also reset its HAL (RobotHal::ResetFault, then Activate): it
// is in fault and its HAL reports the fault (lifecycle fault, the CAN fault ladder).
inline bool NeedsHalReset(Mode m, const RobotSafetyInputs& in) noexcept {
  return m == Mode::kFault && (in.hal_fault || in.can_damping);
}

class RequestArbiter {
 public:
  explicit RequestArbiter(const RequestArbiterSettings& s) noexcept : settings_(s) {}

  // `popped`: the request taken from the LCM queue this period (kNone if none); `stop_flag`:
  // an accepted LCM stop (TelemetrySlots::stop_requested); `local_release`: the local release
  // of a latched stop arrived. `safety`: the state machine before this period's step.
  OperatorRequest Decide(OperatorRequest popped, bool stop_flag, bool local_release,
                         const TeamSafety& safety) noexcept;

  bool stop_latched() const noexcept { return stop_latched_; }
  bool sequencer_armed() const noexcept {
    return settings_.auto_carry && !stop_latched_ && (!fault_seen_ || settings_.auto_rearm);
  }
  // Any thread: times the sequencer did not resume carry, the resume limit reached (once per
  // hold it latched), and the automatic resumes it made.
  int resumes_refused() const noexcept { return resumes_refused_.load(std::memory_order_relaxed); }
  int resumes() const noexcept { return resumes_.load(std::memory_order_relaxed); }
  const RequestArbiterSettings& settings() const noexcept { return settings_; }

 private:
  bool ResumeLimitReached() const noexcept;
  RequestArbiterSettings settings_;
  bool stop_latched_ = false;
  bool hold_ = false;        // an operator hold: the sequencer does not re-enter carry
  bool fault_seen_ = false;  // a robot was in fault during this run
  int reset_left_ = 0;       // periods the last reset request stays in force
  // The resume limit: periods seen, whether the team carried already and last period, the
  // periods of the last automatic resumes (a ring of resume_limit).
  std::int64_t period_ = 0;
  bool carried_ = false, carrying_ = false;
  bool sequencer_carry_ = false;  // the last period's carry was the sequencer's
  std::array<std::int64_t, kMaxResumeLimit> resumed_at_{};
  int resumed_count_ = 0;
  std::atomic<int> resumes_{0}, resumes_refused_{0};
};

}  // namespace aclm::firmware
