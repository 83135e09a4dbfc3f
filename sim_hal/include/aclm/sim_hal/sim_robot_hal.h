#pragma once
// One robot's RobotHal view of a SimWorld: what a WBC thread holds in a simulated run.
// Read() copies the newest state the stepper published (kStale if nothing new was published
// since the previous Read; stamp_ns is the simulated time of the reading); Write() hands the command to the
// stepper (which plays it through the motor-driver law at physics rate) and, in lockstep,
// counts as this robot's arrival for the period. RT entry points: no allocation, no lock.

#include "aclm/hal/robot_hal.h"
#include "aclm/sim_hal/sim_world.h"

namespace aclm::sim_hal {

class SimRobotHal final : public hal::RobotHal {
 public:
  SimRobotHal(SimWorld* world, int robot) noexcept : world_(world), robot_(robot) {}

  hal::HalStatus Activate() noexcept override;
  hal::HalStatus Deactivate() noexcept override;
  hal::HalStatus ResetFault() noexcept override;
  hal::Lifecycle lifecycle() const noexcept override;
  hal::HalStatus Read(hal::RobotState* out) noexcept override;
  hal::HalStatus Write(const hal::RobotCommand& cmd) noexcept override;

  // Lockstep (--clock sim): block until the stepper has finished the period after `seen`.
  std::uint32_t tick() const noexcept { return world_->tick(); }
  base::RtStatus WaitForTick(std::uint32_t seen, const timespec* abs_deadline = nullptr) noexcept {
    return world_->WaitForTick(seen, abs_deadline);
  }
  int robot() const noexcept { return robot_; }

 private:
  SimWorld* world_;
  int robot_;
  std::uint64_t read_seq_ = 0;
};

}  // namespace aclm::sim_hal
