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

// Backward sweep over stages[0..n) and terminal (Q_N, q_N) in stages[n]; `reg` is added to
// the input Hessian's diagonal exactly as in RiccatiBackward. Products through small_blas.h.
template <int Nx, int Nu>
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
    w.at = s.A.transpose();
    blas::GemmNN(next.P, cur.Z, w.pz);
    cur.P = s.Q;
    blas::GemmNN<false, true>(w.at, w.pz, cur.P);
    blas::Symmetrize(&cur.P);
    w.g = next.p;
    blas::GemmNN<false, true>(next.P, cur.z, w.g);
    cur.p = s.q;
    blas::GemmNN<false, true>(w.at, w.g, cur.p);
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
