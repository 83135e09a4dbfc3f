#include "aclm/sim_hal/sim_robot_hal.h"

namespace aclm::sim_hal {

using hal::HalStatus;
using hal::Lifecycle;

HalStatus SimRobotHal::Activate() noexcept {
  if (robot_ < 0 || robot_ >= world_->robots()) return HalStatus::kInvalidRobot;
  if (world_->lifecycle(robot_) == Lifecycle::kFault) return HalStatus::kFault;
  world_->SetLifecycle(robot_, Lifecycle::kActive);
  return HalStatus::kOk;
}

HalStatus SimRobotHal::Deactivate() noexcept {
  if (robot_ < 0 || robot_ >= world_->robots()) return HalStatus::kInvalidRobot;
  if (world_->lifecycle(robot_) != Lifecycle::kFault) {
    world_->SetLifecycle(robot_, Lifecycle::kInactive);
  }
  return HalStatus::kOk;
}

HalStatus SimRobotHal::ResetFault() noexcept {
  if (robot_ < 0 || robot_ >= world_->robots()) return HalStatus::kInvalidRobot;
  if (world_->lifecycle(robot_) == Lifecycle::kFault) {
    world_->SetLifecycle(robot_, Lifecycle::kInactive);
  }
  return HalStatus::kOk;
}

Lifecycle SimRobotHal::lifecycle() const noexcept {
  if (robot_ < 0 || robot_ >= world_->robots()) return Lifecycle::kInactive;
  return world_->lifecycle(robot_);
}

HalStatus SimRobotHal::Read(hal::RobotState* out) noexcept {
  if (robot_ < 0 || robot_ >= world_->robots()) return HalStatus::kInvalidRobot;
  const bool fresh = world_->LatestState(robot_, out);
  out->seq = ++read_seq_;  // HAL contract: counts Read() calls
  const Lifecycle l = world_->lifecycle(robot_);
  if (l == Lifecycle::kFault) return HalStatus::kFault;
  // Nothing published since the previous Read (wall clock, WBC faster than the stepper):
  // the same readings again, flagged.
  return fresh ? HalStatus::kOk : HalStatus::kStale;
}

HalStatus SimRobotHal::Write(const hal::RobotCommand& cmd) noexcept {
  if (robot_ < 0 || robot_ >= world_->robots()) return HalStatus::kInvalidRobot;
  const Lifecycle l = world_->lifecycle(robot_);
  if (l == Lifecycle::kFault) {
    world_->MarkArrived(robot_);  // the drivers are in damping mode; still arrive in lockstep
    return HalStatus::kFault;
  }
  if (!hal::IsSendable(cmd)) {
    world_->MarkArrived(robot_);  // nothing sent: the previous command stays in force
    return HalStatus::kInvalidCommand;
  }
  world_->SubmitCommand(robot_, cmd);
  return l == Lifecycle::kActive ? HalStatus::kOk : HalStatus::kNotActive;
}

}  // namespace aclm::sim_hal
