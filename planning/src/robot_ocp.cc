#include "aclm/planning/robot_ocp.h"

#include "aclm/planning/cbf.h"

#include <cmath>
#include <initializer_list>

namespace aclm::planning {

using D = RobotDims;

namespace {

constexpr int kU0 = RobotDims::kNx;  // index offset of the full input in [x; u]

Eigen::Matrix<double, 24, 1> StateWeights(const RobotWeights& w) {
  Eigen::Matrix<double, 24, 1> q;
  q << w.q_pos, w.q_vel, w.q_theta, w.q_momentum, Eigen::Matrix<double, 12, 1>::Constant(w.q_feet);
  return q;
}

Eigen::Matrix<double, 30, 1> InputWeights(const RobotWeights& w) {
  Eigen::Matrix<double, 30, 1> r;
  r << Eigen::Matrix<double, 12, 1>::Constant(w.r_foot_force), Eigen::Matrix<double, 12, 1>::Constant(w.r_foot_velocity),
      Eigen::Matrix<double, 6, 1>::Constant(w.r_handle_wrench);
  return r;
}

// Gauss–Newton sink in the reduced coordinates [x; u_free] of one node.
struct RobotQuadSink {
  static constexpr bool kNeedsGradient = true;
  LqStage<24, 18>* lq;
  const InputMap* map;
  double weight;
  double merit = 0.0;
  std::array<int, SparseRow::kMax> red{};  // reduced index: < 24 state, ≥ 24 free input + 24
  void Barrier(double h, const SparseRow& row, const BarrierParams& bp) {
    const BarrierValue b = RelaxedBarrier(h, bp);
    merit += weight * b.value;
    int n = 0;
    std::array<double, SparseRow::kMax> v{};
    for (int i = 0; i < row.n; ++i) {
      const int id = row.idx[static_cast<std::size_t>(i)];
      int r;
      if (id < kU0) {
        r = id;
      } else {
        const int f = map->free_of_full[static_cast<std::size_t>(id - kU0)];
        if (f < 0) continue;  // a fixed input (zero by selection): no variation
        r = kU0 + f;
      }
      red[static_cast<std::size_t>(n)] = r;
      v[static_cast<std::size_t>(n)] = row.val[static_cast<std::size_t>(i)];
      ++n;
    }
    const double g1 = weight * b.d1, g2 = weight * b.d2;
    for (int i = 0; i < n; ++i) {
      const int ri = red[static_cast<std::size_t>(i)];
      const double vi = v[static_cast<std::size_t>(i)];
      if (ri < kU0) lq->q(ri) += g1 * vi; else lq->r(ri - kU0) += g1 * vi;
      for (int j = 0; j < n; ++j) {
        const int rj = red[static_cast<std::size_t>(j)];
        const double hij = g2 * vi * v[static_cast<std::size_t>(j)];
        if (ri < kU0) {
          if (rj < kU0) lq->Q(ri, rj) += hij;
        } else if (rj < kU0) {
          lq->S(ri - kU0, rj) += hij;
        } else {
          lq->R(ri - kU0, rj - kU0) += hij;
        }
      }
    }
  }
  // As Barrier, plus the term B'(h)·∇²h for a constraint whose curvature lives on the three
  // inputs starting at full index u_block (the friction cones: PSD because h is concave
  // there and B' < 0, and needed for convergence at the cone's apex).
  void BarrierCurved(double h, const SparseRow& row, const BarrierParams& bp, int u_block, const Mat3& d2h) {
    Barrier(h, row, bp);
    const double g1 = weight * RelaxedBarrier(h, bp).d1;
    for (int a = 0; a < 3; ++a) {
      const int fa = map->free_of_full[static_cast<std::size_t>(u_block - kU0 + a)];
      if (fa < 0) continue;
      for (int b = 0; b < 3; ++b) {
        const int fb = map->free_of_full[static_cast<std::size_t>(u_block - kU0 + b)];
        if (fb >= 0) lq->R(fa, fb) += g1 * d2h(a, b);
      }
    }
  }
};

template <class Sink>
void Cone(Sink& sink, int u_index, const Vec3& f, const Vec3& n, double friction, double eps,
          const BarrierParams& bp) {
  SparseRow row;
  const double fn = n.dot(f);
  if constexpr (Sink::kNeedsGradient) row.Add3(u_index, n);
  sink.Barrier(fn, row, bp);
  const Vec3 ft = f - fn * n;
  const double s = std::sqrt(ft.squaredNorm() + eps * eps);
  row.Clear();
  Mat3 d2h = Mat3::Zero();
  if constexpr (Sink::kNeedsGradient) {
    row.Add3(u_index, Vec3(friction * n - ft / s));
    // ∇²h = −∇²s = −(P_t − f_t f_tᵀ / s²) / s with P_t = I − n nᵀ.
    d2h = -(Mat3::Identity() - n * n.transpose() - ft * ft.transpose() / (s * s)) / s;
  }
  sink.BarrierCurved(friction * fn - s, row, bp, u_index, d2h);
}

}  // namespace

template <class Sink>
void RobotBarrierTerms(const RobotOcpModel& m, const RobotNodeContext& c, const RobotOcpState& x, const RobotOcpInput& u,
                       Sink& sink) {
  const ConstraintParams& cp = m.constraints;
  const Vec3 r = x.segment<3>(D::kR);
  const Vec3 v = x.segment<3>(D::kV);
  RotationZyx rot;
  CalcRotationZyx(x.segment<3>(D::kTheta), &rot);
  SparseRow row;
  for (int j = 0; j < kFeet; ++j) {
    const auto uj = static_cast<std::size_t>(j);
    if (InStance(c.mode, j)) {
      Cone(sink, kU0 + D::kF + 3 * j, u.segment<3>(D::kF + 3 * j), c.foot_normal[uj], cp.friction_coeff,
           cp.cone_smoothing, cp.friction);
      if (cp.perceptive && c.region[uj] >= 0 && m.terrain != nullptr) {
        const ConvexRegion& reg = m.terrain->region(c.region[uj]);
        for (int e = 0; e < reg.edges; ++e) {
          const auto ue = static_cast<std::size_t>(e);
          row.Clear();
          if constexpr (Sink::kNeedsGradient) {
            row.Add(D::kP + 3 * j, -reg.a[ue].x());
            row.Add(D::kP + 3 * j + 1, -reg.a[ue].y());
          }
          const double h = reg.b[ue] - reg.a[ue].x() * x(D::kP + 3 * j) - reg.a[ue].y() * x(D::kP + 3 * j + 1);
          sink.Barrier(h, row, cp.foot_placement);
        }
      }
    }
    // Kinematic box around the nominal foot, body frame.
    const Vec3 d = x.segment<3>(D::kP + 3 * j) - r;
    const Vec3 p_rel = rot.R.transpose() * d - m.robot.nominal_foot_B[uj];
    for (int a = 0; a < 3; ++a) {
      for (const double sgn : {-1.0, 1.0}) {
        row.Clear();
        if constexpr (Sink::kNeedsGradient) {
          const Vec3 col = rot.R.col(a);
          row.Add3(D::kP + 3 * j, -sgn * col);
          row.Add3(D::kR, sgn * col);
          row.Add3(D::kTheta, Vec3(-sgn * rot.dR[0].col(a).dot(d), -sgn * rot.dR[1].col(a).dot(d),
                                   -sgn * rot.dR[2].col(a).dot(d)));
        }
        sink.Barrier(cp.foot_box_half(a) - sgn * p_rel(a), row, cp.foot_box);
      }
    }
  }
  // Handle: friction cone and positive normal force (normal: the handle frame's −z, so the
  // gravity-sharing pull lies inside), torque box in the handle frame.
  const Vec3 n_h = -c.R_handle.col(2);
  Cone(sink, kU0 + D::kFh, u.segment<3>(D::kFh), n_h, cp.handle_friction_coeff, cp.cone_smoothing, cp.friction);
  for (int a = 0; a < 3; ++a) {
    const Vec3 e = c.R_handle.col(a);
    const double tau = e.dot(u.segment<3>(D::kTauh));
    for (const double sgn : {-1.0, 1.0}) {
      row.Clear();
      if constexpr (Sink::kNeedsGradient) row.Add3(kU0 + D::kTauh, -sgn * e);
      sink.Barrier(cp.handle_torque_max(a) - sgn * tau, row, cp.handle_torque);
    }
  }
  // Orientation limits (pitch, roll).
  for (int a = 1; a < 3; ++a) {
    for (const double sgn : {-1.0, 1.0}) {
      row.Clear();
      if constexpr (Sink::kNeedsGradient) row.Add(D::kTheta + a, -sgn);
      sink.Barrier(cp.robot_tilt_max - sgn * x(D::kTheta + a), row, cp.orientation);
    }
  }
  // CBF obstacle avoidance, continuous form ∇h·ẋ + α h ≥ 0 with h = ‖d‖² − (r_o + r_i)², one
  // row per collision sphere and obstacle (planning/cbf.h).
  if (m.terrain != nullptr) {
    for (int o = 0; o < m.terrain->obstacle_count(); ++o) {
      const Obstacle& ob = m.terrain->obstacle(o);
      for (int s = 0; s < m.robot.collision_spheres; ++s) {
        const CbfRow cb = CalcCbf(ob, r, v, x(D::kTheta), m.robot.collision_offset_B[static_cast<std::size_t>(s)],
                                  m.robot.collision_radius, cp.cbf_alpha);
        row.Clear();
        if constexpr (Sink::kNeedsGradient) {
          row.Add3(D::kR, cb.db_dr);
          row.Add3(D::kV, cb.db_dv);
          row.Add(D::kTheta, cb.db_dyaw);
        }
        sink.Barrier(cb.b, row, cp.cbf);
      }
    }
  }
  if (cp.inter_system) {
    // Arm workspace box: the handle (payload's latest iterate, a constant) around its
    // nominal position in the robot body frame.
    const Vec3 d = c.p_handle - r;
    const Vec3 p_rel = rot.R.transpose() * d - m.arm_nominal_B;
    for (int a = 0; a < 3; ++a) {
      for (const double sgn : {-1.0, 1.0}) {
        row.Clear();
        if constexpr (Sink::kNeedsGradient) {
          row.Add3(D::kR, sgn * rot.R.col(a));
          row.Add3(D::kTheta, Vec3(-sgn * rot.dR[0].col(a).dot(d), -sgn * rot.dR[1].col(a).dot(d),
                                   -sgn * rot.dR[2].col(a).dot(d)));
        }
        sink.Barrier(cp.arm_box_half(a) - sgn * p_rel(a), row, cp.arm_box);
      }
    }
    // Formation: CoM near its nominal offset in the payload frame (x-y).
    const Vec3 pf = c.R0.transpose() * (r - c.r0) - m.formation_offset_P;
    for (int a = 0; a < 2; ++a) {
      for (const double sgn : {-1.0, 1.0}) {
        row.Clear();
        if constexpr (Sink::kNeedsGradient) row.Add3(D::kR, -sgn * c.R0.col(a));
        sink.Barrier(cp.formation_half - sgn * pf(a), row, cp.formation);
      }
    }
  }
}

template void RobotBarrierTerms<ValueSink>(const RobotOcpModel&, const RobotNodeContext&, const RobotOcpState&,
                                           const RobotOcpInput&, ValueSink&);
template void RobotBarrierTerms<MarginSink>(const RobotOcpModel&, const RobotNodeContext&, const RobotOcpState&,
                                            const RobotOcpInput&, MarginSink&);

double RobotProblem::StageCost(int k, const State& x_k, const Input& u_k) const {
  const RobotNodeContext& c = c_[k];
  const auto qw = StateWeights(m_->weights);
  const auto rw = InputWeights(m_->weights);
  double cost = 0.5 * (qw.array() * (x_k - c.x_ref).array().square()).sum() +
                0.5 * (rw.array() * (u_k - c.u_ref).array().square()).sum();
  if (c.al_active) cost += 0.5 * m_->rho * (u_k.segment<6>(D::kFh) - c.al_target).squaredNorm();
  return m_->dt * cost;
}

double RobotProblem::BarrierSum(int k, const State& x_k, const Input& u_k) const {
  ValueSink sink;
  sink.weight = m_->dt;
  RobotBarrierTerms(*m_, c_[k], x_k, u_k, sink);
  return sink.merit;
}

double RobotProblem::LinearizeStage(int k, const State& x_k, const Input& u_k, const State& x_k1, Lq* lq,
                                    double* defect) const {
  const RobotOcpModel& m = *m_;
  const RobotNodeContext& c = c_[k];
  const double dt = m.dt;
  const double kz = m.gait.swing_feedback_kz;
  *defect = LinearizeRobotStep(m.robot, dt, kz, c.mode, c.map, x_k, u_k, x_k1, c_[k + 1].p_handle, &lq->A, &lq->B,
                               &lq->b);
  lq->nu = c.map.n_free;
  // Tracking and regularization (diagonal).
  const auto qw = StateWeights(m.weights);
  const auto rw = InputWeights(m.weights);
  const State dxr = x_k - c.x_ref;
  const Input dur = u_k - c.u_ref;
  lq->Q.setZero();
  lq->Q.diagonal() = dt * qw;
  lq->q = dt * qw.cwiseProduct(dxr);
  lq->S.setZero();
  lq->R.setZero();
  lq->r.setZero();
  for (int f = 0; f < kNu; ++f) {
    if (f < c.map.n_free) {
      const int full = c.map.full_of_free[static_cast<std::size_t>(f)];
      lq->R(f, f) = dt * rw(full);
      lq->r(f) = dt * rw(full) * dur(full);
    } else {
      lq->R(f, f) = 1.0;  // inert padding
    }
  }
  // Eliminated swing ṗ_z = v_ref + k_z (z_ref − p_z): its regularization acts on p_z.
  for (int j = 0; j < kFeet; ++j) {
    if (InStance(c.mode, j)) continue;
    const int iu = D::kPdot + 3 * j + 2, ix = D::kP + 3 * j + 2;
    lq->Q(ix, ix) += dt * rw(iu) * kz * kz;
    lq->q(ix) += -kz * dt * rw(iu) * dur(iu);
  }
  double merit = 0.5 * (qw.array() * dxr.array().square()).sum() + 0.5 * (rw.array() * dur.array().square()).sum();
  if (c.al_active) {
    const Eigen::Matrix<double, 6, 1> e = u_k.segment<6>(D::kFh) - c.al_target;
    merit += 0.5 * m.rho * e.squaredNorm();
    for (int a = 0; a < 6; ++a) {  // f_h, τ_h are free inputs 0..5
      lq->R(a, a) += dt * m.rho;
      lq->r(a) += dt * m.rho * e(a);
    }
  }
  merit *= dt;
  RobotQuadSink sink{lq, &c.map, dt};
  RobotBarrierTerms(m, c, x_k, u_k, sink);
  return merit + sink.merit;
}

double RobotProblem::LinearizeTerminal(const State& x_n, Lq* lq) const {
  const auto qw = StateWeights(m_->weights);
  const State dx = x_n - c_[n_].x_ref;
  lq->Q.setZero();
  lq->Q.diagonal() = qw;
  lq->q = qw.cwiseProduct(dx);
  return 0.5 * (qw.array() * dx.array().square()).sum();
}

double RobotProblem::EvalStage(int k, const State& x_k, const Input& u_k, const State& x_k1, double* defect) const {
  *defect = RobotDefect(m_->robot, m_->dt, x_k, u_k, x_k1, c_[k + 1].p_handle).lpNorm<1>();
  return StageCost(k, x_k, u_k) + BarrierSum(k, x_k, u_k);
}

double RobotProblem::EvalTerminal(const State& x_n) const {
  const auto qw = StateWeights(m_->weights);
  return 0.5 * (qw.array() * (x_n - c_[n_].x_ref).array().square()).sum();
}

void RobotProblem::ApplyStep(int k, const State& x_k_new, const Eigen::Matrix<double, kNu, 1>& du, double alpha,
                             Input* u_k) const {
  const RobotNodeContext& c = c_[k];
  for (int f = 0; f < c.map.n_free; ++f) (*u_k)(c.map.full_of_free[static_cast<std::size_t>(f)]) += alpha * du(f);
  ApplyRobotElimination(c.mode, c.swing, m_->gait.swing_feedback_kz, x_k_new, u_k);
}

void RobotProblem::Project(int k, const State& x_k, Input* u_k) const {
  ApplyRobotElimination(c_[k].mode, c_[k].swing, m_->gait.swing_feedback_kz, x_k, u_k);
}

}  // namespace aclm::planning
