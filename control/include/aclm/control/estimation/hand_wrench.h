#pragma once
// The wrench the payload applies to a robot's hand, from the arm's joint torques (hardware has
// no wrist force sensor; docs/estimation.md "Hand wrench from the arm's torques").
//
// The arm rows a of the floating-base dynamics M q̈ + h = Sᵀτ + Σ J_footᵀ f + J_handᵀ λ hold no
// foot force (the legs' Jacobians have no arm columns), and the hand Jacobian restricted to the
// six arm joints, J_a (6 × 6), is square. So
//   λ = J_a⁻ᵀ (M_a q̈ + h_a − τ_a)
// with τ_a the drivers' torque readings (JointState::tau_est), M_a the arm rows of the mass
// matrix (base and legs coupled in), h_a their bias, and q̈ the difference of consecutive
// generalized velocities. λ = [f; τ] is the wrench ON the robot at the hand site, world frame.
// The generalized force M_a q̈ + h_a − τ_a goes through a first-order low-pass (corner
// `cutoff_hz`, below the 500 Hz loop's Nyquist rate and the 100 Hz planner's) before the solve;
// a J_a too close to singular (reciprocal condition estimate below `min_rcond`) gives no
// estimate.
//
// Settings + state; Update() is an RT entry point (the WBC thread): no allocation, no throw.

#include <Eigen/Core>
#include <cstdint>

#include "aclm/control/robot_model.h"
#include "aclm/hal/types.h"

namespace aclm::control::estimation {

struct HandWrenchSettings {
  double cutoff_hz = 10.0;
  double min_rcond = 1e-3;
};

enum class [[nodiscard]] HandWrenchStatus : std::int32_t {
  kOk = 0,
  kWarmingUp = 1,  // the first sample after a Reset (no velocity difference yet)
  kSingular = 2,   // J_a near singular: no estimate this cycle
  kNonFinite = 3,  // non-finite input: refused, the filter restarts
};

class HandWrenchEstimator {
 public:
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  explicit HandWrenchEstimator(const HandWrenchSettings& settings = {}) : s_(settings) {}
  void Reset() noexcept { have_prev_ = false; }
  // `kin` at the state of `qvel` (RobotModelData::Update), `state` the reading the torques come
  // from, `dt` the time since the last call.
  HandWrenchStatus Update(const RobotKinematics& kin, const VecV& qvel, const hal::RobotState& state, double dt,
                          Vector6d* wrench_on_robot_W) noexcept;
  const Vector6d& wrench() const noexcept { return wrench_; }

 private:
  HandWrenchSettings s_;
  bool have_prev_ = false;
  VecV qvel_prev_ = VecV::Zero();
  Vector6d force_f_ = Vector6d::Zero();  // filtered arm generalized force
  Vector6d wrench_ = Vector6d::Zero();
};

}  // namespace aclm::control::estimation
