#include "aclm/control/estimation/payload_identifier.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>


namespace aclm::control::estimation {
namespace {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
using Vec10 = Eigen::Matrix<double, 10, 1>;
using Mat10 = Eigen::Matrix<double, 10, 10>;

constexpr double kGravity = 9.81;

Mat3 Skew(const Vec3& v) {
  Mat3 S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

// L(w): I w = L(w) [Ixx, Ixy, Ixz, Iyy, Iyz, Izz].
Eigen::Matrix<double, 3, 6> InertiaMap(const Vec3& w) {
  Eigen::Matrix<double, 3, 6> L;
  L << w.x(), w.y(), w.z(), 0.0, 0.0, 0.0,  //
      0.0, w.x(), 0.0, w.y(), w.z(), 0.0,   //
      0.0, 0.0, w.x(), 0.0, w.y(), w.z();
  return L;
}

// One step of the critically damped filter ÿ = ω²(u − y) − 2ω ẏ over dt, the input linear
// between the previous sample u0 and this one u1 (first-order hold: a ramp passes without the
// staircase's ripple, which biases ÿ at the sample instants). Exact: the ramp's particular
// solution is x_p(τ) = (u0 + r(τ − 2/ω), r), r = (u1 − u0)/dt, and
// x(dt) = x_p(dt) + e^{A dt}(x(0) − x_p(0)), e^{A t} = e^{−ωt} [[1 + ωt, t], [−ω²t, 1 − ωt]].
template <class V>
void FilterStep(double w, double dt, const V& u0, const V& u1, V* y, V* dy) {
  const double e = std::exp(-w * dt);
  const V r = (u1 - u0) / dt;
  const V d = *y - (u0 - (2.0 / w) * r);
  const V dd = *dy - r;
  *y = (u1 - (2.0 / w) * r) + e * ((1.0 + w * dt) * d + dt * dd);
  *dy = r + e * (-w * w * dt * d + (1.0 - w * dt) * dd);
}

bool Finite(const PayloadIdSample& s) {
  if (!std::isfinite(s.t) || !s.p_W0.allFinite() || !s.R_W0.allFinite()) return false;
  for (int i = 0; i < s.robots; ++i) {
    if (!s.p_WHand[static_cast<std::size_t>(i)].allFinite() ||
        !s.wrench_on_robot_W[static_cast<std::size_t>(i)].allFinite()) {
      return false;
    }
  }
  return true;
}

}  // namespace

Eigen::Matrix<double, 6, 10> PayloadRegressor(const Vec3& a, const Vec3& w, const Vec3& dw) noexcept {
  Eigen::Matrix<double, 6, 10> Y = Eigen::Matrix<double, 6, 10>::Zero();
  const Mat3 Sw = Skew(w);
  Y.block<3, 1>(0, 0) = a;
  Y.block<3, 3>(0, 1) = Skew(dw) + Sw * Sw;
  Y.block<3, 3>(3, 1) = -Skew(a);
  Y.block<3, 6>(3, 4) = InertiaMap(dw) + Sw * InertiaMap(w);
  return Y;
}

Vec10 PayloadParameterVector(const PayloadInertia& p) noexcept {
  const Vec3& c = p.com_B;
  const Mat3 I_O = p.inertia_B + p.mass * (c.squaredNorm() * Mat3::Identity() - c * c.transpose());
  Vec10 pi;
  pi << p.mass, p.mass * c, I_O(0, 0), I_O(0, 1), I_O(0, 2), I_O(1, 1), I_O(1, 2), I_O(2, 2);
  return pi;
}

PayloadInertia PayloadInertiaFromVector(const Vec10& pi) noexcept {
  PayloadInertia p;
  p.mass = pi(0);
  p.com_B = std::abs(pi(0)) > 1e-9 ? Vec3(pi.segment<3>(1) / pi(0)) : Vec3::Zero();
  Mat3 I_O;
  I_O << pi(4), pi(5), pi(6), pi(5), pi(7), pi(8), pi(6), pi(8), pi(9);
  const Vec3& c = p.com_B;
  p.inertia_B = I_O - p.mass * (c.squaredNorm() * Mat3::Identity() - c * c.transpose());
  return p;
}

PayloadIdentifier::PayloadIdentifier(const PayloadIdSettings& settings, const PayloadInertia& model)
    : s_(settings), model_(model) {
  PayloadInertia at_origin = model;
  at_origin.com_B.setZero();  // the model's frame is its CoM
  prior_ = PayloadParameterVector(at_origin);
  const double m = std::max(model.mass, 1e-6);
  const double sm = s_.mass_prior_std * m;
  const double sc = s_.com_prior_std * m;
  const Vec3 d = model.inertia_B.diagonal().cwiseMax(1e-6);
  const double s_off = s_.inertia_prior_std * d.mean();
  const double sxx = s_.inertia_prior_std * d.x(), syy = s_.inertia_prior_std * d.y(), szz = s_.inertia_prior_std * d.z();
  const double sd[10] = {sm, sc, sc, sc, sxx, s_off, s_off, syy, s_off, szz};
  for (int j = 0; j < 10; ++j) prior_info_(j) = 1.0 / (sd[j] * sd[j]);
  Reset();
}

void PayloadIdentifier::Reset() noexcept {
  info_.setZero();
  rhs_.setZero();
  chain_ = false;
  est_ = PayloadIdEstimate{};
  Solve();
}

PayloadIdStatus PayloadIdentifier::Update(const PayloadIdSample& s, PayloadIdEstimate* out) noexcept {
  if (s.robots < 0 || s.robots > hal::kMaxRobots || !Finite(s)) {
    if (out) *out = est_;
    return PayloadIdStatus::kNonFinite;
  }
  if (!s.valid || s.robots == 0) {
    chain_ = false;
    est_.held_s = 0.0;
    if (out) *out = est_;
    return PayloadIdStatus::kInvalid;
  }
  // The wrench on the payload about O, world: the hands' reactions.
  Vector6d w_W = Vector6d::Zero();
  for (int i = 0; i < s.robots; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    const Vec3 f = -s.wrench_on_robot_W[ii].head<3>();
    const Vec3 n = -s.wrench_on_robot_W[ii].tail<3>();
    w_W.head<3>() += f;
    w_W.tail<3>() += n + (s.p_WHand[ii] - s.p_W0).cross(f);
  }
  const double wc = 2.0 * M_PI * s_.cutoff_hz;
  const double dt = s.t - t_prev_;
  if (!chain_ || !(dt > 0.0)) {
    // (Re)start the chain at this sample: filters at rest on it.
    pos_.y = pos_.u = s.p_W0;
    pos_.dy.setZero();
    omega_.y.setZero();
    omega_.u.setZero();
    omega_.dy.setZero();
    wrench_.y = wrench_.u = w_W;
    wrench_.dy.setZero();
    chain_ = true;
    t_prev_ = s.t;
    R_prev_ = s.R_W0;
    est_.held_s = 0.0;
    if (out) *out = est_;
    return PayloadIdStatus::kWarmingUp;
  }
  // ω over the interval from the rotation difference (world frame).
  const Eigen::AngleAxisd aa(s.R_W0 * R_prev_.transpose());
  const Vec3 omega_W = (aa.angle() / dt) * aa.axis();
  FilterStep(wc, dt, pos_.u, s.p_W0, &pos_.y, &pos_.dy);
  FilterStep(wc, dt, omega_.u, omega_W, &omega_.y, &omega_.dy);
  FilterStep(wc, dt, wrench_.u, w_W, &wrench_.y, &wrench_.dy);
  pos_.u = s.p_W0;
  omega_.u = omega_W;
  wrench_.u = w_W;
  t_prev_ = s.t;
  R_prev_ = s.R_W0;
  est_.held_s += dt;
  est_.t = s.t;
  if (est_.held_s < s_.settle_s) {
    if (out) *out = est_;
    return PayloadIdStatus::kWarmingUp;
  }
  // Filtered acceleration of O: ÿ = ω²(u − y) − 2ω ẏ; ω̇ likewise from the ω filter.
  const Vec3 a_W = wc * wc * (s.p_W0 - pos_.y) - 2.0 * wc * pos_.dy;
  const Vec3 dw_W = omega_.dy;
  const Mat3 Rt = s.R_W0.transpose();
  const Vec3 a_B = Rt * (a_W + Vec3(0.0, 0.0, kGravity));
  const Vec3 w_B = Rt * omega_.y;
  const Vec3 dw_B = Rt * dw_W;
  Vector6d w_B6;
  w_B6.head<3>() = Rt * wrench_.y.head<3>();
  w_B6.tail<3>() = Rt * wrench_.y.tail<3>();
  const Eigen::Matrix<double, 6, 10> Y = PayloadRegressor(a_B, w_B, dw_B);
  Vector6d wt;
  const double wf = 1.0 / (s_.force_std * s_.force_std), wn = 1.0 / (s_.torque_std * s_.torque_std);
  wt << wf, wf, wf, wn, wn, wn;
  const double lambda = std::exp(-dt / std::max(s_.forgetting_s, 1e-3));
  info_ = lambda * info_ + Y.transpose() * wt.asDiagonal() * Y;
  rhs_ = lambda * rhs_ + Y.transpose() * wt.asDiagonal() * w_B6;
  ++est_.samples;
  Solve();
  if (out) *out = est_;
  return PayloadIdStatus::kOk;
}

void PayloadIdentifier::Solve() noexcept {
  Mat10 A = info_;
  A.diagonal() += prior_info_;
  const Vec10 b = rhs_ + prior_info_.cwiseProduct(prior_);
  const Eigen::LDLT<Mat10> ldlt(A);
  const Vec10 pi = ldlt.solve(b);
  const Mat10 P = ldlt.solve(Mat10::Identity());
  if (!pi.allFinite() || !P.allFinite()) return;  // keeps the last estimate
  est_.raw = PayloadInertiaFromVector(pi);
  est_.mass_std = std::sqrt(std::max(P(0, 0), 0.0));
  est_.inertia_std = Vec3(std::sqrt(std::max(P(4, 4), 0.0)), std::sqrt(std::max(P(7, 7), 0.0)),
                          std::sqrt(std::max(P(9, 9), 0.0)));
  const double m0 = model_.mass;
  est_.mass_identified = est_.samples > 0 && est_.mass_std < s_.mass_identified_std * m0;
  PayloadInertia& b_out = est_.bounded;
  bool hit = false;
  auto clamp = [&hit](double v, double lo, double hi) {
    const double c = std::clamp(v, lo, hi);
    hit = hit || c != v;
    return c;
  };
  b_out.mass = est_.mass_identified ? clamp(est_.raw.mass, s_.mass_ratio_min * m0, s_.mass_ratio_max * m0) : m0;
  Vec3 c = est_.mass_identified ? est_.raw.com_B : Vec3::Zero();
  if (c.norm() > s_.com_max) {
    c *= s_.com_max / c.norm();
    hit = true;
  }
  b_out.com_B = c;
  b_out.inertia_B = model_.inertia_B;
  for (int j = 0; j < 3; ++j) {
    const double d0 = model_.inertia_B(j, j);
    const bool ok = est_.mass_identified && est_.inertia_std(j) < s_.inertia_identified_std * std::max(d0, 1e-9);
    est_.inertia_identified[static_cast<std::size_t>(j)] = ok;
    if (ok) b_out.inertia_B(j, j) = clamp(est_.raw.inertia_B(j, j), s_.inertia_ratio_min * d0, s_.inertia_ratio_max * d0);
  }
  // A physical inertia (positive definite); otherwise the model's.
  const Eigen::LLT<Mat3> llt(b_out.inertia_B);
  if (llt.info() != Eigen::Success) {
    b_out.inertia_B = model_.inertia_B;
    hit = true;
  }
  est_.bounded_hit = hit;
}

}  // namespace aclm::control::estimation
