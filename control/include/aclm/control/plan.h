#pragma once
// The plan hand-off MPC → WBC (DESIGN.md "The plan hand-off"): plain data, no planning/
// include, so that the MPC (or the simple reference source) fills it and each WBC samples it.
//   - stamp_ns: time of the state the plan was computed from; t0 its start on the gait clock.
//   - node times t[k]; node k carries the contact mode of [t_k, t_{k+1}).
//   - per robot: the SRB state x_k = [r, ṙ, θ (yaw, pitch, roll), l, p_feet (4 × 3)] ∈ R²⁴
//     and input u_k = [f_feet (4 × 3), ṗ_feet (4 × 3), f_ih, τ_ih] ∈ R³⁰ (f_ih, τ_ih: the
//     handle's wrench ON the robot, world frame), optional feedback gains (not stored yet);
//     the hand target p_ih and the hand orientation per node (from the payload plan).
// Sampling (SampleRobotPlan) interpolates states linearly, holds inputs within a node and
// never interpolates across a mode switch. Fixed capacity, trivially copyable (triple buffer).

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "aclm/control/wbc.h"
#include "aclm/hal/types.h"

namespace aclm::control {

inline constexpr int kPlanMaxNodes = 101;
inline constexpr int kRobotStateDim = 24;
inline constexpr int kRobotInputDim = 30;

struct RobotPlan {
  std::array<Eigen::Matrix<double, kRobotStateDim, 1>, kPlanMaxNodes> x{};
  std::array<Eigen::Matrix<double, kRobotInputDim, 1>, kPlanMaxNodes> u{};
  std::array<std::array<bool, hal::kFeet>, kPlanMaxNodes> contact{};
  bool hand_task = false;  // false: no hand pose target (the arm holds its joints)
  std::array<Eigen::Vector3d, kPlanMaxNodes> p_hand{};  // hand site target, world
  std::array<Eigen::Matrix3d, kPlanMaxNodes> R_hand{};  // hand site orientation target
  double q_gripper = 0.0;
};

struct Plan {
  std::int64_t stamp_ns = 0;  // time of the state the plan was computed from
  double t0 = 0.0;            // plan start on the gait clock, s
  int nodes = 0;
  std::array<double, kPlanMaxNodes> t{};  // node times on the gait clock, s (t[0] = t0)
  int robots = 0;
  std::array<RobotPlan, hal::kMaxRobots> robot{};
};

enum class [[nodiscard]] PlanStatus : std::int32_t {
  kOk = 0,
  kBeforeStart = 1,  // t < t0: the first node was used
  kExpired = 2,      // t beyond the last node: the last node was held
  kInvalid = 3,      // no nodes / robot out of range
};

struct PlanSampleSettings {
  // World-frame inverse inertia of the combined body for ω = R I⁻¹ Rᵀ l (FACTS.md inertia).
  Eigen::Matrix3d inertia_B = (Eigen::Matrix3d() << 1.813, -0.002, -0.545, -0.002, 5.885,
                               -0.001, -0.545, -0.001, 5.702).finished();
  double mass = 60.91;
  double gravity = 9.81;
};

// Fills the WBC reference of robot `i` at gait time `t`. No allocation.
PlanStatus SampleRobotPlan(const Plan& plan, int i, double t, const PlanSampleSettings& settings,
                           WbcReference* ref) noexcept;

}  // namespace aclm::control
