#pragma once
// The simulator's trunk state as the WBC's base state (`aclm run --ground-truth`, the WBC
// bench): position, orientation, world velocity, body-frame angular velocity.
// Allocation-free.

#include <Eigen/Core>

#include "aclm/control/robot_model.h"
#include "aclm/control/wbc.h"
#include "aclm/sim_hal/sim_world.h"

namespace aclm::firmware {

inline void BaseFromTruth(const sim_hal::RobotTruth& t, control::BaseState* b) noexcept {
  b->p_WB = Eigen::Vector3d(t.p_WB[0], t.p_WB[1], t.p_WB[2]);
  b->quat_WB = t.quat_WB;
  b->v_WB = Eigen::Vector3d(t.v_WB[0], t.v_WB[1], t.v_WB[2]);
  b->w_B.noalias() = control::QuatToRotation(t.quat_WB).transpose() * Eigen::Vector3d(t.w_WB[0], t.w_WB[1], t.w_WB[2]);
}

inline control::BaseState BaseFromTruth(const sim_hal::RobotTruth& t) noexcept {
  control::BaseState b;
  BaseFromTruth(t, &b);
  return b;
}

}  // namespace aclm::firmware
