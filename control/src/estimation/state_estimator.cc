#include "aclm/control/estimation/state_estimator.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "aclm/control/wbc.h"

namespace aclm::control::estimation {

namespace {
constexpr double kTwoPi = 6.283185307179586476925;

bool StateEstimateFinite(const StateEstimate& e) noexcept {
  bool ok = e.p_WB.allFinite() && e.R_WB.allFinite() && e.ypr.allFinite() && e.v_WB.allFinite() &&
            e.w_B.allFinite() && e.w_WB.allFinite() && e.a_W.allFinite() && e.std_pv.allFinite() &&
            e.p_WH.allFinite() && e.R_WH.allFinite() && e.v_WH.allFinite() &&
            e.w_WH.allFinite() && e.p_WCom.allFinite();
  for (double q : e.quat_WB) ok = ok && std::isfinite(q);
  for (std::size_t f = 0; f < hal::kFeet; ++f) {
    ok = ok && e.p_WF[f].allFinite() && e.f_WF[f].allFinite() &&
         std::isfinite(e.contact.probability[f]);
  }
  return ok;
}
}  // namespace

double UnwrapYaw(double yaw, double previous) noexcept {
  return previous + std::remainder(yaw - previous, kTwoPi);
}

void ToBaseState(const StateEstimate& est, BaseState* base) noexcept {
  base->p_WB = est.p_WB;
  base->quat_WB = est.quat_WB;
  base->v_WB = est.v_WB;
  base->w_B = est.w_B;
}

StateEstimator::StateEstimator(std::shared_ptr<const RobotModel> model, const StateEstimatorParams& params)
    : model_(std::move(model)),
      data_(std::make_unique<RobotModelData>(model_)),
      params_(params),
      kf_(std::make_unique<BaseKf>()),
      contact_(params.contact) {
  qpos_.setZero();
  qvel_.setZero();
  qvel_prev_.setZero();
  qdd_.setZero();
}

StateEstimator::~StateEstimator() = default;

EstimatorStatus StateEstimator::CheckInput(const hal::RobotState& s) const noexcept {
  const hal::ImuState& imu = s.imu;
  if (!imu.valid) return EstimatorStatus::kInvalidInput;
  double n2 = 0.0;
  for (double q : imu.quat_wxyz) {
    if (!std::isfinite(q)) return EstimatorStatus::kInvalidInput;
    n2 += q * q;
  }
  if (std::abs(std::sqrt(n2) - 1.0) > params_.quat_norm_tolerance) return EstimatorStatus::kInvalidInput;
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(imu.gyro[static_cast<std::size_t>(i)]) ||
        !std::isfinite(imu.accel[static_cast<std::size_t>(i)])) {
      return EstimatorStatus::kInvalidInput;
    }
  }
  // A joint reading beyond its mechanical range is not a state the robot can be in (a finite
  // but absurd q, e.g. 2^30 rad, put the trunk 17.7 m under the floor for good: the fuzz
  // harness of issue 13). kJointRangeSlack covers the soft joint stops.
  constexpr double kJointRangeSlack = 0.5;  // rad
  const JointLimits& lim = model_->limits();
  for (std::size_t i = 0; i < s.joints.size(); ++i) {
    const hal::JointState& j = s.joints[i];
    if (!std::isfinite(j.q) || !std::isfinite(j.dq) || !std::isfinite(j.tau_est)) {
      return EstimatorStatus::kInvalidInput;
    }
    if (j.q < lim.q_min[i] - kJointRangeSlack || j.q > lim.q_max[i] + kJointRangeSlack) {
      return EstimatorStatus::kInvalidInput;
    }
  }
  return EstimatorStatus::kOk;
}

EstimatorStatus StateEstimator::Kinematics(const hal::RobotState& s, const Eigen::Vector3d& p_WB,
                                           const Eigen::Vector3d& v_WB) noexcept {
  const std::array<double, 4>& q = s.imu.quat_wxyz;
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  qpos_.head<3>() = p_WB;
  for (int i = 0; i < 4; ++i) qpos_(3 + i) = q[static_cast<std::size_t>(i)] / n;
  qvel_.head<3>() = v_WB;
  for (int i = 0; i < 3; ++i) qvel_(3 + i) = s.imu.gyro[static_cast<std::size_t>(i)];
  for (int j = 0; j < hal::kJoints; ++j) {
    qpos_(7 + j) = s.joints[static_cast<std::size_t>(j)].q;
    qvel_(6 + j) = s.joints[static_cast<std::size_t>(j)].dq;
  }
  if (data_->Update(qpos_, qvel_, &kin_) != ModelStatus::kOk) return EstimatorStatus::kModelFault;
  const Eigen::Vector3d w_B = qvel_.segment<3>(3);
  for (int f = 0; f < hal::kFeet; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    legs_.r_F[fi] = kin_.p_foot[fi] - kin_.p_trunk;
    legs_.rdot_F[fi] = kin_.v_foot[fi] - kin_.v_trunk;
    // Calf angular velocity (B1 leg: hip about the trunk's x, thigh and calf about the hip
    // frame's y), then the rolling velocity of the foot sphere's centre on level ground.
    const int j = 3 * f;
    const double ch = std::cos(qpos_(7 + j)), sh = std::sin(qpos_(7 + j));
    const Eigen::Vector3d w_calf_B =
        w_B + Eigen::Vector3d(qvel_(6 + j), 0.0, 0.0) +
        Eigen::Vector3d(0.0, ch, sh) * (qvel_(6 + j + 1) + qvel_(6 + j + 2));
    const Eigen::Vector3d w_calf_W = kin_.R_trunk * w_calf_B;
    legs_.u_F[fi] = params_.rolling_feet
                        ? Eigen::Vector3d(params_.foot_radius * w_calf_W.cross(Eigen::Vector3d::UnitZ()))
                        : Eigen::Vector3d::Zero();
  }
  return EstimatorStatus::kOk;
}

void StateEstimator::FootForces(const hal::RobotState& s, bool with_accel) noexcept {
  // Leg rows of M q̈ + h = Sᵀ τ + Σ J_Fᵀ f_F: only foot F's Jacobian has columns on leg F's
  // joints (and the hand's has none), so J_legᵀ f_F = M_leg,: q̈ + h_leg − τ_leg.
  for (int f = 0; f < hal::kFeet; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    const int col = 6 + 3 * f;
    const Eigen::Matrix3d Jt = kin_.J_foot[fi].block<3, 3>(0, col).transpose();
    Eigen::Vector3d rhs = kin_.h.segment<3>(col);
    for (int k = 0; k < 3; ++k) rhs(k) -= s.joints[static_cast<std::size_t>(col - 6 + k)].tau_est;
    if (with_accel) rhs.noalias() += kin_.M.middleRows<3>(col) * qdd_;
    const double det = Jt.determinant();
    if (std::abs(det) < 1e-6) {  // straight leg: the force is not observable from the torques
      f_WF_[fi].setZero();
      continue;
    }
    f_WF_[fi].noalias() = Jt.inverse() * rhs;
  }
}

EstimatorStatus StateEstimator::InitializeAt(const hal::RobotState& state, const Eigen::Vector3d& p_WB,
                                             const Eigen::Vector3d& v_WB) noexcept {
  const EstimatorStatus in = CheckInput(state);
  if (in != EstimatorStatus::kOk) return in;
  if (!p_WB.allFinite() || !v_WB.allFinite()) return EstimatorStatus::kInvalidInput;
  const EstimatorStatus ks = Kinematics(state, p_WB, v_WB);
  if (ks != EstimatorStatus::kOk) return ks;
  for (std::size_t f = 0; f < hal::kFeet; ++f) legs_.stance_weight[f] = 1.0;
  InitializeBaseKf(params_.kf, p_WB, v_WB, legs_, kf_.get());
  std::array<double, hal::kFeet> foot_z{};
  for (std::size_t f = 0; f < hal::kFeet; ++f) foot_z[f] = kin_.p_foot[f].z();
  contact_.Reset(foot_z, kin_.mass * params_.kf.gravity / hal::kFeet);
  R_WB_ = kin_.R_trunk;
  a_W_.setZero();
  qdd_.setZero();
  qvel_prev_ = qvel_;
  for (std::size_t f = 0; f < hal::kFeet; ++f) {
    f_WF_[f] = Eigen::Vector3d(0, 0, kin_.mass * params_.kf.gravity / hal::kFeet);
  }
  est_ = StateEstimate{};
  FillEstimate(state);
  est_.ypr = RotationToYawPitchRoll(R_WB_);
  last_stamp_ns_ = state.stamp_ns;
  updates_ = 0;
  return StateEstimateFinite(est_) ? EstimatorStatus::kOk : EstimatorStatus::kNonFinite;
}

EstimatorStatus StateEstimator::Initialize(const hal::RobotState& state, double x, double y,
                                           double ground_foot_z) noexcept {
  const EstimatorStatus in = CheckInput(state);
  if (in != EstimatorStatus::kOk) return in;
  const EstimatorStatus ks = Kinematics(state, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  if (ks != EstimatorStatus::kOk) return ks;
  double mean_z = 0.0;
  for (std::size_t f = 0; f < hal::kFeet; ++f) mean_z += legs_.r_F[f].z() / hal::kFeet;
  return InitializeAt(state, Eigen::Vector3d(x, y, ground_foot_z - mean_z), Eigen::Vector3d::Zero());
}

void StateEstimator::FillEstimate(const hal::RobotState& s) noexcept {
  StateEstimate& e = est_;
  const KfState& x = kf_->x;
  e.stamp_ns = s.stamp_ns;
  e.p_WB = x.segment<3>(0);
  e.v_WB = x.segment<3>(3);
  for (int i = 0; i < 4; ++i) e.quat_WB[static_cast<std::size_t>(i)] = qpos_(3 + i);
  e.R_WB = R_WB_;
  const Eigen::Vector3d ypr = RotationToYawPitchRoll(R_WB_);
  e.ypr = Eigen::Vector3d(UnwrapYaw(ypr(0), e.ypr(0)), ypr(1), ypr(2));
  e.w_B = qvel_.segment<3>(3);
  e.w_WB.noalias() = R_WB_ * e.w_B;
  e.a_W = a_W_;
  for (std::size_t f = 0; f < hal::kFeet; ++f) e.stance_weight[f] = kf_->gated[f] ? 0.0 : legs_.stance_weight[f];
  for (int i = 0; i < 6; ++i) e.std_pv(i) = std::sqrt(std::max(kf_->P(i, i), 0.0));
  for (int f = 0; f < hal::kFeet; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    e.p_WF[fi] = x.segment<3>(6 + 3 * f);
    e.f_WF[fi] = f_WF_[fi];
  }
  e.contact = contact_.estimate();
  // The model ran at the previous base position/velocity; the relative quantities are exact,
  // so shift them to the corrected base.
  e.p_WH = e.p_WB + (kin_.p_hand - kin_.p_trunk);
  e.R_WH = kin_.R_hand;
  e.v_WH = e.v_WB + (kin_.v_hand.head<3>() - kin_.v_trunk);
  e.w_WH = kin_.v_hand.tail<3>();
  e.p_WCom = e.p_WB + (kin_.p_com - kin_.p_trunk);
}

EstimatorStatus StateEstimator::Fail(EstimatorStatus st, StateEstimate* out) noexcept {
  ++faults_;
  last_fault_ = st;
  if (out != nullptr) *out = est_;
  return st;
}

EstimatorStatus StateEstimator::Update(const hal::RobotState& state, const GaitHint& gait,
                                       StateEstimate* out,
                                       const std::array<bool, hal::kFeet>* measured_contact) noexcept {
  if (!kf_->initialized) return Fail(EstimatorStatus::kNotInitialized, out);
  const EstimatorStatus in = CheckInput(state);
  if (in != EstimatorStatus::kOk) return Fail(in, out);
  double dt = params_.nominal_dt;
  if (state.stamp_ns != 0 || last_stamp_ns_ != 0) {
    if (state.stamp_ns == last_stamp_ns_) {
      if (out != nullptr) *out = est_;
      return EstimatorStatus::kStaleInput;  // not a fault: nothing new to estimate from
    }
    dt = 1e-9 * static_cast<double>(state.stamp_ns - last_stamp_ns_);
  }
  if (!(dt > 0.0) || dt > params_.max_dt) {
    // A gap (or a stamp that went back) is one fault, not a lockout: the next reading is
    // measured from this one (without re-anchoring, every later dt would be too large too).
    last_stamp_ns_ = state.stamp_ns;
    return Fail(EstimatorStatus::kInvalidInput, out);
  }

  // IMU: attitude as measured; acceleration of the trunk origin a_W = R f_B + g.
  const Eigen::Vector3d p_prev = kf_->x.segment<3>(0);
  const Eigen::Vector3d v_prev = kf_->x.segment<3>(3);
  const EstimatorStatus ks = Kinematics(state, p_prev, v_prev);
  if (ks != EstimatorStatus::kOk) return Fail(ks, out);
  R_WB_ = kin_.R_trunk;
  const Eigen::Vector3d f_B(state.imu.accel[0], state.imu.accel[1], state.imu.accel[2]);
  a_W_.noalias() = R_WB_ * f_B;
  a_W_.z() -= params_.kf.gravity;

  // q̈ for the force estimate: filtered differences; the base's linear part from the IMU.
  const double alpha = params_.accel_filter_tau > 0.0 ? dt / (dt + params_.accel_filter_tau) : 1.0;
  for (int i = 3; i < kNv; ++i) qdd_(i) += alpha * ((qvel_(i) - qvel_prev_(i)) / dt - qdd_(i));
  qdd_.head<3>() = a_W_;
  FootForces(state, params_.force_uses_acceleration);

  ContactCues cues;
  for (std::size_t f = 0; f < hal::kFeet; ++f) {
    cues.foot_z[f] = kin_.p_foot[f].z();
    cues.force_n[f] = f_WF_[f].z();
    if (!std::isnan(gait.terrain_z[f])) cues.ground_z[f] = gait.terrain_z[f] + params_.foot_radius;
  }
  contact_.mutable_params() = params_.contact;  // params_ is the one place callers tune
  if (!contact_.Update(cues, gait, dt, nullptr)) return Fail(EstimatorStatus::kInvalidInput, out);
  const ContactEstimate& c = contact_.estimate();
  for (std::size_t f = 0; f < hal::kFeet; ++f) {
    const double trust_force = params_.trust_load_fraction * kin_.mass * params_.kf.gravity;
    const double load = trust_force > 0.0 ? std::clamp(c.force_n[f] / trust_force, 0.0, 1.0) : 1.0;
    const double sure = std::clamp((c.probability[f] - 0.5) / std::max(params_.trust_probability - 0.5, 1e-6),
                                   0.0, 1.0);
    legs_.stance_weight[f] = c.contact[f] ? sure * load : 0.0;
    if (measured_contact != nullptr) legs_.stance_weight[f] = (*measured_contact)[f] ? 1.0 : 0.0;
    legs_.ground_z[f] = std::isnan(gait.terrain_z[f]) ? params_.kf.ground_z
                                                       : gait.terrain_z[f] + params_.foot_radius;
  }

  const EstimatorStatus ks2 = StepBaseKf(params_.kf, dt, a_W_, legs_, kf_.get());
  if (ks2 != EstimatorStatus::kOk) return Fail(ks2, out);
  const StateEstimate previous = est_;
  FillEstimate(state);
  if (!StateEstimateFinite(est_)) {
    est_ = previous;
    kf_->x = kf_->x_saved;
    kf_->P = kf_->P_saved;
    return Fail(EstimatorStatus::kNonFinite, out);
  }
  last_stamp_ns_ = state.stamp_ns;
  qvel_prev_ = qvel_;
  ++updates_;
  if (out != nullptr) *out = est_;
  return EstimatorStatus::kOk;
}

}  // namespace aclm::control::estimation
