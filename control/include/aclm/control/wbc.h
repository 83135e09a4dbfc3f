#pragma once
// Wrench-aware whole-body controller of one robot (paper sec. "Wrench-Aware Whole-Body
// Control"; docs/wbc.md). Per control cycle (500 Hz):
//   model update (MuJoCo) → 4-level HQP over x = [q̈ (25); f_stance (3 per stance foot);
//   λ_hand (6)] with τ eliminated → τ recovery and the equations-of-motion residual check →
//   IK for joint references → τ_ff + low-gain PD as a hal::RobotCommand.
// HQP levels (index 0 is the paper's "level 1" split in two so that the floating-base
// equations of motion can never be traded against anything):
//   0  floating-base EoM (6 rows)
//   1  stance no-motion J_f q̈ + J̇_f v = 0, arm wrench tracking λ_hand = (f_ih, τ_ih);
//      torque limits, stance friction pyramids, hand wrench box (inequalities)
//   2  base pose (trunk, from the CoM target and the CoM→trunk offset), swing feet, hand
//      pose, gripper
//   3  stance force tracking, acceleration regularisation
// Swing-foot forces are not variables (they are zero by construction). λ_hand is the wrench
// the handle exerts ON the robot (DESIGN.md), world frame, torque about the hand site.
// Step() is the RT entry point: no allocation, no exceptions; everything is created in the
// constructor.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <memory>

#include "aclm/control/hqp.h"
#include "aclm/control/robot_model.h"
#include "aclm/hal/types.h"

namespace aclm::control {

inline constexpr int kWbcMaxVars = kNv + 3 * hal::kFeet + 6;  // 43

enum class [[nodiscard]] WbcStatus : std::int32_t {
  kOk = 0,
  kFallback = 1,       // HQP failed (iteration cap / non-finite): last good command re-sent
  kResidualFault = 2,  // EoM residual above tolerance: last good command re-sent
  kModelFault = 3,     // non-finite state: last good command (or damping) re-sent
  kBuildError = 4,     // the task stack exceeded the HQP capacity (a bug)
};

constexpr const char* ToString(WbcStatus s) noexcept {
  switch (s) {
    case WbcStatus::kOk: return "ok";
    case WbcStatus::kFallback: return "fallback";
    case WbcStatus::kResidualFault: return "residual fault";
    case WbcStatus::kModelFault: return "model fault";
    case WbcStatus::kBuildError: return "build error";
  }
  return "unknown";
}

struct WbcSettings {
  double control_period = 0.002;  // s
  double friction_coeff = 0.5;    // stance friction pyramid |f_t| ≤ μ f_z (per axis)
  double fz_min = 5.0;            // N, stance normal force lower bound
  double fz_max = 1200.0;         // N
  double hand_force_max = 200.0;  // N, per axis (hand wrench box)
  double hand_torque_max = 30.0;  // N·m, per axis
  // Task-space PD (accelerations).
  double kp_base_pos = 150.0, kd_base_pos = 25.0;
  double kp_base_rot = 200.0, kd_base_rot = 30.0;
  double kp_swing = 500.0, kd_swing = 45.0;
  double kp_hand = 100.0, kd_hand = 20.0;
  double kp_gripper = 100.0, kd_gripper = 20.0;
  // Level 3 weights.
  double w_force = 0.05;   // per N of force error
  double w_qdd = 0.01;     // per rad/s² (and m/s²) of acceleration
  // The same level's arm rows ask for q̈ = kp (q_posture − q) − kd q̇ instead of 0 when the
  // reference has an arm posture: in the null space of the hand pose only (docs/wbc.md
  // "Arm posture").
  double kp_arm_posture = 25.0, kd_arm_posture = 10.0;
  // Joint command (motor-driver PD around the IK references).
  double kp_leg = 40.0, kd_leg = 2.0;
  double kp_arm = 20.0, kd_arm = 0.8;
  double kp_gripper_joint = 10.0, kd_gripper_joint = 0.3;
  double ik_max_step = 0.2;     // rad, per joint per cycle
  double ik_damping = 1e-4;     // damped least squares of the arm IK
  // Weight of the arm posture in the arm IK (WbcReference::arm_posture): it decides the
  // directions the hand pose leaves weakly determined. Without it, carrying through the
  // narrow 90° turn, robot 0's base yaw (arm_1) and wrist yaw (arm_5) wandered in opposite
  // directions to ±1.35 rad, past arm_5's limit, with the hand on its target the whole time
  // (docs/wbc.md "Arm posture").
  double ik_posture_weight = 1e-3;
  // Horizon of the joint position limits' acceleration bounds (level 1): a joint moving
  // at q̇ towards a bound starts braking T q̇ before it (docs/wbc.md "Joint limits").
  double joint_limit_horizon = 0.1;  // s
  double residual_tolerance = 1e-8;  // relative EoM residual
  // HQP settings; the iteration cap is raised to 300 for the WBC (a cold, infeasible wrench
  // request adds its saturated torque rows one by one; warm-started cycles need ≈ 10–30).
  HqpSettings hqp = [] {
    HqpSettings h;
    h.max_iterations = 300;
    return h;
  }();
};

// What the WBC tracks this cycle (interpolated from the plan by the caller). World frame.
struct WbcReference {
  std::array<bool, hal::kFeet> stance{true, true, true, true};
  Eigen::Vector3d r{0, 0, 0.48}, dr{0, 0, 0}, ddr{0, 0, 0};  // combined-body CoM
  Eigen::Vector3d ypr{0, 0, 0};                              // trunk yaw, pitch, roll
  Eigen::Vector3d w{0, 0, 0}, dw{0, 0, 0};                   // trunk angular velocity, world
  std::array<Eigen::Vector3d, hal::kFeet> p_foot{}, v_foot{}, a_foot{};
  std::array<Eigen::Vector3d, hal::kFeet> f_foot{};  // ground force ON the foot (stance)
  // Unit normal of the ground under each stance foot (world): the friction pyramid and the
  // normal-force bounds are taken about it (on a slope or a step's edge the +z pyramid
  // admits forces that slide the foot and refuses ones that hold it).
  std::array<Eigen::Vector3d, hal::kFeet> n_foot{Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ(),
                                                 Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ()};
  bool hand_pose_task = true;
  Eigen::Vector3d p_hand{0.6, 0, 0.6}, v_hand{0, 0, 0}, a_hand{0, 0, 0};
  Eigen::Matrix3d R_hand = Eigen::Matrix3d::Identity();
  Eigen::Vector3d w_hand{0, 0, 0};
  Eigen::Vector3d f_hand{0, 0, 0}, tau_hand{0, 0, 0};  // handle wrench ON the robot
  double q_gripper = 0.0;
  // Arm joint posture the IK falls back on where the hand pose does not decide (arm_1..arm_6,
  // rad); NaN: none (plain damped least squares).
  std::array<double, hal::kArmJoints> arm_posture{kNoPosture, kNoPosture, kNoPosture,
                                                  kNoPosture, kNoPosture, kNoPosture};
  static constexpr double kNoPosture = std::numeric_limits<double>::quiet_NaN();
};

// Floating-base state from the estimator.
struct BaseState {
  Eigen::Vector3d p_WB{0, 0, 0.48};
  std::array<double, 4> quat_WB{1, 0, 0, 0};
  Eigen::Vector3d v_WB{0, 0, 0};  // world
  Eigen::Vector3d w_B{0, 0, 0};   // trunk frame (the IMU gyro)
};

struct WbcDiagnostics {
  WbcStatus status = WbcStatus::kOk;
  HqpStatus hqp_status = HqpStatus::kOk;
  int hqp_iterations = 0;
  int num_vars = 0;
  int stance_feet = 0;
  double eom_residual = 0.0;  // relative, all rows, after τ recovery
  int torque_clamped = 0;     // joints whose τ_ff was clamped to the limit
  double base_pos_error = 0.0, base_rot_error = 0.0;  // m, rad (trunk)
  std::array<double, hal::kFeet> foot_error{};          // m
  double hand_pos_error = 0.0, hand_rot_error = 0.0;
  std::int64_t model_ns = 0, hqp_ns = 0, ik_ns = 0, total_ns = 0;  // thread CPU
  std::int64_t faults = 0;  // cycles that fell back, since construction
};

class Wbc {
 public:
  // Shares the robot's model (read-only; the estimator of the same robot may hold it too) and
  // computes with its own RobotModelData. Allocates that and the HQP problem/workspace (once).
  Wbc(std::shared_ptr<const RobotModel> model, const WbcSettings& settings);
  ~Wbc();

  // RT: one control cycle. Always writes a sendable command (the last good one, or the
  // damping command before the first success, when the cycle fails).
  WbcStatus Step(const hal::RobotState& joints, const BaseState& base, const WbcReference& ref,
                 hal::RobotCommand* command) noexcept;

  const WbcDiagnostics& diagnostics() const noexcept { return diag_; }
  const RobotKinematics& kinematics() const noexcept { return kin_; }
  const HqpProblem& problem() const noexcept { return *problem_; }
  const HqpSolution& solution() const noexcept { return *solution_; }
  const RobotModel& model() const noexcept { return *model_; }
  RobotModelData& model_data() noexcept { return *data_; }
  const WbcSettings& settings() const noexcept { return settings_; }
  WbcSettings& mutable_settings() noexcept { return settings_; }
  // Results of the last successful cycle.
  const VecV& qdd() const noexcept { return qdd_; }
  const Eigen::Matrix<double, hal::kJoints, 1>& tau() const noexcept { return tau_; }
  const Eigen::Matrix<double, 6, 1>& hand_wrench() const noexcept { return lambda_hand_; }
  const std::array<Eigen::Vector3d, hal::kFeet>& foot_forces() const noexcept { return f_foot_; }
  // The generalized state used in the last cycle.
  const VecQ& qpos() const noexcept { return qpos_; }
  const VecV& qvel() const noexcept { return qvel_; }

  // Stages (Step() runs them in order; public for the benchmark and tests).
  ModelStatus UpdateModel(const hal::RobotState& joints, const BaseState& base) noexcept;
  bool BuildProblem(const WbcReference& ref) noexcept;
  HqpStatus SolveProblem() noexcept;
  bool RecoverTorques() noexcept;  // τ, forces, residual check
  void Synthesize(const WbcReference& ref, hal::RobotCommand* command) noexcept;  // IK + PD

 private:
  void CarryWarmStartOver(int old_mask, int new_mask) noexcept;

  std::shared_ptr<const RobotModel> model_;
  std::unique_ptr<RobotModelData> data_;
  WbcSettings settings_;
  RobotKinematics kin_;
  std::unique_ptr<HqpProblem> problem_;
  std::unique_ptr<HqpWorkspace> workspace_;
  std::unique_ptr<HqpSolution> solution_;
  WbcDiagnostics diag_;
  VecQ qpos_;
  VecV qvel_;
  VecV qdd_;
  Eigen::Matrix<double, hal::kJoints, 1> tau_;
  Eigen::Matrix<double, 6, 1> lambda_hand_;
  std::array<Eigen::Vector3d, hal::kFeet> f_foot_{};
  std::array<int, hal::kFeet> force_col_{};  // column of foot f's force (−1: swing)
  int hand_col_ = 0;
  int n_ = 0;
  int previous_stance_mask_ = -1;
  hal::RobotCommand last_good_{};
  bool have_good_ = false;
};

}  // namespace aclm::control
