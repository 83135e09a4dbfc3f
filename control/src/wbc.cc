#include "aclm/control/wbc.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "aclm/base/periodic_timer.h"

namespace aclm::control {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

// A usable ground normal: unit length, pointing up, at most ~60° from +z; otherwise +z (a
// caller's bad normal must not turn the friction pyramid inside out).
Eigen::Vector3d GroundNormalOrUp(const Eigen::Vector3d& n) noexcept {
  const double len = n.norm();
  if (!std::isfinite(len) || len < 1e-6) return Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d u = n / len;
  return u.z() >= 0.5 ? u : Eigen::Vector3d::UnitZ();
}
constexpr int kLegDof0 = 6;                      // first leg dof in qvel
constexpr int kArmDof0 = 6 + hal::kLegJoints;    // 18
constexpr int kGripperDof = 6 + hal::kGripperJoint;  // 24

// The reference's arm posture is in force: a hand pose to leave it to, every joint given.
bool UsesArmPosture(const WbcReference& ref) noexcept {
  if (!ref.hand_pose_task) return false;
  for (double q : ref.arm_posture) {
    if (!std::isfinite(q)) return false;
  }
  return true;
}
}  // namespace

Wbc::Wbc(std::shared_ptr<const RobotModel> model, const WbcSettings& settings)
    : model_(std::move(model)),
      data_(std::make_unique<RobotModelData>(model_)),
      settings_(settings),
      problem_(std::make_unique<HqpProblem>()),
      workspace_(std::make_unique<HqpWorkspace>()),
      solution_(std::make_unique<HqpSolution>()) {
  qpos_ = model_->stand_qpos();
  qvel_.setZero();
  qdd_.setZero();
  tau_.setZero();
  lambda_hand_.setZero();
  for (auto& f : f_foot_) f.setZero();
  problem_->A.setZero();
  problem_->C.setZero();
}

Wbc::~Wbc() = default;

ModelStatus Wbc::UpdateModel(const hal::RobotState& joints, const BaseState& base) noexcept {
  qpos_.head<3>() = base.p_WB;
  for (int i = 0; i < 4; ++i) qpos_(3 + i) = base.quat_WB[static_cast<std::size_t>(i)];
  qpos_.segment<4>(3).normalize();
  qvel_.head<3>() = base.v_WB;
  qvel_.segment<3>(3) = base.w_B;
  for (int j = 0; j < hal::kJoints; ++j) {
    qpos_(7 + j) = joints.joints[static_cast<std::size_t>(j)].q;
    qvel_(6 + j) = joints.joints[static_cast<std::size_t>(j)].dq;
  }
  return data_->Update(qpos_, qvel_, &kin_);
}

bool Wbc::BuildProblem(const WbcReference& ref) noexcept {
  const WbcSettings& s = settings_;
  const RobotKinematics& k = kin_;
  const JointLimits& lim = model_->limits();
  int ns = 0;
  int mask = 0;
  for (int f = 0; f < hal::kFeet; ++f) {
    if (ref.stance[static_cast<std::size_t>(f)]) {
      force_col_[static_cast<std::size_t>(f)] = kNv + 3 * ns;
      ++ns;
      mask |= 1 << f;
    } else {
      force_col_[static_cast<std::size_t>(f)] = -1;
    }
  }
  hand_col_ = kNv + 3 * ns;
  n_ = hand_col_ + 6;
  const int old_mask = previous_stance_mask_;
  previous_stance_mask_ = mask;
  diag_.num_vars = n_;
  diag_.stance_feet = ns;
  HqpProblem& pb = *problem_;
  pb.Reset(n_);
  int r;

  // ---- level 0: floating-base equations of motion ----------------------------------------
  if (!pb.BeginLevel() || (r = pb.AddEqRows(6)) < 0) return false;
  pb.A.block<6, kNv>(r, 0) = k.M.topRows<6>();
  for (int f = 0; f < hal::kFeet; ++f) {
    const int c = force_col_[static_cast<std::size_t>(f)];
    if (c >= 0) pb.A.block<6, 3>(r, c) = -k.J_foot[static_cast<std::size_t>(f)].leftCols<6>().transpose();
  }
  pb.A.block<6, 6>(r, hand_col_) = -k.J_hand.leftCols<6>().transpose();
  pb.b.segment<6>(r) = -k.h.head<6>();

  // ---- level 1: contacts, wrench, limits --------------------------------------------------
  if (!pb.BeginLevel()) return false;
  for (int f = 0; f < hal::kFeet; ++f) {
    if (force_col_[static_cast<std::size_t>(f)] < 0) continue;
    if ((r = pb.AddEqRows(3)) < 0) return false;
    pb.A.block<3, kNv>(r, 0) = k.J_foot[static_cast<std::size_t>(f)];
    pb.b.segment<3>(r) = -k.Jdv_foot[static_cast<std::size_t>(f)];
  }
  if ((r = pb.AddEqRows(6)) < 0) return false;
  pb.A.block<6, 6>(r, hand_col_).setIdentity();
  pb.b.segment<3>(r) = ref.f_hand;
  pb.b.segment<3>(r + 3) = ref.tau_hand;
  // Torque limits: τ = M_a q̈ + h_a − J_aᵀ λ ∈ [−τ_max, τ_max].
  if ((r = pb.AddIneqRows(hal::kJoints)) < 0) return false;
  pb.C.block<hal::kJoints, kNv>(r, 0) = k.M.bottomRows<hal::kJoints>();
  for (int f = 0; f < hal::kFeet; ++f) {
    const int c = force_col_[static_cast<std::size_t>(f)];
    if (c >= 0) {
      pb.C.block<hal::kJoints, 3>(r, c) =
          -k.J_foot[static_cast<std::size_t>(f)].rightCols<hal::kJoints>().transpose();
    }
  }
  pb.C.block<hal::kJoints, 6>(r, hand_col_) = -k.J_hand.rightCols<hal::kJoints>().transpose();
  for (int j = 0; j < hal::kJoints; ++j) {
    const double tmax = lim.tau_max[static_cast<std::size_t>(j)];
    pb.l(r + j) = -tmax - k.h(6 + j);
    pb.u(r + j) = tmax - k.h(6 + j);
  }
  // Friction pyramids of the stance feet about the ground normal n under each foot, with the
  // tangents t1 (the world x axis projected on the ground plane) and t2 = n × t1:
  // ±t·f ≤ μ n·f, fz_min ≤ n·f ≤ fz_max. On flat ground (n = +z) these are the axis rows.
  const double mu = s.friction_coeff;
  for (int f = 0; f < hal::kFeet; ++f) {
    const int c = force_col_[static_cast<std::size_t>(f)];
    if (c < 0) continue;
    const Eigen::Vector3d n = GroundNormalOrUp(ref.n_foot[static_cast<std::size_t>(f)]);
    const Eigen::Vector3d t1 = (Eigen::Vector3d::UnitX() - n.x() * n).normalized();
    const Eigen::Vector3d t2 = n.cross(t1);
    if ((r = pb.AddIneqRows(5)) < 0) return false;
    pb.C.block<1, 3>(r, c) = (t1 - mu * n).transpose();      pb.u(r) = 0.0;
    pb.C.block<1, 3>(r + 1, c) = (-t1 - mu * n).transpose(); pb.u(r + 1) = 0.0;
    pb.C.block<1, 3>(r + 2, c) = (t2 - mu * n).transpose();  pb.u(r + 2) = 0.0;
    pb.C.block<1, 3>(r + 3, c) = (-t2 - mu * n).transpose(); pb.u(r + 3) = 0.0;
    pb.C.block<1, 3>(r + 4, c) = n.transpose();  pb.l(r + 4) = s.fz_min;   pb.u(r + 4) = s.fz_max;
  }
  // Hand wrench box (the arm contact's admissible set for a welded grasp).
  if ((r = pb.AddIneqRows(6)) < 0) return false;
  for (int i = 0; i < 6; ++i) {
    pb.C(r + i, hand_col_ + i) = 1.0;
    const double m = i < 3 ? s.hand_force_max : s.hand_torque_max;
    pb.l(r + i) = -m;
    pb.u(r + i) = m;
  }

  // ---- level 2: base pose, swing feet, hand pose, joint limits, gripper -------------------
  if (!pb.BeginLevel()) return false;
  const Eigen::Matrix3d R_des = YawPitchRollToRotation(ref.ypr);
  const Eigen::Vector3d off_W = R_des * k.com_offset_B;
  const Eigen::Vector3d p_trunk_des = ref.r - off_W;
  const Eigen::Vector3d v_trunk_des = ref.dr - ref.w.cross(off_W);
  const Eigen::Vector3d e_pos = p_trunk_des - k.p_trunk;
  const Eigen::Vector3d e_rot = RotationLog(R_des * k.R_trunk.transpose());
  diag_.base_pos_error = e_pos.norm();
  diag_.base_rot_error = e_rot.norm();
  if ((r = pb.AddEqRows(6)) < 0) return false;
  // Trunk origin acceleration is q̈[0:3]; world angular acceleration is R q̈[3:6] (J̇v = 0 for
  // the free joint's coordinates).
  pb.A.block<3, 3>(r, 0).setIdentity();
  // Trunk origin = CoM − R c_B: its acceleration is r̈ − α × c_W − ω × (ω × c_W).
  const Eigen::Vector3d a_trunk_ff = ref.ddr - ref.dw.cross(off_W) - ref.w.cross(ref.w.cross(off_W));
  pb.b.segment<3>(r) = a_trunk_ff + s.kp_base_pos * e_pos + s.kd_base_pos * (v_trunk_des - k.v_trunk);
  pb.A.block<3, 3>(r + 3, 3) = k.R_trunk;
  pb.b.segment<3>(r + 3) = ref.dw + s.kp_base_rot * e_rot + s.kd_base_rot * (ref.w - k.w_trunk);
  for (int f = 0; f < hal::kFeet; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    diag_.foot_error[fi] = (ref.p_foot[fi] - k.p_foot[fi]).norm();
    if (force_col_[fi] >= 0) continue;
    if ((r = pb.AddEqRows(3)) < 0) return false;
    pb.A.block<3, kNv>(r, 0) = k.J_foot[fi];
    pb.b.segment<3>(r) = ref.a_foot[fi] + s.kp_swing * (ref.p_foot[fi] - k.p_foot[fi]) +
                         s.kd_swing * (ref.v_foot[fi] - k.v_foot[fi]) - k.Jdv_foot[fi];
  }
  const Eigen::Vector3d e_hand_p = ref.p_hand - k.p_hand;
  const Eigen::Vector3d e_hand_r = RotationLog(ref.R_hand * k.R_hand.transpose());
  diag_.hand_pos_error = e_hand_p.norm();
  diag_.hand_rot_error = e_hand_r.norm();
  if (ref.hand_pose_task) {
    if ((r = pb.AddEqRows(6)) < 0) return false;
    pb.A.block<6, kNv>(r, 0) = k.J_hand;
    pb.b.segment<3>(r) = ref.a_hand + s.kp_hand * e_hand_p +
                         s.kd_hand * (ref.v_hand - k.v_hand.head<3>()) - k.Jdv_hand.head<3>();
    pb.b.segment<3>(r + 3) = s.kp_hand * e_hand_r + s.kd_hand * (ref.w_hand - k.v_hand.tail<3>()) -
                             k.Jdv_hand.tail<3>();
  }
  // Joint position limits of the legs and the arm (the gripper closes onto its stop by
  // design), as acceleration bounds in the tasks' level: q + q̇ T + ½ q̈ T² stays in
  // [q_min, q_max] over the horizon T where the tasks allow it. Before them only the IK's
  // clamped targets stood between a joint and its range, and a hand task's feedforward
  // torque pushed past it. In level 1 (above the tasks) they tipped the trunk over in the
  // narrow turn: docs/wbc.md "Joint limits".
  {
    constexpr int kLimited = hal::kLegJoints + hal::kArmJoints;
    if ((r = pb.AddIneqRows(kLimited)) < 0) return false;
    const double T = s.joint_limit_horizon;
    const double g = 2.0 / (T * T);
    for (int j = 0; j < kLimited; ++j) {
      const std::size_t ji = static_cast<std::size_t>(j);
      const double q_next = qpos_(7 + j) + qvel_(kLegDof0 + j) * T;
      pb.C(r + j, kLegDof0 + j) = 1.0;
      pb.l(r + j) = g * (lim.q_min[ji] - q_next);
      pb.u(r + j) = g * (lim.q_max[ji] - q_next);
    }
  }
  if ((r = pb.AddEqRows(1)) < 0) return false;
  pb.A(r, kGripperDof) = 1.0;
  pb.b(r) = s.kp_gripper * (ref.q_gripper - qpos_(7 + hal::kGripperJoint)) -
            s.kd_gripper * qvel_(kGripperDof);

  // ---- level 3: stance forces, regularisation ---------------------------------------------
  if (!pb.BeginLevel()) return false;
  for (int f = 0; f < hal::kFeet; ++f) {
    const int c = force_col_[static_cast<std::size_t>(f)];
    if (c < 0) continue;
    if ((r = pb.AddEqRows(3)) < 0) return false;
    pb.A.block<3, 3>(r, c).setIdentity();
    pb.A.block<3, 3>(r, c) *= s.w_force;
    pb.b.segment<3>(r) = s.w_force * ref.f_foot[static_cast<std::size_t>(f)];
  }
  if ((r = pb.AddEqRows(kNv)) < 0) return false;
  pb.A.block<kNv, kNv>(r, 0).setIdentity();
  pb.A.block<kNv, kNv>(r, 0) *= s.w_qdd;
  if (UsesArmPosture(ref)) {
    for (int j = 0; j < hal::kArmJoints; ++j) {
      const int d = kArmDof0 + j;
      pb.b(r + d) = s.w_qdd * (s.kp_arm_posture * (ref.arm_posture[static_cast<std::size_t>(j)] -
                                                   qpos_(7 + hal::kLegJoints + j)) -
                               s.kd_arm_posture * qvel_(d));
    }
  }
  if (mask != old_mask) CarryWarmStartOver(old_mask, mask);
  return true;
}

// The stance set changed: force columns and friction rows came or went. The HQP's warm start
// (previous x per level, working sets, regime guesses) is carried over to the new layout rather
// than dropped: a cold solve after every switch was the WBC's p99 (1 % of a trot's cycles).
// Layout (BuildProblem): variables [q̈ (kNv); 3 per stance foot in foot order; hand (6)];
// inequality rows [torque (kJoints); 5 per stance foot; hand box (6) | joint limits].
void Wbc::CarryWarmStartOver(int old_mask, int new_mask) noexcept {
  if (old_mask < 0) {
    workspace_->ClearWarmStart();
    return;
  }
  std::array<int, hal::kFeet> old_index{}, new_index{};  // rank among the stance feet, or −1
  int ns_old = 0, ns_new = 0;
  for (int f = 0; f < hal::kFeet; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    old_index[fi] = (old_mask >> f) & 1 ? ns_old++ : -1;
    new_index[fi] = (new_mask >> f) & 1 ? ns_new++ : -1;
  }
  std::array<int, kHqpMaxVars> var_from;
  var_from.fill(-1);
  for (int j = 0; j < kNv; ++j) var_from[static_cast<std::size_t>(j)] = j;
  for (int f = 0; f < hal::kFeet; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    if (new_index[fi] < 0 || old_index[fi] < 0) continue;
    for (int i = 0; i < 3; ++i) {
      var_from[static_cast<std::size_t>(kNv + 3 * new_index[fi] + i)] = kNv + 3 * old_index[fi] + i;
    }
  }
  for (int i = 0; i < 6; ++i) var_from[static_cast<std::size_t>(hand_col_ + i)] = kNv + 3 * ns_old + i;
  std::array<int, kHqpMaxIneqRows> ineq_from;
  ineq_from.fill(-1);
  constexpr int kTorque = hal::kJoints;
  for (int i = 0; i < kTorque; ++i) ineq_from[static_cast<std::size_t>(i)] = i;
  for (int f = 0; f < hal::kFeet; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    if (new_index[fi] < 0 || old_index[fi] < 0) continue;
    for (int i = 0; i < 5; ++i) {
      ineq_from[static_cast<std::size_t>(kTorque + 5 * new_index[fi] + i)] = kTorque + 5 * old_index[fi] + i;
    }
  }
  // The hand box and the joint-limit rows after it keep their order.
  const int tail_new = kTorque + 5 * ns_new, tail_old = kTorque + 5 * ns_old;
  for (int i = tail_new; i < problem_->TotalIneqRows(); ++i) {
    ineq_from[static_cast<std::size_t>(i)] = tail_old + (i - tail_new);
  }
  workspace_->RemapWarmStart(*problem_, var_from.data(), ineq_from.data());
}

HqpStatus Wbc::SolveProblem() noexcept {
  const HqpStatus st = SolveHqp(*problem_, settings_.hqp, workspace_.get(), solution_.get());
  diag_.hqp_status = st;
  diag_.hqp_iterations = solution_->iterations;
  return st;
}

bool Wbc::RecoverTorques() noexcept {
  const RobotKinematics& k = kin_;
  const Eigen::Matrix<double, kHqpMaxVars, 1>& x = solution_->x;
  qdd_ = x.head<kNv>();
  VecV g = k.J_hand.transpose() * x.segment<6>(hand_col_);
  lambda_hand_ = x.segment<6>(hand_col_);
  for (int f = 0; f < hal::kFeet; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    if (force_col_[fi] >= 0) {
      f_foot_[fi] = x.segment<3>(force_col_[fi]);
      g.noalias() += k.J_foot[fi].transpose() * f_foot_[fi];
    } else {
      f_foot_[fi].setZero();
    }
  }
  VecV full = k.h - g;
  full.noalias() += k.M * qdd_;
  tau_ = full.tail<hal::kJoints>();
  // Residual of M q̈ + h = Sᵀτ + Jᵀλ on all rows (the actuated rows vanish by construction
  // up to round-off; the floating-base rows show how exactly level 0 was met).
  VecV res = full;
  res.tail<hal::kJoints>() -= tau_;
  const double scale = (k.M * qdd_).norm() + k.h.norm() + g.norm() + 1e-9;
  diag_.eom_residual = res.norm() / scale;
  return std::isfinite(diag_.eom_residual) && diag_.eom_residual <= settings_.residual_tolerance;
}

void Wbc::Synthesize(const WbcReference& ref, hal::RobotCommand* cmd) noexcept {
  const WbcSettings& s = settings_;
  const RobotKinematics& k = kin_;
  const JointLimits& lim = model_->limits();
  const Eigen::Matrix3d R_des = YawPitchRollToRotation(ref.ypr);
  const Eigen::Vector3d off_W = R_des * k.com_offset_B;
  const Eigen::Vector3d p_trunk_des = ref.r - off_W;
  const Eigen::Vector3d v_trunk_des = ref.dr - ref.w.cross(off_W);
  const Eigen::Matrix3d Rt = k.R_trunk.transpose();
  auto clamp_step = [&](double d) { return std::clamp(d, -s.ik_max_step, s.ik_max_step); };

  // Legs: one Newton step of each leg's IK per cycle, in the trunk frame, towards the foot
  // position relative to the desired trunk pose (stance feet: where they stand).
  for (int f = 0; f < hal::kFeet; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    const bool stance = ref.stance[fi];
    const Eigen::Vector3d p_target = stance ? k.p_foot[fi] : ref.p_foot[fi];
    const Eigen::Vector3d v_target = stance ? Eigen::Vector3d::Zero() : ref.v_foot[fi];
    const Eigen::Vector3d pb_des = R_des.transpose() * (p_target - p_trunk_des);
    const Eigen::Vector3d pb_cur = Rt * (k.p_foot[fi] - k.p_trunk);
    const Eigen::Vector3d vb_des =
        R_des.transpose() * (v_target - v_trunk_des - ref.w.cross(p_target - p_trunk_des));
    const Eigen::Matrix3d J_B = Rt * k.J_foot[fi].block<3, 3>(0, kLegDof0 + 3 * f);
    Eigen::Vector3d dq = Eigen::Vector3d::Zero();
    Eigen::Vector3d dq_ref = Eigen::Vector3d::Zero();
    const double det = J_B.determinant();
    if (std::abs(det) > 1e-6) {
      const Eigen::Matrix3d J_inv = J_B.inverse();
      dq = J_inv * (pb_des - pb_cur);
      dq_ref = J_inv * vb_des;
    }
    for (int j = 0; j < 3; ++j) {
      const int joint = 3 * f + j;
      const std::size_t ji = static_cast<std::size_t>(joint);
      hal::JointCommand& jc = cmd->joints[ji];
      jc.q_des = std::clamp(qpos_(7 + joint) + clamp_step(dq(j)), lim.q_min[ji], lim.q_max[ji]);
      jc.dq_des = dq_ref(j);
      jc.kp = s.kp_leg;
      jc.kd = s.kd_leg;
    }
  }

  // Arm: damped least squares on the arm's columns of the hand Jacobian, towards the hand
  // target; velocity reference removes the motion the base and legs induce.
  {
    const Eigen::Matrix<double, 6, 6> J_arm = k.J_hand.block<6, 6>(0, kArmDof0);
    Eigen::Matrix<double, 6, 1> e = Eigen::Matrix<double, 6, 1>::Zero();
    Eigen::Matrix<double, 6, 1> v_rel = Eigen::Matrix<double, 6, 1>::Zero();
    if (ref.hand_pose_task) {
      e.head<3>() = ref.p_hand - k.p_hand;
      e.tail<3>() = RotationLog(ref.R_hand * k.R_hand.transpose());
      v_rel.head<3>() = ref.v_hand;
      v_rel.tail<3>() = ref.w_hand;
      v_rel.noalias() -= k.J_hand.leftCols<kArmDof0>() * qvel_.head<kArmDof0>();
    }
    // min |J dq − e|² + λ|dq|² + w|q + dq − q_posture|²: the posture decides only what the
    // hand pose leaves (nearly) free.
    Eigen::Matrix<double, 6, 1> pull = Eigen::Matrix<double, 6, 1>::Zero();
    double w_posture = 0.0;
    if (UsesArmPosture(ref)) {
      w_posture = s.ik_posture_weight;
      for (int j = 0; j < hal::kArmJoints; ++j) {
        pull(j) = ref.arm_posture[static_cast<std::size_t>(j)] - qpos_(7 + hal::kLegJoints + j);
      }
    }
    Eigen::Matrix<double, 6, 6> JtJ = J_arm.transpose() * J_arm;
    JtJ.diagonal().array() += s.ik_damping + w_posture;
    const Eigen::Matrix<double, 6, 6> JtJ_inv = JtJ.inverse();
    const Eigen::Matrix<double, 6, 1> dq = JtJ_inv * (J_arm.transpose() * e + w_posture * pull);
    const Eigen::Matrix<double, 6, 1> dq_ref = JtJ_inv * (J_arm.transpose() * v_rel);
    for (int j = 0; j < hal::kArmJoints; ++j) {
      const int joint = hal::kLegJoints + j;
      const std::size_t ji = static_cast<std::size_t>(joint);
      hal::JointCommand& jc = cmd->joints[ji];
      jc.q_des = std::clamp(qpos_(7 + joint) + clamp_step(dq(j)), lim.q_min[ji], lim.q_max[ji]);
      jc.dq_des = ref.hand_pose_task ? dq_ref(j) : 0.0;
      jc.kp = s.kp_arm;
      jc.kd = s.kd_arm;
    }
  }
  {
    hal::JointCommand& jc = cmd->joints[hal::kGripperJoint];
    jc.q_des = std::clamp(ref.q_gripper, lim.q_min[hal::kGripperJoint], lim.q_max[hal::kGripperJoint]);
    jc.dq_des = 0.0;
    jc.kp = s.kp_gripper_joint;
    jc.kd = s.kd_gripper_joint;
  }
  int clamped = 0;
  for (int j = 0; j < hal::kJoints; ++j) {
    const std::size_t ji = static_cast<std::size_t>(j);
    const double tmax = lim.tau_max[ji];
    const double t = tau_(j);
    if (t > tmax || t < -tmax) ++clamped;
    cmd->joints[ji].tau_ff = std::clamp(t, -tmax, tmax);
  }
  diag_.torque_clamped = clamped;
}

WbcStatus Wbc::Step(const hal::RobotState& joints, const BaseState& base, const WbcReference& ref,
                    hal::RobotCommand* command) noexcept {
  const std::int64_t t0 = base::ThreadCpuNowNs();
  WbcStatus status = WbcStatus::kOk;
  std::int64_t t1 = t0, t2 = t0;
  if (UpdateModel(joints, base) != ModelStatus::kOk) {
    status = WbcStatus::kModelFault;
  } else {
    t1 = base::ThreadCpuNowNs();
    if (!BuildProblem(ref)) {
      status = WbcStatus::kBuildError;
    } else if (SolveProblem() != HqpStatus::kOk) {
      status = WbcStatus::kFallback;
    } else if (!RecoverTorques()) {
      status = WbcStatus::kResidualFault;
    }
    t2 = base::ThreadCpuNowNs();
  }
  if (status == WbcStatus::kOk) {
    Synthesize(ref, command);
    command->stamp_ns = joints.stamp_ns;
    if (!hal::IsSendable(*command)) status = WbcStatus::kFallback;
  }
  const std::int64_t t3 = base::ThreadCpuNowNs();
  if (status == WbcStatus::kOk) {
    last_good_ = *command;
    have_good_ = true;
  } else {
    *command = have_good_ ? last_good_ : hal::DampingCommand(2.0);
    command->stamp_ns = joints.stamp_ns;
    ++diag_.faults;
  }
  diag_.status = status;
  diag_.model_ns = t1 - t0;
  diag_.hqp_ns = t2 - t1;
  diag_.ik_ns = t3 - t2;
  diag_.total_ns = t3 - t0;
  return status;
}

}  // namespace aclm::control
