#pragma once
// Small pose helpers shared by the runtime's parts (docs/runtime.md). No allocation.

#include <cmath>

#include <algorithm>
#include <array>

#include <Eigen/Core>

#include "aclm/control/robot_model.h"

namespace aclm::firmware {

// x y z roll pitch yaw from a position and [yaw, pitch, roll].
inline std::array<double, 6> PoseOf(const std::array<double, 3>& p, const Eigen::Vector3d& ypr) {
  return {p[0], p[1], p[2], ypr(2), ypr(1), ypr(0)};
}
// [yaw, pitch, roll] of a unit quaternion (w, x, y, z).
inline Eigen::Vector3d YprOfQuat(const std::array<double, 4>& q) {
  return control::RotationToYawPitchRoll(control::QuatToRotation(q));
}
// An angle in [−π, π].
inline double WrapPi(double a) {
  while (a > M_PI) a -= 2.0 * M_PI;
  while (a < -M_PI) a += 2.0 * M_PI;
  return a;
}

}  // namespace aclm::firmware
