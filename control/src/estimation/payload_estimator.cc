#include "aclm/control/estimation/payload_estimator.h"

#include <algorithm>
#include <cmath>

#include "aclm/control/estimation/state_estimator.h"
#include "aclm/control/robot_model.h"

namespace aclm::control::estimation {

GraspOffset NominalGraspOffset(const Eigen::Vector3d& p_PH, double handle_yaw) noexcept {
  // Hand frame in the payload frame: at the handle point, turned by yaw + π about z.
  const Eigen::Matrix3d R_PHand =
      Eigen::AngleAxisd(handle_yaw + 3.14159265358979323846, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  GraspOffset g;
  g.R_H0 = R_PHand.transpose();
  g.p_H0.noalias() = -(R_PHand.transpose() * p_PH);
  return g;
}

GraspOffset MeasuredGraspOffset(const Eigen::Vector3d& p_WH, const Eigen::Matrix3d& R_WH,
                                const Eigen::Vector3d& p_W0, const Eigen::Matrix3d& R_W0) noexcept {
  GraspOffset g;
  g.R_H0.noalias() = R_WH.transpose() * R_W0;
  g.p_H0.noalias() = R_WH.transpose() * (p_W0 - p_WH);
  return g;
}

HandObservation HandFromEstimate(const StateEstimate& estimate, bool holding) noexcept {
  HandObservation h;
  h.holding = holding;
  h.p_WH = estimate.p_WH;
  h.R_WH = estimate.R_WH;
  h.v_WH = estimate.v_WH;
  h.w_WH = estimate.w_WH;
  return h;
}

void PayloadEstimator::SetGrasp(int robot, const GraspOffset& grasp) noexcept {
  if (robot < 0 || robot >= hal::kMaxRobots) return;
  grasp_[static_cast<std::size_t>(robot)] = grasp;
}

PayloadEstimateStatus PayloadEstimator::Update(const HandObservation* hands, int robots,
                                               PayloadEstimate* out) noexcept {
  if (robots < 1 || robots > hal::kMaxRobots || hands == nullptr) {
    if (out != nullptr) *out = est_;
    return PayloadEstimateStatus::kInvalidCount;
  }
  // Each holder's prediction of the payload frame.
  std::array<Eigen::Vector3d, hal::kMaxRobots> p{};
  std::array<Eigen::Quaterniond, hal::kMaxRobots> q{};
  std::array<Eigen::Vector3d, hal::kMaxRobots> v{}, w{};
  int n = 0;
  for (int i = 0; i < robots; ++i) {
    const HandObservation& h = hands[i];
    if (!h.holding) continue;
    if (!h.p_WH.allFinite() || !h.R_WH.allFinite() || !h.v_WH.allFinite() || !h.w_WH.allFinite()) {
      if (out != nullptr) *out = est_;
      return PayloadEstimateStatus::kNonFinite;
    }
    const GraspOffset& g = grasp_[static_cast<std::size_t>(i)];
    const std::size_t k = static_cast<std::size_t>(n);
    const Eigen::Vector3d r = h.R_WH * g.p_H0;  // hand → payload origin, world
    p[k] = h.p_WH + r;
    const Eigen::Matrix3d R = h.R_WH * g.R_H0;
    q[k] = Eigen::Quaterniond(R);
    q[k].normalize();
    w[k] = h.w_WH;
    v[k] = h.v_WH + h.w_WH.cross(r);
    ++n;
  }
  if (n == 0) {
    if (out != nullptr) *out = est_;
    return PayloadEstimateStatus::kNoHolder;
  }
  PayloadEstimate e = est_;
  e.p_W0.setZero();
  e.v_W0.setZero();
  e.w_W0.setZero();
  Eigen::Vector4d qsum = Eigen::Vector4d::Zero();
  for (std::size_t k = 0; k < static_cast<std::size_t>(n); ++k) {
    e.p_W0 += p[k];
    e.v_W0 += v[k];
    e.w_W0 += w[k];
    // q and −q are the same attitude: align every sign with the first holder's.
    const double sign = q[k].coeffs().dot(q[0].coeffs()) < 0.0 ? -1.0 : 1.0;
    qsum += sign * q[k].coeffs();  // (x, y, z, w)
  }
  const double inv_n = 1.0 / n;
  e.p_W0 *= inv_n;
  e.v_W0 *= inv_n;
  e.w_W0 *= inv_n;
  const double qn = qsum.norm();
  if (!(qn > 1e-9)) {
    if (out != nullptr) *out = est_;
    return PayloadEstimateStatus::kNonFinite;
  }
  Eigen::Quaterniond qm;
  qm.coeffs() = qsum / qn;
  e.R_W0 = qm.toRotationMatrix();
  e.quat_W0 = {qm.w(), qm.x(), qm.y(), qm.z()};
  const Eigen::Vector3d ypr = RotationToYawPitchRoll(e.R_W0);
  e.ypr = Eigen::Vector3d(have_yaw_ ? UnwrapYaw(ypr(0), est_.ypr(0)) : ypr(0), ypr(1), ypr(2));
  e.robots_used = n;
  e.position_spread = 0.0;
  e.angle_spread = 0.0;
  for (std::size_t k = 0; k < static_cast<std::size_t>(n); ++k) {
    e.position_spread = std::max(e.position_spread, (p[k] - e.p_W0).norm());
    e.angle_spread = std::max(e.angle_spread, q[k].angularDistance(qm));
  }
  if (!e.p_W0.allFinite() || !e.R_W0.allFinite() || !e.v_W0.allFinite() || !e.w_W0.allFinite() ||
      !e.ypr.allFinite()) {
    if (out != nullptr) *out = est_;
    return PayloadEstimateStatus::kNonFinite;
  }
  est_ = e;
  have_yaw_ = true;
  if (out != nullptr) *out = est_;
  return PayloadEstimateStatus::kOk;
}

}  // namespace aclm::control::estimation
