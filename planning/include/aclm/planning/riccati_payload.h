#pragma once
// Riccati recursion for stages whose input Hessian is a multiple of the identity and whose
// cross term vanishes (S = 0, R = c·I): the payload subproblem, whose 6R wrench copies are
// only weighted (regularization + AL term, both c·I) and whose barriers are all on the state.
// Same LQ problem and solution as RiccatiBackward/RiccatiForward (riccati.h); the 6R-sized
// algebra is replaced by Nx-sized algebra with the push-through identity
//   P − PB(cI + BᵀPB)⁻¹BᵀP = P(I + WP)⁻¹,  W = BBᵀ/c  (Nx×Nx, Nx = 12 ≪ 6R),
// so the only work that grows with the team size is W (one Nx×Nu×Nx product) and two
// Nx×Nu matrix-vector products in the forward pass. Derivation from the stage's KKT system
//   c·u + r + Bᵀλ = 0,  λ = P' x⁺ + p',  x⁺ = A x + B u + b
// ⇒ (I + WP') x⁺ = A x + b̃ − W p'  with b̃ = b − B r/c, and the envelope theorem gives
//   P = Q + Aᵀ P' Z,  p = q + Aᵀ(P' z + p'),  Z = (I + WP')⁻¹A,  z = (I + WP')⁻¹(b̃ − W p').
// I + WP' has every eigenvalue ≥ 1 (WP' is similar to the PSD W^½ P' W^½), so its LU with
// partial pivoting is well conditioned. Forward: x⁺ = Z x + z, λ = P' x⁺ + p',
// u = −(r + Bᵀλ)/c, and x⁺ is recomputed as A x + B u + b (the linearized dynamics hold to
// rounding, as in RiccatiForward). Nothing here allocates; storage is the caller's.

#include <Eigen/Core>
#include <cmath>

#include "aclm/base/check.h"
#include "aclm/planning/riccati.h"
#include "aclm/planning/small_blas.h"

namespace aclm::planning {

template <int Nx, int Nu>
struct PayloadRiccatiStage {
  Eigen::Matrix<double, Nx, Nx> P;  // (nx, nx) cost-to-go Hessian at this node
  Eigen::Matrix<double, Nx, 1> p;   // (nx) cost-to-go gradient
  Eigen::Matrix<double, Nx, Nx> Z;  // (nx, nx) (I + W P_{k+1})⁻¹ A: closed-loop state map
  Eigen::Matrix<double, Nx, 1> z;   // (nx) (I + W P_{k+1})⁻¹ (b − B r/c − W p_{k+1})
  double c = 1.0;                   // input Hessian R(0,0) + regularization
};

// Scratch of one backward sweep (caller's stack, ≈ 6 kB at nx = 12).
template <int Nx, int Nu>
struct PayloadRiccatiScratch {
  Eigen::Matrix<double, Nx, Nx> W;        // (nx, nx) B Bᵀ / c
  Eigen::Matrix<double, Nx, Nx> M;        // (nx, nx) I + W P_{k+1}, then its LU factors
  Eigen::Matrix<double, Nx, Nx> at;       // (nx, nx) Aᵀ
  Eigen::Matrix<double, 6, 6> at6;        // (6, 6) Aᵀ's attitude block (kPayloadTransition)
  Eigen::Matrix<double, Nx, Nx> pz;       // (nx, nx) P_{k+1} Z
  Eigen::Matrix<double, Nx, Nx + 1> rhs;  // (nx, nx + 1) [A | b̃ − W p'], then [Z | z]
  Eigen::Matrix<double, Nu, 1> rc;        // (nu) r / c
  Eigen::Matrix<double, Nx, 1> g;         // (nx)
  Eigen::Matrix<int, Nx, 1> piv;          // (nx) LU row swaps
};

// Flops of one backward stage (counted as the products are formed): W nx(nx + 1)nu (its
// lower triangle), WP 2nx³, LU 2nx³/3, the solve for nx + 1 right-hand sides 2nx²(nx + 1), P'Z
// 2nx³, Aᵀ(P'Z) 2nx³, vectors (Br, Wp', P'z, Aᵀ(·)) 2nx·nu + 6nx² (documented in
// docs/planning.md).
inline double PayloadRiccatiStageFlops(int nx, int nu) {
  const double x = nx, u = nu;
  return x * (x + 1) * u + 2 * x * x * x + 2 * x * x * x / 3.0 + 2 * x * x * (x + 1) + 4 * x * x * x + 2 * x * u +
         6 * x * x;
}

// True when stage s has the structure this recursion requires (S = 0, R = R(0,0)·I over the
// stage's nu inputs). Checked in debug builds and by the tests.
template <int Nx, int Nu>
bool HasScaledIdentityInputHessian(const LqStage<Nx, Nu>& s) {
  const double c = s.R(0, 0);
  for (int j = 0; j < Nu; ++j)
    for (int i = 0; i < Nu; ++i)
      if (s.R(i, j) != (i == j ? c : 0.0)) return false;
  return s.S.isZero(0.0);
}

// True when A has the payload's transition pattern (payload_ocp.h, LinearizePayloadStep):
//   A = [D₁ T 0; 0 D₂ 0; 0 0 A_θl]  (blocks of 3, 3 and 6 rows; D₁, D₂, T diagonal),
// i.e. r⁺ depends on r and ṙ, ṙ⁺ on ṙ, the attitude and momentum rows only on themselves.
// Checked in debug builds and by the tests.
template <int Nx, int Nu>
bool HasPayloadTransitionPattern(const LqStage<Nx, Nu>& s) {
  static_assert(Nx == 12);
  for (int j = 0; j < 12; ++j)
    for (int i = 0; i < 12; ++i) {
      const bool may = (i < 6 && j < 6) ? (i == j || (i < 3 && j == i + 3)) : (i >= 6 && j >= 6);
      if (!may && s.A(i, j) != 0.0) return false;
    }
  return true;
}

namespace detail {

// y ← y + Aᵀx for Ncols columns x (12×Ncols, leading dimension 12) and A of the payload's
// transition pattern, through A's nonzero entries only: each y(i, j) receives the same
// multiply-adds, in the same order (k increasing), as the dense chain Σ_k A(k, i) x(k, j)
// minus its terms with A(k, i) = 0, which add ±0 (exact but for the sign of a zero sum).
// `at` holds Aᵀ's lower-right 6×6 block (the transpose of A_θl), column-major.
template <int Ncols>
inline void AddPayloadTransitionTransposedTimes(const Eigen::Matrix<double, 12, 12>& a,
                                                const Eigen::Matrix<double, 6, 6>& at, const double* x, double* y) {
  for (int j = 0; j < Ncols; ++j) {
    const double* xj = x + 12 * j;
    double* yj = y + 12 * j;
    for (int i = 0; i < 3; ++i) yj[i] = blas::MulAdd(a(i, i), xj[i], yj[i]);
    for (int i = 3; i < 6; ++i) yj[i] = blas::MulAdd(a(i, i), xj[i], blas::MulAdd(a(i - 3, i), xj[i - 3], yj[i]));
  }
  blas::Gemm<6, Ncols, 6, false, false, true>(at.data(), 6, x + 6, 12, y + 6, 12);
}

}  // namespace detail

// Backward sweep over stages[0..n) and terminal (Q_N, q_N) in stages[n]; `reg` is added to
// the input Hessian's diagonal exactly as in RiccatiBackward. Products through small_blas.h.
// kPayloadTransition: every stage's A has the payload's transition pattern
// (HasPayloadTransitionPattern), and Aᵀ(P'Z), Aᵀ(P'z + p') run over its nonzero blocks only
// (≈ 1/3 of the dense product's flops; the same result, see AddPayloadTransitionTransposedTimes).
template <int Nx, int Nu, bool kPayloadTransition = false>
RiccatiStatus RiccatiBackwardPayload(const LqStage<Nx, Nu>* stages, PayloadRiccatiStage<Nx, Nu>* rs, int n,
                                     double reg) {
  rs[n].P = stages[n].Q;
  rs[n].p = stages[n].q;
  PayloadRiccatiScratch<Nx, Nu> w;
  for (int k = n - 1; k >= 0; --k) {
    const LqStage<Nx, Nu>& s = stages[k];
    const PayloadRiccatiStage<Nx, Nu>& next = rs[k + 1];
    PayloadRiccatiStage<Nx, Nu>& cur = rs[k];
    ACLM_ASSERT(HasScaledIdentityInputHessian(s));
    cur.c = s.R(0, 0) + reg;
    if (!(cur.c > 0.0)) return RiccatiStatus::kNotPositiveDefinite;
    const double inv_c = 1.0 / cur.c;
    // W = BBᵀ/c is symmetric: the lower triangle is formed (each element the same
    // multiply-add chain over the inputs as in the full product) and mirrored, which is
    // exact (a·b = b·a, also fused), so W is bit for bit the full product's.
    blas::GemmLower<Nx, Nu, true, false, false>(s.B.data(), Nx, s.B.data(), Nx, w.W.data(), Nx);
    for (int j = 1; j < Nx; ++j)
      for (int i = 0; i < j; ++i) w.W(i, j) = w.W(j, i);
    w.W *= inv_c;
    w.M.setIdentity();
    blas::GemmNN<false, true>(w.W, next.P, w.M);
    // rhs = [A | b − B r/c − W p'].
    w.rhs.template leftCols<Nx>() = s.A;
    w.g = s.b;
    w.rc = inv_c * s.r;
    blas::GemmNN<true, true>(s.B, w.rc, w.g);
    blas::GemmNN<true, true>(w.W, next.p, w.g);
    w.rhs.col(Nx) = w.g;
    if (!blas::LuFactor(&w.M, &w.piv)) return RiccatiStatus::kNan;
    blas::LuSolve(w.M, w.piv, &w.rhs);
    cur.Z = w.rhs.template leftCols<Nx>();
    cur.z = w.rhs.col(Nx);
    // P = Q + Aᵀ P' Z, p = q + Aᵀ(P' z + p').
    blas::GemmNN(next.P, cur.Z, w.pz);
    cur.P = s.Q;
    w.g = next.p;
    blas::GemmNN<false, true>(next.P, cur.z, w.g);
    cur.p = s.q;
    if constexpr (kPayloadTransition) {
      static_assert(Nx == 12);
      ACLM_ASSERT(HasPayloadTransitionPattern(s));
      w.at6 = s.A.template bottomRightCorner<6, 6>().transpose();
      detail::AddPayloadTransitionTransposedTimes<Nx>(s.A, w.at6, w.pz.data(), cur.P.data());
      detail::AddPayloadTransitionTransposedTimes<1>(s.A, w.at6, w.g.data(), cur.p.data());
    } else {
      w.at = s.A.transpose();
      blas::GemmNN<false, true>(w.at, w.pz, cur.P);
      blas::GemmNN<false, true>(w.at, w.g, cur.p);
    }
    blas::Symmetrize(&cur.P);
  }
  if (!std::isfinite(rs[0].P(0, 0)) || !std::isfinite(rs[0].p.sum())) return RiccatiStatus::kNan;
  return RiccatiStatus::kOk;
}

// Forward pass from δx_0: fills dx[0..n] and du[0..n).
template <int Nx, int Nu>
RiccatiStatus RiccatiForwardPayload(const LqStage<Nx, Nu>* stages, const PayloadRiccatiStage<Nx, Nu>* rs, int n,
                                    const Eigen::Matrix<double, Nx, 1>& dx0, Eigen::Matrix<double, Nx, 1>* dx,
                                    Eigen::Matrix<double, Nu, 1>* du) {
  dx[0] = dx0;
  Eigen::Matrix<double, Nx, 1> x1, lambda;
  for (int k = 0; k < n; ++k) {
    const LqStage<Nx, Nu>& s = stages[k];
    x1 = rs[k].z;
    blas::GemmNN<false, true>(rs[k].Z, dx[k], x1);
    lambda = rs[k + 1].p;
    blas::GemmNN<false, true>(rs[k + 1].P, x1, lambda);
    du[k] = s.r;
    du[k].noalias() += s.B.transpose() * lambda;
    du[k] *= -1.0 / rs[k].c;
    dx[k + 1] = s.b;
    blas::GemmNN<false, true>(s.A, dx[k], dx[k + 1]);
    blas::GemmNN<false, true>(s.B, du[k], dx[k + 1]);
  }
  if (!std::isfinite(dx[n].sum())) return RiccatiStatus::kNan;
  return RiccatiStatus::kOk;
}

}  // namespace aclm::planning
