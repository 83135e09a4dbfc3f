#include "aclm/firmware/core/operator_requests.h"

namespace aclm::firmware {

OperatorRequest RequestArbiter::Decide(OperatorRequest popped, bool stop_flag, bool local_release,
                                       const TeamSafety& safety) noexcept {
  OperatorRequest req = popped;
  if (stop_flag) req = OperatorRequest::kStop;
  if (req == OperatorRequest::kHold) hold_ = true;
  if (req == OperatorRequest::kCarry || req == OperatorRequest::kStand) hold_ = false;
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
  if (safety.AllIn(Mode::kReady) && !hold_) return OperatorRequest::kCarry;
  return OperatorRequest::kNone;
}

}  // namespace aclm::firmware
