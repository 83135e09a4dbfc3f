#pragma once
// Kinematics and dynamics of one B1 + Z1 robot for the WBC, from the robot's own MJCF
// (sim_hal/models/b1_z1.xml) through MuJoCo's model functions into a preallocated mjData.
// Model (RobotModel: mjModel, indices, limits; shared) and data (RobotModelData: mjData,
// scratch; one per user) apart; RobotModelData::Update() is the RT entry point: no
// allocation (mjData is one buffer), no exceptions.
//
// Generalized coordinates (MuJoCo's, fixed joint names, docs/wbc.md):
//   qpos (26) = [p_WB (3), quat_WB wxyz (4), joints 0..18 in HAL order]
//   qvel (25) = [v_WB world (3), ω_B trunk frame (3), joint rates 0..18]
// J̇v: MuJoCo 2.2.2 has no mj_jacDot; we take the forward difference of the site Jacobians
// along the current velocity, J̇v ≈ (J(q ⊕ h v) − J(q)) v / h with h = 1e-6 s (one extra
// kinematics pass; error O(h |v|²); tested against an independent finite difference of the
// site velocity).

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "aclm/hal/types.h"

struct mjModel_;
struct mjData_;

namespace aclm::control {

inline constexpr int kNq = 7 + hal::kJoints;  // 26
inline constexpr int kNv = 6 + hal::kJoints;  // 25

using VecQ = Eigen::Matrix<double, kNq, 1>;
using VecV = Eigen::Matrix<double, kNv, 1>;
using Mat3V = Eigen::Matrix<double, 3, kNv>;
using Mat6V = Eigen::Matrix<double, 6, kNv>;

enum class [[nodiscard]] ModelStatus : std::int32_t {
  kOk = 0,
  kNonFinite = 1,  // non-finite input or output
};

// Everything the WBC reads from the model at the current state (world frame).
struct RobotKinematics {
  Eigen::Matrix<double, kNv, kNv> M;  // (nv × nv) joint-space inertia, armature included
  VecV h;                             // (nv) bias: Coriolis + gravity − passive (damping)
  std::array<Mat3V, hal::kFeet> J_foot;          // (3 × nv) foot sphere centre, linear
  std::array<Eigen::Vector3d, hal::kFeet> Jdv_foot;  // J̇v of the foot points
  std::array<Eigen::Vector3d, hal::kFeet> p_foot;
  std::array<Eigen::Vector3d, hal::kFeet> v_foot;
  Mat6V J_hand;                       // (6 × nv) hand site: rows linear (3), angular (3)
  Eigen::Matrix<double, 6, 1> Jdv_hand;
  Eigen::Vector3d p_hand;
  Eigen::Matrix3d R_hand;
  Eigen::Matrix<double, 6, 1> v_hand;  // [v; ω] world
  Eigen::Vector3d p_trunk;
  Eigen::Matrix3d R_trunk;
  Eigen::Vector3d v_trunk;  // world
  Eigen::Vector3d w_trunk;  // world
  Eigen::Vector3d p_com;    // combined B1 + Z1 CoM
  Eigen::Vector3d v_com;
  Eigen::Vector3d l_com;    // angular momentum about the CoM, world
  Eigen::Vector3d com_offset_B;  // p_com − p_trunk in the trunk frame
  double mass = 0.0;
};

struct JointLimits {
  std::array<double, hal::kJoints> q_min{}, q_max{};
  std::array<double, hal::kJoints> tau_max{};  // symmetric torque limit, N·m
};

// The robot's model: the compiled MJCF, the frame indices, the joint limits and masses.
// Loaded once per robot type and shared, read-only, by every user (the WBC and the
// estimator of each robot; MuJoCo's functions take the model as const). Each user computes
// with its own RobotModelData (Pinocchio's model/data split).
class RobotModel {
 public:
  // Setup: loads and compiles the MJCF (allocates). nullptr and *error naming the file or the
  // missing joint/site on failure.
  static std::shared_ptr<const RobotModel> Load(const std::string& mjcf_path, std::string* error);
  ~RobotModel();
  RobotModel(const RobotModel&) = delete;
  RobotModel& operator=(const RobotModel&) = delete;

  const JointLimits& limits() const noexcept { return limits_; }
  double total_mass() const noexcept { return mass_; }
  // qpos of the "stand" keyframe (or the model default).
  const VecQ& stand_qpos() const noexcept { return stand_qpos_; }
  const mjModel_* mj_model() const noexcept { return m_; }

 private:
  friend class RobotModelData;
  RobotModel() = default;

  mjModel_* m_ = nullptr;
  int trunk_body_ = -1;
  std::array<int, hal::kFeet> foot_site_{};
  int hand_site_ = -1;
  JointLimits limits_;
  double mass_ = 0.0;
  VecQ stand_qpos_;
};

// One user's computation on a shared RobotModel: its mjData and scratch, owned by the thread
// that calls Update. Setup: the constructor allocates the mjData (nothing later does).
class RobotModelData {
 public:
  explicit RobotModelData(std::shared_ptr<const RobotModel> model);
  ~RobotModelData();
  RobotModelData(const RobotModelData&) = delete;
  RobotModelData& operator=(const RobotModelData&) = delete;

  // RT: kinematics and dynamics at (qpos, qvel).
  ModelStatus Update(const VecQ& qpos, const VecV& qvel, RobotKinematics* out) noexcept;

  const RobotModel& model() const noexcept { return *model_; }
  double jacdot_step() const noexcept { return jacdot_h_; }
  void set_jacdot_step(double h) noexcept { jacdot_h_ = h; }

 private:
  void Kinematics(const double* qpos) noexcept;
  void SiteJacobians(std::array<Mat3V, hal::kFeet>* J_foot, Mat6V* J_hand) noexcept;

  std::shared_ptr<const RobotModel> model_;
  mjData_* d_ = nullptr;
  double jacdot_h_ = 1e-6;
  // Scratch (fixed size, no heap on the hot path).
  Eigen::Matrix<double, 3, kNv, Eigen::RowMajor> jacp_, jacr_;
  std::array<Mat3V, hal::kFeet> Jf_plus_;
  Mat6V Jh_plus_;
  VecQ q_scratch_;
};

// Quaternion (w x y z) → rotation matrix; rotation → ZYX Euler [yaw, pitch, roll]; and back.
Eigen::Matrix3d QuatToRotation(const std::array<double, 4>& q_wxyz) noexcept;
Eigen::Vector3d RotationToYawPitchRoll(const Eigen::Matrix3d& R) noexcept;
Eigen::Matrix3d YawPitchRollToRotation(const Eigen::Vector3d& ypr) noexcept;
// log(R) as an axis-angle vector (the orientation error of R_des Rᵀ).
Eigen::Vector3d RotationLog(const Eigen::Matrix3d& R) noexcept;

}  // namespace aclm::control
