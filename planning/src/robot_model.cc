#include "aclm/planning/robot_model.h"

#include <Eigen/LU>

namespace aclm::planning {

using D = RobotDims;

void BuildRobotInputMap(ContactMode mode, InputMap* map) {
  map->free_of_full.fill(-1);
  map->full_of_free.fill(-1);
  int n = 0;
  auto add = [&](int full) {
    map->free_of_full[static_cast<std::size_t>(full)] = static_cast<std::int8_t>(n);
    map->full_of_free[static_cast<std::size_t>(n)] = static_cast<std::int8_t>(full);
    ++n;
  };
  for (int a = 0; a < 6; ++a) add(D::kFh + a);
  for (int j = 0; j < kFeet; ++j)
    if (InStance(mode, j))
      for (int a = 0; a < 3; ++a) add(D::kF + 3 * j + a);
  for (int j = 0; j < kFeet; ++j)
    if (!InStance(mode, j))
      for (int a = 0; a < 2; ++a) add(D::kPdot + 3 * j + a);
  map->n_free = n;
}

RobotOcpState RobotFlow(const RobotParams& p, const RobotOcpState& x, const RobotOcpInput& u, const Vec3& p_h) {
  RobotOcpState dx;
  const Vec3 r = x.segment<3>(D::kR);
  Vec3 f_sum = u.segment<3>(D::kFh);
  Vec3 torque = (p_h - r).cross(u.segment<3>(D::kFh)) + u.segment<3>(D::kTauh);
  for (int j = 0; j < kFeet; ++j) {
    const Vec3 f = u.segment<3>(D::kF + 3 * j);
    f_sum += f;
    torque += (x.segment<3>(D::kP + 3 * j) - r).cross(f);
  }
  dx.segment<3>(D::kR) = x.segment<3>(D::kV);
  dx.segment<3>(D::kV) = f_sum / p.mass + Vec3(0, 0, -kGravity);
  const Mat3 inertia_inv = p.inertia_B.inverse();
  dx.segment<3>(D::kTheta) =
      CalcEulerRatesFromMomentum(x.segment<3>(D::kTheta), x.segment<3>(D::kL), inertia_inv, nullptr, nullptr);
  dx.segment<3>(D::kL) = torque;
  dx.segment<12>(D::kP) = u.segment<12>(D::kPdot);
  return dx;
}

void ApplyRobotElimination(ContactMode mode, const SwingRef& swing, double kz, const RobotOcpState& x_k,
                           RobotOcpInput* u) {
  for (int j = 0; j < kFeet; ++j) {
    const auto uj = static_cast<std::size_t>(j);
    if (InStance(mode, j)) {
      u->segment<3>(D::kPdot + 3 * j).setZero();
    } else {
      u->segment<3>(D::kF + 3 * j).setZero();
      (*u)(D::kPdot + 3 * j + 2) = swing.vz[uj] + kz * (swing.z[uj] - x_k(D::kP + 3 * j + 2));
    }
  }
}

RobotOcpState RobotDefect(const RobotParams& p, double dt, const RobotOcpState& x_k, const RobotOcpInput& u_k,
                       const RobotOcpState& x_k1, const Vec3& p_h_k1) {
  return x_k1 - x_k - dt * RobotFlow(p, x_k1, u_k, p_h_k1);
}

double LinearizeRobotStep(const RobotParams& p, double dt, double kz, ContactMode mode, const InputMap& map,
                          const RobotOcpState& x_k, const RobotOcpInput& u_k, const RobotOcpState& x_k1, const Vec3& p_h_k1,
                          Eigen::Matrix<double, 24, 24>* A_out, Eigen::Matrix<double, 24, 18>* B_out,
                          Eigen::Matrix<double, 24, 1>* b_out) {
  const Vec3 r = x_k1.segment<3>(D::kR);
  const Vec3 theta = x_k1.segment<3>(D::kTheta);
  const Vec3 l = x_k1.segment<3>(D::kL);
  // Flow and its Jacobian pieces at (x_{k+1}, u_k).
  Mat3 t_theta, t_l;
  const Mat3 inertia_inv = p.inertia_B.inverse();
  const Vec3 theta_dot = CalcEulerRatesFromMomentum(theta, l, inertia_inv, &t_theta, &t_l);
  Vec3 f_sum = u_k.segment<3>(D::kFh);
  Vec3 torque = (p_h_k1 - r).cross(u_k.segment<3>(D::kFh)) + u_k.segment<3>(D::kTauh);
  Mat3 l_r = Skew(u_k.segment<3>(D::kFh));  // ∂l̇/∂r = Σ [f]×
  std::array<Mat3, kFeet> l_p;              // ∂l̇/∂p_j = −[f_j]×
  for (int j = 0; j < kFeet; ++j) {
    const Vec3 f = u_k.segment<3>(D::kF + 3 * j);
    f_sum += f;
    torque += (x_k1.segment<3>(D::kP + 3 * j) - r).cross(f);
    const Mat3 sf = Skew(f);
    l_r += sf;
    l_p[static_cast<std::size_t>(j)] = -sf;
  }
  RobotOcpState flow;
  flow.segment<3>(D::kR) = x_k1.segment<3>(D::kV);
  flow.segment<3>(D::kV) = f_sum / p.mass + Vec3(0, 0, -kGravity);
  flow.segment<3>(D::kTheta) = theta_dot;
  flow.segment<3>(D::kL) = torque;
  flow.segment<12>(D::kP) = u_k.segment<12>(D::kPdot);
  const RobotOcpState d = x_k1 - x_k - dt * flow;

  // N = (I − dt T_θ)⁻¹ and dt N T_l.
  const Mat3 n_inv = (Mat3::Identity() - dt * t_theta).inverse();
  Mat3 ntl;
  ntl.noalias() = dt * n_inv * t_l;

  auto& A = *A_out;
  A.setZero();
  A.block<3, 3>(D::kR, D::kR).setIdentity();
  A.block<3, 3>(D::kR, D::kV) = dt * Mat3::Identity();
  A.block<3, 3>(D::kV, D::kV).setIdentity();
  A.block<3, 3>(D::kL, D::kR) = dt * l_r;
  A.block<3, 3>(D::kL, D::kV) = (dt * dt) * l_r;
  A.block<3, 3>(D::kL, D::kL).setIdentity();
  for (int j = 0; j < kFeet; ++j) {
    A.block<3, 3>(D::kL, D::kP + 3 * j) = dt * l_p[static_cast<std::size_t>(j)];
  }
  A.block<12, 12>(D::kP, D::kP).setIdentity();
  for (int j = 0; j < kFeet; ++j) {
    if (!InStance(mode, j)) A(D::kP + 3 * j + 2, D::kP + 3 * j + 2) = 1.0 - dt * kz;
  }
  A.block<3, 24>(D::kTheta, 0).noalias() = ntl * A.block<3, 24>(D::kL, 0);
  A.block<3, 3>(D::kTheta, D::kTheta) = n_inv;

  auto& B = *B_out;
  B.setZero();
  const double dtm = dt / p.mass;
  for (int c = 0; c < map.n_free; ++c) {
    const int full = map.full_of_free[static_cast<std::size_t>(c)];
    if (full < D::kPdot) {  // stance foot force
      const int j = full / 3, a = full % 3;
      B(D::kV + a, c) = dtm;
      B(D::kR + a, c) = dt * dtm;
      Vec3 e = Vec3::Zero();
      e(a) = 1.0;
      B.block<3, 1>(D::kL, c) = dt * (x_k1.segment<3>(D::kP + 3 * j) - r).cross(e) + (dt * dt * dtm) * l_r.col(a);
    } else if (full < D::kFh) {  // swing foot velocity x/y
      B(D::kP + (full - D::kPdot), c) = dt;
    } else if (full < D::kTauh) {
      const int a = full - D::kFh;
      B(D::kV + a, c) = dtm;
      B(D::kR + a, c) = dt * dtm;
      Vec3 e = Vec3::Zero();
      e(a) = 1.0;
      B.block<3, 1>(D::kL, c) = dt * (p_h_k1 - r).cross(e) + (dt * dt * dtm) * l_r.col(a);
    } else {
      B(D::kL + (full - D::kTauh), c) = dt;
    }
  }
  B.block<3, 18>(D::kTheta, 0).noalias() = ntl * B.block<3, 18>(D::kL, 0);

  // b = −M⁻¹ d by the same block substitution.
  auto& b = *b_out;
  b = -d;
  b.segment<3>(D::kR) += dt * b.segment<3>(D::kV);
  Vec3 bl = b.segment<3>(D::kL) + dt * l_r * b.segment<3>(D::kR);
  for (int j = 0; j < kFeet; ++j) bl += dt * l_p[static_cast<std::size_t>(j)] * b.segment<3>(D::kP + 3 * j);
  b.segment<3>(D::kL) = bl;
  b.segment<3>(D::kTheta) = n_inv * b.segment<3>(D::kTheta) + ntl * bl;
  return d.lpNorm<1>();
}

}  // namespace aclm::planning
