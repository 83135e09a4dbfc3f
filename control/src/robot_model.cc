#include "aclm/control/robot_model.h"

#include <mujoco/mujoco.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include "aclm/base/check.h"

namespace aclm::control {

namespace {
constexpr std::array<const char*, hal::kFeet> kFootSites = {"lf_foot", "rf_foot", "lh_foot",
                                                            "rh_foot"};
}  // namespace

std::shared_ptr<const RobotModel> RobotModel::Load(const std::string& mjcf_path, std::string* error) {
  char err[1000] = {0};
  mjModel* m = mj_loadXML(mjcf_path.c_str(), nullptr, err, sizeof(err));
  if (m == nullptr) {
    if (error) *error = "robot model '" + mjcf_path + "': " + err;
    return nullptr;
  }
  std::unique_ptr<RobotModel> rm(new RobotModel());
  rm->m_ = m;
  auto fail = [&](const std::string& what) -> std::shared_ptr<const RobotModel> {
    if (error) *error = "robot model '" + mjcf_path + "': " + what;
    return nullptr;
  };
  if (m->nq != kNq || m->nv != kNv) {
    return fail("expected nq = 26 and nv = 25 (free joint + 19 hinges), got nq = " +
                std::to_string(m->nq) + ", nv = " + std::to_string(m->nv));
  }
  rm->trunk_body_ = mj_name2id(m, mjOBJ_BODY, "trunk");
  if (rm->trunk_body_ < 0) return fail("no body 'trunk'");
  const int root = mj_name2id(m, mjOBJ_JOINT, "root");
  if (root < 0 || m->jnt_type[root] != mjJNT_FREE || m->jnt_qposadr[root] != 0) {
    return fail("joint 'root' must be the first (free) joint");
  }
  for (int j = 0; j < hal::kJoints; ++j) {
    const int id = mj_name2id(m, mjOBJ_JOINT, hal::kJointNames[static_cast<std::size_t>(j)]);
    if (id < 0) return fail(std::string("no joint '") + hal::kJointNames[static_cast<std::size_t>(j)] + "'");
    if (m->jnt_qposadr[id] != 7 + j || m->jnt_dofadr[id] != 6 + j) {
      return fail(std::string("joint '") + hal::kJointNames[static_cast<std::size_t>(j)] +
                  "' is not at position " + std::to_string(j) + " of the HAL order");
    }
    rm->limits_.q_min[static_cast<std::size_t>(j)] = m->jnt_limited[id] ? m->jnt_range[2 * id] : -1e9;
    rm->limits_.q_max[static_cast<std::size_t>(j)] = m->jnt_limited[id] ? m->jnt_range[2 * id + 1] : 1e9;
    const int act = mj_name2id(m, mjOBJ_ACTUATOR, hal::kJointNames[static_cast<std::size_t>(j)]);
    if (act < 0) return fail(std::string("no actuator '") + hal::kJointNames[static_cast<std::size_t>(j)] + "'");
    double tmax = 1e9;
    if (m->actuator_forcelimited[act]) {
      tmax = std::min(std::abs(m->actuator_forcerange[2 * act]),
                      std::abs(m->actuator_forcerange[2 * act + 1]));
    }
    rm->limits_.tau_max[static_cast<std::size_t>(j)] = tmax;
  }
  for (int f = 0; f < hal::kFeet; ++f) {
    rm->foot_site_[static_cast<std::size_t>(f)] = mj_name2id(m, mjOBJ_SITE, kFootSites[static_cast<std::size_t>(f)]);
    if (rm->foot_site_[static_cast<std::size_t>(f)] < 0) return fail(std::string("no site '") + kFootSites[static_cast<std::size_t>(f)] + "'");
  }
  rm->hand_site_ = mj_name2id(m, mjOBJ_SITE, "hand");
  if (rm->hand_site_ < 0) return fail("no site 'hand'");
  // The WBC's model needs no contacts: its data is only used for smooth dynamics.
  m->opt.disableflags |= mjDSBL_CONTACT;
  rm->mass_ = 0.0;
  for (int b = 1; b < m->nbody; ++b) rm->mass_ += m->body_mass[b];
  const int key = mj_name2id(m, mjOBJ_KEY, "stand");
  for (int i = 0; i < kNq; ++i) rm->stand_qpos_(i) = key >= 0 ? m->key_qpos[key * kNq + i] : m->qpos0[i];
  return rm;
}

RobotModel::~RobotModel() {
  if (m_) mj_deleteModel(m_);
}

RobotModelData::RobotModelData(std::shared_ptr<const RobotModel> model)
    : model_(std::move(model)), d_(mj_makeData(model_->m_)) {
  ACLM_DEMAND(d_ != nullptr, "mj_makeData for the robot model (out of memory at set-up)");
}

RobotModelData::~RobotModelData() {
  if (d_) mj_deleteData(d_);
}

void RobotModelData::Kinematics(const double* qpos) noexcept {
  std::memcpy(d_->qpos, qpos, sizeof(double) * kNq);
  mj_kinematics(model_->m_, d_);
  mj_comPos(model_->m_, d_);
}

void RobotModelData::SiteJacobians(std::array<Mat3V, hal::kFeet>* J_foot, Mat6V* J_hand) noexcept {
  for (int f = 0; f < hal::kFeet; ++f) {
    mj_jacSite(model_->m_, d_, jacp_.data(), nullptr, model_->foot_site_[static_cast<std::size_t>(f)]);
    (*J_foot)[static_cast<std::size_t>(f)] = jacp_;
  }
  mj_jacSite(model_->m_, d_, jacp_.data(), jacr_.data(), model_->hand_site_);
  J_hand->topRows<3>() = jacp_;
  J_hand->bottomRows<3>() = jacr_;
}

ModelStatus RobotModelData::Update(const VecQ& qpos, const VecV& qvel, RobotKinematics* out) noexcept {
  if (!qpos.allFinite() || !qvel.allFinite()) return ModelStatus::kNonFinite;
  // J̇v: Jacobians at q ⊕ ±h v first (they overwrite the kinematics), then the state itself.
  const RobotModel& rm = *model_;
  const double h = jacdot_h_;
  q_scratch_ = qpos;
  mj_integratePos(rm.m_, q_scratch_.data(), qvel.data(), h);
  Kinematics(q_scratch_.data());
  SiteJacobians(&Jf_plus_, &Jh_plus_);
  Kinematics(qpos.data());
  std::memcpy(d_->qvel, qvel.data(), sizeof(double) * kNv);
  mj_crb(rm.m_, d_);
  mj_comVel(rm.m_, d_);
  mj_passive(rm.m_, d_);
  mj_rne(rm.m_, d_, 0, d_->qfrc_bias);
  mj_subtreeVel(rm.m_, d_);
  mj_fullM(rm.m_, out->M.data(), d_->qM);  // symmetric: row/column order does not matter
  for (int i = 0; i < kNv; ++i) out->h(i) = d_->qfrc_bias[i] - d_->qfrc_passive[i];
  SiteJacobians(&out->J_foot, &out->J_hand);
  const double inv_h = 1.0 / h;
  for (int f = 0; f < hal::kFeet; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    out->Jdv_foot[fi].noalias() = ((Jf_plus_[fi] - out->J_foot[fi]) * inv_h) * qvel;
    out->p_foot[fi] = Eigen::Map<const Eigen::Vector3d>(d_->site_xpos + 3 * rm.foot_site_[fi]);
    out->v_foot[fi].noalias() = out->J_foot[fi] * qvel;
  }
  out->Jdv_hand.noalias() = ((Jh_plus_ - out->J_hand) * inv_h) * qvel;
  out->p_hand = Eigen::Map<const Eigen::Vector3d>(d_->site_xpos + 3 * rm.hand_site_);
  out->R_hand = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d_->site_xmat + 9 * rm.hand_site_);
  out->v_hand.noalias() = out->J_hand * qvel;
  out->p_trunk = Eigen::Map<const Eigen::Vector3d>(d_->xpos + 3 * rm.trunk_body_);
  out->R_trunk = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d_->xmat + 9 * rm.trunk_body_);
  out->v_trunk = qvel.head<3>();
  out->w_trunk.noalias() = out->R_trunk * qvel.segment<3>(3);
  out->p_com = Eigen::Map<const Eigen::Vector3d>(d_->subtree_com + 3 * rm.trunk_body_);
  out->v_com = Eigen::Map<const Eigen::Vector3d>(d_->subtree_linvel + 3 * rm.trunk_body_);
  out->l_com = Eigen::Map<const Eigen::Vector3d>(d_->subtree_angmom + 3 * rm.trunk_body_);
  out->com_offset_B.noalias() = out->R_trunk.transpose() * (out->p_com - out->p_trunk);
  out->mass = rm.mass_;
  if (!out->M.allFinite() || !out->h.allFinite()) return ModelStatus::kNonFinite;
  return ModelStatus::kOk;
}

Eigen::Matrix3d QuatToRotation(const std::array<double, 4>& q) noexcept {
  const Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
  return quat.normalized().toRotationMatrix();
}

Eigen::Vector3d RotationToYawPitchRoll(const Eigen::Matrix3d& R) noexcept {
  // R = Rz(yaw) Ry(pitch) Rx(roll).
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  return {yaw, pitch, roll};
}

Eigen::Matrix3d YawPitchRollToRotation(const Eigen::Vector3d& ypr) noexcept {
  return (Eigen::AngleAxisd(ypr(0), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(ypr(1), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(ypr(2), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d RotationLog(const Eigen::Matrix3d& R) noexcept {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

}  // namespace aclm::control
