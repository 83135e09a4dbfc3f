#pragma once
// The hardware abstraction layer of one robot. Each WBC thread owns one RobotHal and calls,
// once per control period: Read() → (estimate, WBC) → Write(). Backends: MuJoCo
// (sim_hal/) and SocketCAN (hal/can/). Read and Write are RT entry points: they never
// allocate, lock or throw; Activate/Deactivate are start-up/shutdown calls and may block.

#include "aclm/hal/types.h"

namespace aclm::hal {

class RobotHal {
 public:
  virtual ~RobotHal() = default;

  // inactive → active. Blocks until the backend is ready (CAN: every motor answered the
  // enter-motor-mode handshake) or its own timeout; kTimeout then.
  virtual HalStatus Activate() noexcept = 0;
  // active → inactive (CAN: exit frames to every motor). Safe to call in any state.
  virtual HalStatus Deactivate() noexcept = 0;
  // fault → inactive, only on an explicit operator request.
  virtual HalStatus ResetFault() noexcept = 0;
  virtual Lifecycle lifecycle() const noexcept = 0;

  // Latest state. kStale when some joint has no fresh reading (its status bits say which).
  virtual HalStatus Read(RobotState* out) noexcept = 0;
  // Sends one command per joint. kInvalidCommand (nothing sent) if !IsSendable(cmd).
  virtual HalStatus Write(const RobotCommand& cmd) noexcept = 0;
};

}  // namespace aclm::hal
