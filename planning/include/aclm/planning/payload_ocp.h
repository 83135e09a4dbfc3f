#pragma once
// The payload subproblem (paper eqs. raw_payload_dynamics with the copies ū, and
// primal-a): state x0 = [r0, ṙ0, θ0, l0] (12), input u0 = [f̄_ih, τ̄_ih]_i (6R), the wrench ON
// the payload at handle i (DESIGN.md "Conventions"; τ̄ inside the sum):
//   r̈0 = Σ f̄_ih/m0 + g,  l̇0 = Σ [(p_ih − r0) × f̄_ih + τ̄_ih],  p_ih − r0 = R(θ0) o_i.
// Backward Euler as for the robot; the 6×6 attitude/momentum block of (I − dt F_x) is
// inverted per node (by its Schur complement: InvertPayloadAttitudeBlock). Header-only (templated on the team size R). Allocation-free.

#include <Eigen/Core>
#include <Eigen/LU>
#include <array>
#include <initializer_list>

#include "aclm/planning/cbf.h"
#include "aclm/planning/params.h"
#include "aclm/planning/riccati.h"
#include "aclm/planning/riccati_payload.h"
#include "aclm/planning/sparse_row.h"
#include "aclm/planning/terrain.h"

namespace aclm::planning {

struct PayloadDims {
  static constexpr int kNx = 12;
  static constexpr int kR = 0, kV = 3, kTheta = 6, kL = 9;
};
using PayloadState = Eigen::Matrix<double, 12, 1>;

template <int R>
using PayloadInput = Eigen::Matrix<double, 6 * R, 1>;

// Continuous payload flow.
template <int R>
PayloadState PayloadFlow(const PayloadParams& p, const PayloadState& x, const PayloadInput<R>& u) {
  PayloadState dx;
  // One set of sines and cosines for the closed-form R (torques) and the product-form R of
  // the Euler rates (the two differ in the last bit; each is kept where it was used).
  const ZyxTrig trig = CalcZyxTrig(x.segment<3>(6));
  const Mat3 rot = RotationFromZyx(trig);
  RotationZyx rot_product;
  CalcRotationZyxProduct(trig, &rot_product.R);
  Vec3 f = Vec3::Zero(), t = Vec3::Zero();
  for (int i = 0; i < R; ++i) {
    const Vec3 fi = u.template segment<3>(6 * i);
    f += fi;
    t += (rot * p.handle_B[static_cast<std::size_t>(i)]).cross(fi) + u.template segment<3>(6 * i + 3);
  }
  dx.segment<3>(0) = x.segment<3>(3);
  dx.segment<3>(3) = f / p.mass + Vec3(0, 0, -kGravity);
  dx.segment<3>(6) =
      CalcEulerRatesFromMomentum(rot_product, trig, x.segment<3>(9), p.inertia_B.inverse(), nullptr, nullptr);
  dx.segment<3>(9) = t;
  return dx;
}

// Handle i's position and frame for a payload state.
inline Vec3 HandlePosition(const PayloadParams& p, const PayloadState& x, int i) {
  return x.segment<3>(0) + RotationFromZyx(x.segment<3>(6)) * p.handle_B[static_cast<std::size_t>(i)];
}
inline Mat3 HandleFrame(const PayloadParams& p, const PayloadState& x, int i) {
  return RotationFromZyx(x.segment<3>(6)) * RotZ(p.handle_yaw[static_cast<std::size_t>(i)]);
}

// Inverse of the attitude/momentum block of the backward-Euler step's I − dt·F_x,
//   M = [I − dt T_θ, −dt T_l; −dt L_θ, I]  (6×6, T_θ = ∂θ̇/∂θ, T_l = ∂θ̇/∂l, L_θ = ∂l̇/∂θ),
// by the Schur complement of its identity block, S = I − dt T_θ − dt² T_l L_θ (3×3):
//   M⁻¹ = [S⁻¹, dt S⁻¹T_l; dt L_θ S⁻¹, I + dt² L_θ S⁻¹T_l].
// One closed-form 3×3 inverse (S = I + O(dt)) and four 3×3 products instead of a pivoted
// 6×6 LU and its triangular solves against the identity. Rounds differently from the LU
// (tests/planning/payload_model_test.cc bounds the difference at rounding level).
inline Eigen::Matrix<double, 6, 6> InvertPayloadAttitudeBlock(double dt, const Mat3& t_theta, const Mat3& t_l,
                                                              const Mat3& l_theta) {
  Mat3 tl_lt;
  tl_lt.noalias() = t_l * l_theta;
  const Mat3 s = Mat3::Identity() - dt * t_theta - (dt * dt) * tl_lt;
  const Mat3 si = s.inverse();
  Mat3 x, y, d;
  x.noalias() = si * t_l;
  x *= dt;  // dt S⁻¹T_l
  y.noalias() = l_theta * si;
  y *= dt;  // dt L_θ S⁻¹
  d.noalias() = l_theta * x;
  d *= dt;
  d += Mat3::Identity();  // I + dt² L_θ S⁻¹T_l
  Eigen::Matrix<double, 6, 6> w;
  w << si, x, y, d;
  return w;
}

// V̂ (12×6) with V̂V̂ᵀ = BBᵀ for the payload's B = E·G (riccati_payload.h, the factored
// sweep): E = [dt·dtm·I 0; dtm·I 0; 0 W_l], G = [F; Y_l], GGᵀ = [R·I, dt[s]×ᵀ; dt[s]×,
// dt²(Σ[o_i]×[o_i]×ᵀ + R·I)] with o_i the lever arms and s = Σo_i. Its Cholesky factor is
// L_G = [√R·I 0; dt[s]×/√R, dt·L₂₂] with L₂₂L₂₂ᵀ = Σ[d_i]×[d_i]×ᵀ + R·I, d_i = o_i − s/R
// (the parallel-axis form of the Schur complement: positive definite for every team,
// eigenvalues in [R, R + Σ|d_i|²]), so V̂ = E·L_G is formed in O(R) plus a 6×3·3×6 product.
// `w_l` is W_l (6×3), the momentum columns of the attitude block's inverse.
template <int R>
void CalcPayloadInputFactor(double dt, double dtm, const std::array<Vec3, R>& arms,
                            const Eigen::Matrix<double, 6, 3>& w_l, Eigen::Matrix<double, 12, 6>* v_hat) {
  Vec3 s = Vec3::Zero();
  for (const Vec3& a : arms) s += a;
  const Vec3 mean = s / static_cast<double>(R);
  Mat3 m = Mat3::Zero();  // Σ d dᵀ
  double dd = static_cast<double>(R);
  for (const Vec3& a : arms) {
    const Vec3 d = a - mean;
    m.noalias() += d * d.transpose();
    dd += d.squaredNorm();
  }
  m = dd * Mat3::Identity() - m;  // Σ[d]×[d]×ᵀ + R·I = (R + Σ|d|²)I − Σ d dᵀ
  // 3×3 Cholesky of m (positive definite, eigenvalues ≥ R).
  Mat3 l = Mat3::Zero();
  l(0, 0) = std::sqrt(m(0, 0));
  l(1, 0) = m(1, 0) / l(0, 0);
  l(2, 0) = m(2, 0) / l(0, 0);
  l(1, 1) = std::sqrt(m(1, 1) - l(1, 0) * l(1, 0));
  l(2, 1) = (m(2, 1) - l(2, 0) * l(1, 0)) / l(1, 1);
  l(2, 2) = std::sqrt(m(2, 2) - l(2, 0) * l(2, 0) - l(2, 1) * l(2, 1));
  const double sq = std::sqrt(static_cast<double>(R));
  const double k = dt / sq;
  Eigen::Matrix<double, 3, 6> lg;  // the lower 3 rows of L_G
  lg << 0.0, -k * s(2), k * s(1), dt * l(0, 0), 0.0, 0.0,  //
      k * s(2), 0.0, -k * s(0), dt * l(1, 0), dt * l(1, 1), 0.0,  //
      -k * s(1), k * s(0), 0.0, dt * l(2, 0), dt * l(2, 1), dt * l(2, 2);
  Eigen::Matrix<double, 12, 6>& v = *v_hat;
  v.template topRows<6>().setZero();
  for (int a = 0; a < 3; ++a) {
    v(a, a) = dt * dtm * sq;
    v(3 + a, a) = dtm * sq;
  }
  v.template bottomRows<6>().noalias() = w_l * lg;
}

// `v_hat`, where given, receives the factor of BBᵀ (CalcPayloadInputFactor).
template <int R>
double LinearizePayloadStep(const PayloadParams& p, double dt, const PayloadState& x_k, const PayloadInput<R>& u,
                            const PayloadState& x1, LqStage<12, 6 * R>* lq,
                            Eigen::Matrix<double, 12, 6>* v_hat = nullptr) {
  // R(θ1), its derivatives and the Euler-rate maps from one set of sines and cosines, and
  // each handle's lever arm R o_i formed once (torque and B below).
  const ZyxTrig trig = CalcZyxTrig(x1.segment<3>(6));
  RotationZyx rot;
  CalcRotationZyx(trig, &rot);
  Mat3 t_theta, t_l;
  const Vec3 theta_dot = CalcEulerRatesFromMomentum(rot, trig, x1.segment<3>(9), p.inertia_B.inverse(), &t_theta, &t_l);
  Vec3 f = Vec3::Zero(), t = Vec3::Zero();
  Mat3 l_theta = Mat3::Zero();
  std::array<Vec3, R> arms;  // R(θ1) o_i
  for (int i = 0; i < R; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const Vec3 fi = u.template segment<3>(6 * i);
    arms[ui] = rot.R * p.handle_B[ui];
    f += fi;
    t += arms[ui].cross(fi) + u.template segment<3>(6 * i + 3);
    for (int b = 0; b < 3; ++b) l_theta.col(b) += (rot.dR[b] * p.handle_B[ui]).cross(fi);
  }
  PayloadState flow;
  flow << x1.segment<3>(3), f / p.mass + Vec3(0, 0, -kGravity), theta_dot, t;
  const PayloadState d = x1 - x_k - dt * flow;
  const Eigen::Matrix<double, 6, 6> w = InvertPayloadAttitudeBlock(dt, t_theta, t_l, l_theta);
  // A and B have a fixed zero pattern: their other entries are the zeros LqStage starts
  // with (nothing else writes this stage's A or B), so only these blocks are written.
  auto& A = lq->A;
  A.template block<3, 3>(0, 0).setIdentity();
  A.template block<3, 3>(0, 3) = dt * Mat3::Identity();
  A.template block<3, 3>(3, 3).setIdentity();
  A.template block<6, 6>(6, 6) = w;
  auto& B = lq->B;
  const double dtm = dt / p.mass;
  Eigen::Matrix<double, 3, 6 * R> yl;
  yl.setZero();
  for (int i = 0; i < R; ++i) {
    const Vec3& arm = arms[static_cast<std::size_t>(i)];
    for (int a = 0; a < 3; ++a) {
      B(3 + a, 6 * i + a) = dtm;
      B(a, 6 * i + a) = dt * dtm;
      Vec3 e = Vec3::Zero();
      e(a) = 1.0;
      yl.col(6 * i + a) = dt * arm.cross(e);
      yl(a, 6 * i + 3 + a) = dt;
    }
  }
  B.template block<6, 6 * R>(6, 0).noalias() = w.template rightCols<3>() * yl;
  if (v_hat != nullptr) CalcPayloadInputFactor<R>(dt, dtm, arms, w.template rightCols<3>(), v_hat);
  auto& b = lq->b;
  b = -d;
  b.template segment<3>(0) += dt * b.template segment<3>(3);
  const Eigen::Matrix<double, 6, 1> y6 = b.template segment<6>(6);
  b.template segment<6>(6).noalias() = w * y6;
  lq->nu = 6 * R;
  return d.template lpNorm<1>();
}

struct PayloadOcpModel {
  PayloadParams payload{};
  PayloadWeights weights{};
  ConstraintParams constraints{};
  double dt = 0.01;
  double rho = 1.0;
  std::array<Vec3, kMaxRobots> arm_nominal_B{};        // per robot (robot body frame)
  std::array<Vec3, kMaxRobots> formation_offset_P{};   // per robot (payload frame)
  const Terrain* terrain = nullptr;
};

template <int R>
struct PayloadNodeContext {
  PayloadState x_ref = PayloadState::Zero();
  PayloadInput<R> u_ref = PayloadInput<R>::Zero();
  PayloadInput<R> al_target = PayloadInput<R>::Zero();  // −(u_h,i + w_i) per robot
  bool al_active = false;
  double terrain_height = 0.0;  // under the payload's reference
  // Robots' latest iterates (constants for the inter-system terms).
  std::array<Vec3, R> robot_r{};
  std::array<Mat3, R> robot_R{};
};

template <int R>
class PayloadProblem {
 public:
  static constexpr int kNx = 12;
  static constexpr int kNu = 6 * R;
  // S = 0 and R = c·I at every stage (barriers act on the state only): SqpSolver uses the
  // push-through recursion of riccati_payload.h, whose cost grows with R only through BBᵀ.
  static constexpr bool kScaledIdentityInputs = true;
  // A = [I dt·I 0; 0 I 0; 0 0 A_θl] at every stage (LinearizePayloadStep): the sweep's Aᵀ
  // products run over its nonzero blocks (riccati_payload.h, HasPayloadTransitionPattern).
  static constexpr bool kPayloadTransition = true;
  // Each stage's Lq carries V̂ with V̂V̂ᵀ = BBᵀ (rank 6 for every team size): SqpSolver runs
  // the factored sweep (riccati_payload.h, RiccatiBackwardPayloadFactored).
  static constexpr bool kPayloadInputFactor = true;
  using State = PayloadState;
  using Input = PayloadInput<R>;
  // Stages carry the factor of BBᵀ (riccati_payload.h, the factored sweep SqpSolver runs).
  using Lq = PayloadLqStage<kNx, kNu>;

  PayloadProblem(const PayloadOcpModel* m, const PayloadNodeContext<R>* c, int n, const State* x_init)
      : m_(m), c_(c), n_(n), x_init_(x_init) {}

  // Every barrier term of node state x, in a fixed order: OwnBarriers, then (inter_system)
  // InterSystemBarriers. Sinks take SparseRow and PatternRow gradients.
  template <class Sink>
  void Barriers(const PayloadNodeContext<R>& c, const State& x, Sink& sink) const {
    OwnBarriers(c, x, sink);
    if (!m_->constraints.inter_system) return;
    // Only the value sinks' R is needed without gradients (the product form, as with them).
    const ZyxTrig trig = CalcZyxTrig(x.segment<3>(6));
    RotationZyx rot;
    if constexpr (Sink::kNeedsGradient) {
      CalcRotationZyx(trig, &rot);
    } else {
      CalcRotationZyxProduct(trig, &rot.R);
    }
    InterSystemBarriers(c, x, rot, sink);
  }

  // Height, tilt and obstacle (CBF) rows of the payload itself.
  template <class Sink>
  void OwnBarriers(const PayloadNodeContext<R>& c, const State& x, Sink& sink) const {
    const ConstraintParams& cp = m_->constraints;
    SparseRow row;
    const double hz = x(2) - c.terrain_height;
    row.Clear();
    if constexpr (Sink::kNeedsGradient) row.Add(2, 1.0);
    sink.Barrier(hz - cp.payload_height_min, row, cp.payload_height);
    row.Clear();
    if constexpr (Sink::kNeedsGradient) row.Add(2, -1.0);
    sink.Barrier(cp.payload_height_max - hz, row, cp.payload_height);
    for (int a = 1; a < 3; ++a) {
      for (const double sgn : {-1.0, 1.0}) {
        row.Clear();
        if constexpr (Sink::kNeedsGradient) row.Add(6 + a, -sgn);
        sink.Barrier(cp.payload_tilt_max - sgn * x(6 + a), row, cp.orientation);
      }
    }
    const Vec3 r = x.segment<3>(0), v = x.segment<3>(3);
    if (m_->terrain != nullptr) {
      for (int o = 0; o < m_->terrain->obstacle_count(); ++o) {
        const Obstacle& ob = m_->terrain->obstacle(o);
        for (int s = 0; s < m_->payload.collision_spheres; ++s) {
          // One row per collision sphere and obstacle (planning/cbf.h); yaw is x(6).
          const CbfRow cb = CalcCbf(ob, r, v, x(6), m_->payload.collision_offset_B[static_cast<std::size_t>(s)],
                                    m_->payload.collision_radius, cp.cbf_alpha);
          row.Clear();
          if constexpr (Sink::kNeedsGradient) {
            row.Add3(0, cb.db_dr);
            row.Add3(3, cb.db_dv);
            row.Add(6, cb.db_dyaw);
          }
          sink.Barrier(cb.b, row, cp.cbf);
        }
      }
    }
  }

  // The state indices every inter-system row touches: r0 (0..2) and θ0 (6..8).
  static constexpr std::array<int, 6> kPattern = {0, 1, 2, 6, 7, 8};
  using PatternRow = Eigen::Matrix<double, 6, 1>;  // a gradient on kPattern
  // A PatternRow times ±1 (exact), as the sinks see it: the ± terms of a box share g.
  struct SignedPatternRow {
    const PatternRow& g;
    double sign;
  };

  // The inter-system terms of one node, per robot i and in this order: arm box axis a = 0..2
  // (terms 2a, 2a + 1) and formation axis a = 0, 1 (terms 6 + 2a, 7 + 2a); each axis is a pair
  // h = half − sgn·p(a) for sgn = −1, +1, whose gradients are g and −g.
  static constexpr int kTermsPerRobot = 10;
  struct InterSystemTerms {
    std::array<double, kTermsPerRobot * R> h;
    std::array<PatternRow, kTermsPerRobot / 2 * R> g;  // (6) ∂h/∂(r0, θ0) of each pair's sgn = −1 term
  };

  // Arm box with the robot's latest iterate constant, p_rel = R_iᵀ(r0 + R0 o_i − r_i) − nom, and
  // formation with the robot constant, pf = R0ᵀ(r_i − r0) − offset (x-y). All values (and,
  // kGradient, gradients) are formed before any is used, so that the sinks' packet loads of g
  // never wait on the scalar stores that wrote it. `rot` holds R(θ0) and, kGradient, dR.
  template <bool kGradient>
  void CalcInterSystemTerms(const PayloadNodeContext<R>& c, const State& x, const RotationZyx& rot,
                            InterSystemTerms* t) const {
    const ConstraintParams& cp = m_->constraints;
    const Vec3 r = x.segment<3>(0);
    for (int i = 0; i < R; ++i) {
      const auto ui = static_cast<std::size_t>(i);
      double* h = t->h.data() + kTermsPerRobot * i;
      PatternRow* g = t->g.data() + kTermsPerRobot / 2 * i;
      const Vec3 o = m_->payload.handle_B[ui];
      const Vec3 p_rel = c.robot_R[ui].transpose() * (r + rot.R * o - c.robot_r[ui]) - m_->arm_nominal_B[ui];
      std::array<Vec3, 3> d_o;  // ∂(R0 o)/∂θ0
      if constexpr (kGradient) {
        for (int b = 0; b < 3; ++b) d_o[static_cast<std::size_t>(b)] = rot.dR[b] * o;
      }
      for (int a = 0; a < 3; ++a) {
        h[2 * a] = cp.arm_box_half(a) + p_rel(a);  // sgn = −1 (−sgn·p is exact)
        h[2 * a + 1] = cp.arm_box_half(a) - p_rel(a);
        if constexpr (kGradient) {
          const Vec3 ra = c.robot_R[ui].col(a);  // ∂p_rel(a)/∂r0
          g[a] << ra, ra.dot(d_o[0]), ra.dot(d_o[1]), ra.dot(d_o[2]);
        }
      }
      const Vec3 dr = c.robot_r[ui] - r;
      const Vec3 pf = rot.R.transpose() * dr - m_->formation_offset_P[ui];
      for (int a = 0; a < 2; ++a) {
        h[6 + 2 * a] = cp.formation_half + pf(a);
        h[7 + 2 * a] = cp.formation_half - pf(a);
        if constexpr (kGradient) {
          // ∂pf(a)/∂(r0, θ0) = [−R0.col(a); ∂R0.col(a)/∂θ0 · dr].
          g[3 + a] << -rot.R.col(a), rot.dR[0].col(a).dot(dr), rot.dR[1].col(a).dot(dr), rot.dR[2].col(a).dot(dr);
        }
      }
    }
  }

  // The inter-system terms, as SignedPatternRows, in the order of InterSystemTerms.
  template <class Sink>
  void InterSystemBarriers(const PayloadNodeContext<R>& c, const State& x, const RotationZyx& rot, Sink& sink) const {
    const ConstraintParams& cp = m_->constraints;
    InterSystemTerms t;
    CalcInterSystemTerms<Sink::kNeedsGradient>(c, x, rot, &t);
    for (int p = 0; p < kTermsPerRobot / 2 * R; ++p) {
      const BarrierParams& bp = p % (kTermsPerRobot / 2) < 3 ? cp.arm_box : cp.formation;
      const PatternRow& g = t.g[static_cast<std::size_t>(p)];
      sink.Barrier(t.h[static_cast<std::size_t>(2 * p)], SignedPatternRow{g, 1.0}, bp);
      sink.Barrier(t.h[static_cast<std::size_t>(2 * p + 1)], SignedPatternRow{g, -1.0}, bp);
    }
  }

  // Gauss–Newton model of scattered rows, added into the stage's Q and q.
  struct QuadSink {
    static constexpr bool kNeedsGradient = true;
    Lq* lq;
    double weight;
    double merit = 0.0;
    void Barrier(double h, const SparseRow& row, const BarrierParams& bp) {
      const BarrierValue b = RelaxedBarrier(h, bp);
      merit += weight * b.value;
      for (int i = 0; i < row.n; ++i) {
        const int ri = row.idx[static_cast<std::size_t>(i)];
        const double vi = row.val[static_cast<std::size_t>(i)];
        lq->q(ri) += weight * b.d1 * vi;
        for (int j = 0; j < row.n; ++j)
          lq->Q(ri, row.idx[static_cast<std::size_t>(j)]) += weight * b.d2 * vi * row.val[static_cast<std::size_t>(j)];
      }
    }
  };

  // Gauss–Newton model of the inter-system terms t (LinearizeStage's path): the kPattern block
  // of Q (6×6) and segment of q are gathered once, every term's barrier value is formed
  // first (the libm log calls out of the update loop), then each term is one dense rank-1
  // update Q_p += (w d2 v) vᵀ, q_p += (w d1) v with v = ±g, packet arithmetic on a block that
  // can stay in registers instead of 42 indexed updates, and the block is scattered back.
  // Every entry receives the same products, added in the same order, as QuadSink's scattered
  // update of the equivalent SparseRow, and `merit` the same sum (bit-identical without FMA
  // contraction; tests/planning/constraints_test.cc checks it against that dense update).
  void AccumulateInterSystemQuad(const InterSystemTerms& t, double weight, double* merit, Lq* lq) const {
    const ConstraintParams& cp = m_->constraints;
    constexpr int kTerms = kTermsPerRobot * R;
    std::array<BarrierValue, kTerms> bv;
    for (int b = 0; b < kTerms; ++b) {
      const BarrierParams& bp = b % kTermsPerRobot < 6 ? cp.arm_box : cp.formation;
      bv[static_cast<std::size_t>(b)] = RelaxedBarrier(t.h[static_cast<std::size_t>(b)], bp);
    }
    Eigen::Matrix<double, 6, 6> Q;  // (6, 6) Q at kPattern × kPattern
    PatternRow q;                   // (6) q at kPattern
    for (int j = 0; j < 6; ++j) {
      const auto uj = static_cast<std::size_t>(j);
      q(j) = lq->q(kPattern[uj]);
      for (int i = 0; i < 6; ++i) Q(i, j) = lq->Q(kPattern[static_cast<std::size_t>(i)], kPattern[uj]);
    }
    double m = *merit;
    for (int p = 0; p < kTerms / 2; ++p) {
      const PatternRow& g = t.g[static_cast<std::size_t>(p)];
      for (int e = 0; e < 2; ++e) {
        const BarrierValue& b = bv[static_cast<std::size_t>(2 * p + e)];
        m += weight * b.value;
        // v = ±g: (w d1)·v = (±(w d1))·g and (w d2 v_i) v_j = (w d2 g_i) g_j exactly.
        q += ((e == 0 ? 1.0 : -1.0) * (weight * b.d1)) * g;
        const PatternRow wg = (weight * b.d2) * g;
        for (int j = 0; j < 6; ++j) Q.col(j) += wg * g(j);
      }
    }
    *merit = m;
    for (int j = 0; j < 6; ++j) {
      const auto uj = static_cast<std::size_t>(j);
      lq->q(kPattern[uj]) = q(j);
      for (int i = 0; i < 6; ++i) lq->Q(kPattern[static_cast<std::size_t>(i)], kPattern[uj]) = Q(i, j);
    }
  }

  Eigen::Matrix<double, 12, 1> StateWeights() const {
    Eigen::Matrix<double, 12, 1> q;
    const PayloadWeights& w = m_->weights;
    q << w.q_pos, w.q_vel, w.q_theta, w.q_momentum;
    return q;
  }

  double StageCost(int k, const State& x, const Input& u) const {
    const PayloadNodeContext<R>& c = c_[k];
    const auto qw = StateWeights();
    double cost = 0.5 * (qw.array() * (x - c.x_ref).array().square()).sum() +
                  0.5 * m_->weights.r_wrench * (u - c.u_ref).squaredNorm();
    if (c.al_active) cost += 0.5 * m_->rho * (u - c.al_target).squaredNorm();
    return m_->dt * cost;
  }
  double BarrierSum(int k, const State& x) const {
    ValueSink s;
    s.weight = m_->dt;
    Barriers(c_[k], x, s);
    return s.merit;
  }

  double LinearizeStage(int k, const State& x_k, const Input& u_k, const State& x_k1, Lq* lq, double* defect) const {
    const PayloadNodeContext<R>& c = c_[k];
    const double dt = m_->dt;
    *defect = LinearizePayloadStep<R>(m_->payload, dt, x_k, u_k, x_k1, lq, &lq->V);
    const auto qw = StateWeights();
    lq->Q.setZero();
    lq->Q.diagonal() = dt * qw;
    lq->q = dt * qw.cwiseProduct(x_k - c.x_ref);
    double rw = m_->weights.r_wrench;
    lq->r = dt * rw * (u_k - c.u_ref);
    if (c.al_active) {
      rw += m_->rho;
      lq->r += dt * m_->rho * (u_k - c.al_target);
    }
    // S = 0 and R = c·I: S and R's off-diagonal stay the zeros LqStage starts with (≈ 7 kB
    // per stage at R = 4 that re-zeroing streamed through the cache on every linearization).
    lq->R.diagonal().setConstant(dt * rw);
    QuadSink sink{lq, dt};
    OwnBarriers(c, x_k, sink);
    double merit = sink.merit;
    if (m_->constraints.inter_system) {
      const ZyxTrig trig = CalcZyxTrig(x_k.template segment<3>(6));
      RotationZyx rot;
      CalcRotationZyx(trig, &rot);
      InterSystemTerms t;
      CalcInterSystemTerms<true>(c, x_k, rot, &t);
      AccumulateInterSystemQuad(t, dt, &merit, lq);
    }
    return StageCost(k, x_k, u_k) + merit;
  }
  double LinearizeTerminal(const State& x_n, Lq* lq) const {
    const auto qw = StateWeights();
    const State dx = x_n - c_[n_].x_ref;
    lq->Q.setZero();
    lq->Q.diagonal() = qw;
    lq->q = qw.cwiseProduct(dx);
    return 0.5 * (qw.array() * dx.array().square()).sum();
  }
  double EvalStage(int k, const State& x_k, const Input& u_k, const State& x_k1, double* defect) const {
    *defect = (x_k1 - x_k - m_->dt * PayloadFlow<R>(m_->payload, x_k1, u_k)).template lpNorm<1>();
    return StageCost(k, x_k, u_k) + BarrierSum(k, x_k);
  }
  double EvalTerminal(const State& x_n) const {
    const auto qw = StateWeights();
    return 0.5 * (qw.array() * (x_n - c_[n_].x_ref).array().square()).sum();
  }
  void ApplyStep(int, const State&, const Eigen::Matrix<double, kNu, 1>& du, double alpha, Input* u) const {
    *u += alpha * du;
  }
  const State& InitialState() const { return *x_init_; }
  const PayloadNodeContext<R>& context(int k) const { return c_[k]; }
  const PayloadOcpModel& model() const { return *m_; }
  int nodes() const { return n_; }

 private:
  const PayloadOcpModel* m_;
  const PayloadNodeContext<R>* c_;
  int n_;
  const State* x_init_;
};

}  // namespace aclm::planning
