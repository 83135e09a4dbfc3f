#include "aclm/firmware/core/operator_requests.h"

#include <algorithm>

namespace aclm::firmware {

// resume_limit automatic resumes already within the window: the oldest of the last
// resume_limit is less than resume_window_periods old.
bool RequestArbiter::ResumeLimitReached() const noexcept {
  const int limit = std::min(settings_.resume_limit, kMaxResumeLimit);
  if (limit <= 0 || resumed_count_ < limit) return false;
  const std::int64_t oldest = resumed_at_[static_cast<std::size_t>((resumed_count_ - limit) % kMaxResumeLimit)];
  return period_ - oldest < settings_.resume_window_periods;
}

OperatorRequest RequestArbiter::Decide(OperatorRequest popped, bool stop_flag, bool local_release,
                                       const TeamSafety& safety) noexcept {
  OperatorRequest req = popped;
  if (stop_flag) req = OperatorRequest::kStop;
  if (req == OperatorRequest::kHold) hold_ = true;
  if (req == OperatorRequest::kCarry || req == OperatorRequest::kStand) hold_ = false;
  if (req == OperatorRequest::kCarry) resumed_count_ = 0;  // the operator's carry: a fresh count
  // Resumes: the team entered carry again (from the sequencer's request of the last period).
  ++period_;
  bool carrying = false;
  for (int i = 0; i < safety.robots(); ++i) carrying = carrying || safety.mode(i) == Mode::kCarry;
  if (carrying && !carrying_ && carried_ && sequencer_carry_) {
    resumed_at_[static_cast<std::size_t>(resumed_count_ % kMaxResumeLimit)] = period_;
    ++resumed_count_;
    resumes_.fetch_add(1, std::memory_order_relaxed);
  }
  carried_ = carried_ || carrying;
  carrying_ = carrying;
  sequencer_carry_ = false;
  if (req == OperatorRequest::kStop) stop_latched_ = true;
  if (local_release && stop_latched_ && req != OperatorRequest::kStop) {
    stop_latched_ = false;
    hold_ = false;
  }
  bool any_fault = false;
  for (int i = 0; i < safety.robots(); ++i) any_fault = any_fault || safety.mode(i) == Mode::kFault;
  fault_seen_ = fault_seen_ || any_fault;
  if (req == OperatorRequest::kReset) reset_left_ = settings_.reset_periods;
  if (reset_left_ > 0) --reset_left_;
  if (!any_fault) reset_left_ = 0;
  // A reset in force (the HAL may still be clearing its fault) wins over a latched stop and
  // over the sequencer, but never over a fresh stop.
  if (reset_left_ > 0 && req != OperatorRequest::kStop) return OperatorRequest::kReset;
  if (stop_latched_) return req == OperatorRequest::kReset ? req : OperatorRequest::kStop;
  if (req != OperatorRequest::kNone || !sequencer_armed()) return req;

  bool any_passive = false, any_damping = false;
  for (int i = 0; i < safety.robots(); ++i) {
    any_passive = any_passive || safety.mode(i) == Mode::kPassive;
    any_damping = any_damping || safety.mode(i) == Mode::kDamping;
  }
  if (any_passive) return OperatorRequest::kEnable;
  if (any_damping) return OperatorRequest::kStand;
  if (safety.AllIn(Mode::kReady) && !hold_) {
    if (carried_ && ResumeLimitReached()) {
      hold_ = true;  // as an operator's hold: an operator's carry (or stand) resumes
      resumes_refused_.fetch_add(1, std::memory_order_relaxed);
      return OperatorRequest::kNone;
    }
    sequencer_carry_ = true;
    return OperatorRequest::kCarry;
  }
  return OperatorRequest::kNone;
}

}  // namespace aclm::firmware
