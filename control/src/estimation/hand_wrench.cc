#include "aclm/control/estimation/hand_wrench.h"

#include <Eigen/LU>
#include <cmath>

namespace aclm::control::estimation {

HandWrenchStatus HandWrenchEstimator::Update(const RobotKinematics& kin, const VecV& qvel, const hal::RobotState& state,
                                             double dt, Vector6d* wrench_on_robot_W) noexcept {
  constexpr int kArm = 6 + hal::kLegJoints;  // first arm column of v
  Vector6d tau;
  for (int j = 0; j < hal::kArmJoints; ++j) tau(j) = state.joints[static_cast<std::size_t>(hal::kLegJoints + j)].tau_est;
  if (!qvel.allFinite() || !tau.allFinite() || !kin.M.allFinite() || !kin.h.allFinite() ||
      !kin.J_hand.allFinite() || !std::isfinite(dt)) {
    have_prev_ = false;
    return HandWrenchStatus::kNonFinite;
  }
  if (!have_prev_ || !(dt > 0.0)) {
    qvel_prev_ = qvel;
    have_prev_ = true;
    // The filter starts at the quasi-static force (no acceleration term yet).
    force_f_ = kin.h.segment<6>(kArm) - tau;
    return HandWrenchStatus::kWarmingUp;
  }
  const VecV qdd = (qvel - qvel_prev_) / dt;
  qvel_prev_ = qvel;
  const Vector6d raw = kin.M.middleRows<6>(kArm) * qdd + kin.h.segment<6>(kArm) - tau;
  const double a = 1.0 - std::exp(-2.0 * M_PI * s_.cutoff_hz * dt);
  force_f_ += a * (raw - force_f_);
  const Eigen::Matrix<double, 6, 6> JaT = kin.J_hand.middleCols<6>(kArm).transpose();
  const Eigen::PartialPivLU<Eigen::Matrix<double, 6, 6>> lu(JaT);
  if (!(lu.rcond() >= s_.min_rcond)) return HandWrenchStatus::kSingular;
  wrench_ = lu.solve(force_f_);
  if (!wrench_.allFinite()) {
    have_prev_ = false;
    return HandWrenchStatus::kNonFinite;
  }
  if (wrench_on_robot_W) *wrench_on_robot_W = wrench_;
  return HandWrenchStatus::kOk;
}

}  // namespace aclm::control::estimation
