#pragma once
// The robot's state estimator (docs/estimation.md): one call per WBC cycle, before the WBC.
//
//   1. checks the inputs (finite joints, valid IMU with a unit quaternion, dt in range)
//   2. kinematics and dynamics at [p̂_WB(prev), R_WB(IMU), q], [v̂_WB(prev), ω_B(gyro), q̇]
//      through the robot's own MJCF (RobotModel, the WBC's wrapper, its own instance):
//      foot positions/velocities relative to the trunk, leg Jacobians, M, bias h, hand pose
//   3. foot forces from the leg rows of the equations of motion,
//      f_F = J_legᵀ⁻¹ (M_leg,: q̈ + h_leg − τ_leg)  (q̈ from filtered differences; optional)
//   4. contact detection (gait schedule, foot height, force; contact_detector.h)
//   5. the base Kalman filter (base_kf.h) with the IMU acceleration and the leg odometry
//   6. the estimate: pose (IMU attitude, yaw unwrapped), twist, feet, contacts, hand pose and
//      twist in world (for the payload-from-grasp estimate, payload_estimator.h)
//
// A failure at any step leaves the previous estimate in place and returns its status; the
// output is then the last good estimate (never a NaN), and the fault is counted. Update() is the
// RT entry point: no allocation, no exceptions, no locks. Create/Initialize are setup.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>

#include "aclm/control/estimation/base_kf.h"
#include "aclm/control/estimation/contact_detector.h"
#include "aclm/control/robot_model.h"
#include "aclm/hal/types.h"

namespace aclm::control {
struct BaseState;
}

namespace aclm::control::estimation {

struct StateEstimatorParams {
  BaseKfParams kf;
  ContactParams contact;
  double nominal_dt = 0.002;        // s: dt of the first update after Initialize
  double max_dt = 0.05;             // s: a larger gap between stamps is invalid input
  double quat_norm_tolerance = 0.05;  // |‖q‖ − 1| above this: invalid IMU sample
  bool force_uses_acceleration = true;  // include M q̈ in the foot-force estimate
  double accel_filter_tau = 0.01;   // s: low-pass on the differenced q̈
  double foot_radius = 0.04;        // m: foot sphere (terrain height + radius = centre height)
  bool rolling_feet = true;         // standing foot spheres roll (base_kf.h u_F); false: fixed
  // A detected stance foot's filter weight (base_kf.h) is
  //   clamp((p − ½) / (trust_probability − ½), 0, 1) · min(1, f_n / (trust_load_fraction · m g)):
  // full from a contact probability of trust_probability up, and a lightly loaded foot (about
  // to lift, just touching) slips and is dragged, so its kinematics are trusted less
  // (docs/estimation.md: 0.25 m g ≈ 150 N for the B1 + Z1, half a trot stance foot's peak
  // load). trust_load_fraction 0: no load weighting.
  double trust_probability = 0.9;
  double trust_load_fraction = 0.25;
};

struct StateEstimate {
  StateEstimate() noexcept {  // Eigen vectors are not zeroed by {}: do it here
    for (std::size_t f = 0; f < hal::kFeet; ++f) {
      p_WF[f].setZero();
      f_WF[f].setZero();
    }
  }
  std::int64_t stamp_ns = 0;
  Eigen::Vector3d p_WB{0, 0, 0};         // trunk origin, world, m
  std::array<double, 4> quat_WB{1, 0, 0, 0};  // w x y z
  Eigen::Matrix3d R_WB = Eigen::Matrix3d::Identity();
  Eigen::Vector3d ypr{0, 0, 0};          // yaw (unwrapped), pitch, roll, rad
  Eigen::Vector3d v_WB{0, 0, 0};         // world, m/s
  Eigen::Vector3d w_B{0, 0, 0};          // trunk frame (gyro), rad/s
  Eigen::Vector3d w_WB{0, 0, 0};         // world, rad/s
  Eigen::Vector3d a_W{0, 0, 0};          // trunk-origin acceleration, world (IMU), m/s²
  Eigen::Matrix<double, 6, 1> std_pv = Eigen::Matrix<double, 6, 1>::Zero();  // σ of p, v
  std::array<Eigen::Vector3d, hal::kFeet> p_WF{};  // filter's foot states, world
  std::array<Eigen::Vector3d, hal::kFeet> f_WF{};  // estimated ground force on each foot, world
  ContactEstimate contact{};
  // The weight each foot's leg-odometry rows had in the last update (0: swinging or gated by
  // the slip check, 1: a loaded, certain stance).
  std::array<double, hal::kFeet> stance_weight{};
  Eigen::Vector3d p_WH{0, 0, 0};         // hand site, world
  Eigen::Matrix3d R_WH = Eigen::Matrix3d::Identity();
  Eigen::Vector3d v_WH{0, 0, 0};         // world
  Eigen::Vector3d w_WH{0, 0, 0};         // world
  Eigen::Vector3d p_WCom{0, 0, 0};       // combined B1 + Z1 CoM, world
};

class StateEstimator {
 public:
  // Shares the robot's model (read-only, e.g. with the WBC of the same robot) and computes with
  // its own RobotModelData (a model's data is never shared across threads). Allocates nothing
  // after construction.
  StateEstimator(std::shared_ptr<const RobotModel> model, const StateEstimatorParams& params);
  ~StateEstimator();
  StateEstimator(const StateEstimator&) = delete;
  StateEstimator& operator=(const StateEstimator&) = delete;

  // Setup: starts the filter at rest with every foot on the ground. The trunk's x, y come from
  // the caller (placement); its z from the kinematics: the feet's mean sphere-centre height is
  // ground_foot_z (flat ground: ground height + foot radius). The attitude is the IMU's.
  EstimatorStatus Initialize(const hal::RobotState& state, double x, double y,
                             double ground_foot_z) noexcept;
  // Setup: starts the filter at a known trunk position and velocity (every foot in contact).
  EstimatorStatus InitializeAt(const hal::RobotState& state, const Eigen::Vector3d& p_WB,
                               const Eigen::Vector3d& v_WB) noexcept;

  // RT: one estimation cycle. `out` (if not null) receives the newest good estimate in every
  // case; the status says whether this cycle updated it. `measured_contact` (optional) replaces
  // the detector's flags: foot contact sensors where a robot has them, or the simulator's truth
  // in ablation tests; the detector still runs (its probabilities are reported).
  EstimatorStatus Update(const hal::RobotState& state, const GaitHint& gait, StateEstimate* out,
                         const std::array<bool, hal::kFeet>* measured_contact = nullptr) noexcept;

  const StateEstimate& estimate() const noexcept { return est_; }
  const StateEstimatorParams& params() const noexcept { return params_; }
  StateEstimatorParams& mutable_params() noexcept { return params_; }
  const ContactDetector& contact_detector() const noexcept { return contact_; }
  const BaseKf& filter() const noexcept { return *kf_; }
  const RobotKinematics& kinematics() const noexcept { return kin_; }
  bool initialized() const noexcept { return kf_->initialized; }
  // Faults are data: counted, the last one kept.
  std::int64_t fault_count() const noexcept { return faults_; }
  EstimatorStatus last_fault() const noexcept { return last_fault_; }
  std::int64_t updates() const noexcept { return updates_; }

 private:
  EstimatorStatus CheckInput(const hal::RobotState& s) const noexcept;
  EstimatorStatus Kinematics(const hal::RobotState& s, const Eigen::Vector3d& p_WB,
                             const Eigen::Vector3d& v_WB) noexcept;
  void FootForces(const hal::RobotState& s, bool with_accel) noexcept;
  void FillEstimate(const hal::RobotState& s) noexcept;
  EstimatorStatus Fail(EstimatorStatus st, StateEstimate* out) noexcept;

  std::shared_ptr<const RobotModel> model_;
  std::unique_ptr<RobotModelData> data_;
  StateEstimatorParams params_;
  std::unique_ptr<BaseKf> kf_;
  ContactDetector contact_;
  RobotKinematics kin_;
  StateEstimate est_;
  LegOdometry legs_;
  Eigen::Matrix3d R_WB_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d a_W_{0, 0, 0};
  VecQ qpos_;
  VecV qvel_, qvel_prev_, qdd_;  // (nv) velocity, previous velocity, filtered acceleration
  std::array<Eigen::Vector3d, hal::kFeet> f_WF_{};
  std::int64_t last_stamp_ns_ = 0;
  bool have_prev_ = false;
  std::int64_t faults_ = 0;
  EstimatorStatus last_fault_ = EstimatorStatus::kOk;
  std::int64_t updates_ = 0;
};

// Yaw continuation: the angle equal to `yaw` modulo 2π that is closest to `previous`.
double UnwrapYaw(double yaw, double previous) noexcept;

// The WBC's floating-base input from an estimate.
void ToBaseState(const StateEstimate& est, BaseState* base) noexcept;

}  // namespace aclm::control::estimation
