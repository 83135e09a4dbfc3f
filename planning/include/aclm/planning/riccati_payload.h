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


// ---------------------------------------------------------------------------------------------
// The factored sweep (the solver's kernel for PayloadProblem). The payload's B has rank ≤ 6
// whatever the team size: B = E·G with E = [dt·dtm·I 0; dtm·I 0; 0 W_l] (12×6, dtm = dt/m0,
// W_l the momentum columns of the attitude block's inverse) and G = [F; Y_l] (6×6R, F sums
// the handle forces, Y_l = dt[[o₁]× I … [o_R]× I] the lever arms). So BBᵀ = V̂V̂ᵀ with
// V̂ = E·L_G (12×6), L_G the Cholesky factor of GGᵀ, formed by the linearization in O(R)
// (payload_ocp.h, CalcPayloadInputFactor). With V = V̂/√c the push-through system
// (I + VVᵀP')x⁺ = A x + b̃ − VVᵀp' is the Riccati stage of six virtual inputs v = −Vᵀλ with
// unit weight: H = I + VᵀP'V = LLᵀ (6×6, every eigenvalue ≥ 1), Y = L⁻¹VᵀP'A,
// y = L⁻¹Vᵀg with g = p' + P'b̃, P = Q + AᵀP'A − YᵀY, p = q + Aᵀg − Yᵀy (the Y form of
// riccati.h), so no 12×12 LU, no 12×6R product and nothing per stage grows with R but b̃'s
// B·r. Forward: v = −L⁻ᵀ(Y δx + y), x⁺ = A δx + b̃ + V v, λ = P'x⁺ + p', δu = −(r + Bᵀλ)/c,
// and δx⁺ recomputed as A δx + B δu + b as in RiccatiForwardPayload. The same LQ solution as
// RiccatiBackwardPayload to rounding (tests/planning/sqp_test.cc).

// A payload stage with the factor of BBᵀ (PayloadProblem's Lq).
template <int Nx, int Nu>
struct PayloadLqStage : LqStage<Nx, Nu> {
  // (nx, 6) V̂ with V̂V̂ᵀ = BBᵀ, of the pattern V̂(a, a) = V̂(0, 0), V̂(3 + a, a) = V̂(3, 0) for
  // a < 3, rows 6..11 dense, all else 0 (HasPayloadInputFactorPattern).
  Eigen::Matrix<double, Nx, 6> V = Eigen::Matrix<double, Nx, 6>::Zero();
};

template <int Nx, int Nu>
bool HasPayloadInputFactorPattern(const PayloadLqStage<Nx, Nu>& s) {
  static_assert(Nx == 12);
  for (int j = 0; j < 6; ++j)
    for (int i = 0; i < 6; ++i) {
      const double expect = (j < 3 && i == j) ? s.V(0, 0) : (j < 3 && i == j + 3) ? s.V(3, 0) : 0.0;
      if (s.V(i, j) != expect) return false;
    }
  return true;
}

template <int Nx, int Nu>
struct PayloadFactorStage {
  Eigen::Matrix<double, Nx, Nx> P;  // (nx, nx) cost-to-go Hessian at this node
  Eigen::Matrix<double, Nx, 1> p;   // (nx) cost-to-go gradient
  Eigen::Matrix<double, 6, 6> L;    // (6, 6) Cholesky factor of I + VᵀP_{k+1}V (lower)
  Eigen::Matrix<double, 6, Nx> Y;   // (6, nx) L⁻¹VᵀP_{k+1}A
  Eigen::Matrix<double, 6, 1> y;    // (6) L⁻¹Vᵀ(p_{k+1} + P_{k+1} b̃)
  Eigen::Matrix<double, Nx, 1> bt;  // (nx) b̃ = b − B r/c
  double c = 1.0;                   // input Hessian R(0,0) + regularization
  double s = 1.0;                   // 1/√c (V = s·V̂)
};

// Flops of one factored backward stage (nx = 12) as computed, the pattern's zeros skipped:
// V = sV̂ 38, U = P'V 864 + 144, H's lower triangle 504, Cholesky 72, b̃ = b − B r/c
// 2·12·nu + nu, g 288, P'A 972, Aᵀ(P'A) 1080, AᵀU 540, Aᵀg 90, Vᵀg 144, Yᵀ = AᵀU L⁻ᵀ 432,
// y 36, YᵀY's lower triangle 936, Yᵀy 144 (documented in docs/planning.md): 6284 + 25·nu,
// of which only b̃ grows with the team size.
inline double PayloadFactorStageFlops(int nu) { return 6284.0 + 25.0 * nu; }

// Backward sweep over stages[0..n) (each with the payload's transition pattern and input
// factor) and terminal (Q_N, q_N) in stages[n]; `reg` is added to R(0,0) as in
// RiccatiBackwardPayload. Allocation-free; scratch on the stack (≈ 2 kB).
template <int Nx, int Nu>
RiccatiStatus RiccatiBackwardPayloadFactored(const PayloadLqStage<Nx, Nu>* stages, PayloadFactorStage<Nx, Nu>* rs,
                                             int n, double reg) {
  static_assert(Nx == 12);
  rs[n].P = stages[n].Q;
  rs[n].p = stages[n].q;
  Eigen::Matrix<double, Nx, 6> v, u, xt;  // (nx, 6) V, P'V, AᵀP'V then Yᵀ
  Eigen::Matrix<double, 6, Nx> vt;        // (6, nx) Vᵀ
  Eigen::Matrix<double, 6, 6> at6;        // (6, 6) Aᵀ's attitude block
  Eigen::Matrix<double, Nx, Nx> t;        // (nx, nx) P'A
  Eigen::Matrix<double, Nx, 1> g;         // (nx) p' + P'b̃
  Eigen::Matrix<double, Nu, 1> rc;        // (nu) r/c
  Eigen::Matrix<double, 6, 1> vg;         // (6) Vᵀg
  v.setZero();
  for (int k = n - 1; k >= 0; --k) {
    const PayloadLqStage<Nx, Nu>& st = stages[k];
    const PayloadFactorStage<Nx, Nu>& next = rs[k + 1];
    PayloadFactorStage<Nx, Nu>& cur = rs[k];
    ACLM_ASSERT((HasScaledIdentityInputHessian<Nx, Nu>(st)));
    ACLM_ASSERT((HasPayloadTransitionPattern<Nx, Nu>(st)));
    ACLM_ASSERT(HasPayloadInputFactorPattern(st));
    cur.c = st.R(0, 0) + reg;
    if (!(cur.c > 0.0)) return RiccatiStatus::kNotPositiveDefinite;
    const double inv_c = 1.0 / cur.c;
    cur.s = std::sqrt(inv_c);
    const double* pp = next.P.data();
    // V = sV̂ on its pattern, and Vᵀ.
    const double va = cur.s * st.V(0, 0), vb = cur.s * st.V(3, 0);
    for (int a = 0; a < 3; ++a) {
      v(a, a) = va;
      v(3 + a, a) = vb;
    }
    v.template bottomRows<6>() = cur.s * st.V.template bottomRows<6>();
    vt = v.transpose();
    // U = P'V: P's columns 6..11 times V's dense rows, then the two diagonal entries of
    // V's columns 0..2.
    blas::Gemm<Nx, 6, 6, false, false, false>(pp + 6 * Nx, Nx, v.data() + 6, Nx, u.data(), Nx);
    for (int a = 0; a < 3; ++a) {
      double* ua = u.data() + a * Nx;
      for (int i = 0; i < Nx; ++i) ua[i] = blas::MulAdd(va, pp[i + a * Nx], blas::MulAdd(vb, pp[i + (3 + a) * Nx], ua[i]));
    }
    // H = I + VᵀU (lower), factored in cur.L; the work that does not need L runs in the
    // gaps of the pivots' sqrt/divide chain.
    cur.L.setIdentity();
    blas::GemmLower<6, Nx, false, false, true>(vt.data(), 6, u.data(), Nx, cur.L.data(), 6);
    at6 = st.A.template bottomRightCorner<6, 6>().transpose();
    const auto between = [&](int step) {
      if (step == 0) {
        // b̃ = b − B r/c, g = p' + P'b̃.
        rc = inv_c * st.r;
        cur.bt = st.b;
        blas::GemmNN<true, true>(st.B, rc, cur.bt);
        g = next.p;
        blas::GemmNN<false, true>(next.P, cur.bt, g);
      } else if (step == 1) {
        // P'A over A's pattern: columns 0..2 D₁, 3..5 T and D₂, 6..11 A_θl.
        for (int j = 0; j < 3; ++j)
          for (int i = 0; i < Nx; ++i) t(i, j) = st.A(j, j) * next.P(i, j);
        for (int j = 3; j < 6; ++j)
          for (int i = 0; i < Nx; ++i)
            t(i, j) = blas::MulAdd(st.A(j, j), next.P(i, j), st.A(j - 3, j) * next.P(i, j - 3));
        blas::Gemm<Nx, 6, 6, false, false, false>(pp + 6 * Nx, Nx, st.A.data() + 6 + 6 * Nx, Nx, t.data() + 6 * Nx,
                                                   Nx);
      } else if (step == 2) {
        cur.P = st.Q;
        detail::AddPayloadTransitionTransposedTimes<Nx>(st.A, at6, t.data(), cur.P.data());
      } else if (step == 3) {
        xt.setZero();
        detail::AddPayloadTransitionTransposedTimes<6>(st.A, at6, u.data(), xt.data());
        cur.p = st.q;
        detail::AddPayloadTransitionTransposedTimes<1>(st.A, at6, g.data(), cur.p.data());
        blas::Gemm<6, 1, Nx, false, false, false>(vt.data(), 6, g.data(), Nx, vg.data(), 6);
      }
    };
    if (!blas::CholeskyLower(&cur.L, between)) return RiccatiStatus::kNotPositiveDefinite;
    // Yᵀ = AᵀU L⁻ᵀ, y = L⁻¹Vᵀg; P −= YᵀY (lower, mirrored), p −= Yᵀy.
    blas::SolveRightLowerTransposed<Nx, 6>(cur.L, &xt);
    cur.y = vg;
    blas::SolveLower<6>(cur.L, &cur.y);
    blas::GemmLower<Nx, 6, true, true, true>(xt.data(), Nx, xt.data(), Nx, cur.P.data(), Nx);
    blas::MirrorLower(&cur.P);
    blas::Gemm<Nx, 1, 6, false, true, true>(xt.data(), Nx, cur.y.data(), 6, cur.p.data(), Nx);
    blas::Transpose<Nx, 6>(xt.data(), Nx, cur.Y.data(), 6);
  }
  if (!std::isfinite(rs[0].P(0, 0)) || !std::isfinite(rs[0].p.sum())) return RiccatiStatus::kNan;
  return RiccatiStatus::kOk;
}

// Forward pass of the factored sweep from δx_0: fills dx[0..n] and du[0..n).
template <int Nx, int Nu>
RiccatiStatus RiccatiForwardPayloadFactored(const PayloadLqStage<Nx, Nu>* stages, const PayloadFactorStage<Nx, Nu>* rs,
                                            int n, const Eigen::Matrix<double, Nx, 1>& dx0,
                                            Eigen::Matrix<double, Nx, 1>* dx, Eigen::Matrix<double, Nu, 1>* du) {
  dx[0] = dx0;
  Eigen::Matrix<double, Nx, 1> ax, x1, lambda;
  Eigen::Matrix<double, 6, 1> w;
  for (int k = 0; k < n; ++k) {
    const PayloadLqStage<Nx, Nu>& s = stages[k];
    const PayloadFactorStage<Nx, Nu>& r = rs[k];
    // v = −L⁻ᵀ(Y δx + y), scaled by s: V v = V̂ (s v).
    w = r.y;
    blas::Gemm<6, 1, Nx, false, false, true>(r.Y.data(), 6, dx[k].data(), Nx, w.data(), 6);
    for (int i = 5; i >= 0; --i) {
      double acc = -w(i);
      for (int j = i + 1; j < 6; ++j) acc = blas::MulAdd(-r.L(j, i), w(j), acc);
      w(i) = acc / r.L(i, i);
    }
    w *= r.s;
    ax.setZero();
    blas::GemmNN<false, true>(s.A, dx[k], ax);
    x1 = r.bt + ax;
    blas::GemmNN<false, true>(s.V, w, x1);
    lambda = rs[k + 1].p;
    blas::GemmNN<false, true>(rs[k + 1].P, x1, lambda);
    du[k] = s.r;
    du[k].noalias() += s.B.transpose() * lambda;
    du[k] *= -1.0 / r.c;
    dx[k + 1] = s.b + ax;
    blas::GemmNN<false, true>(s.B, du[k], dx[k + 1]);
  }
  if (!std::isfinite(dx[n].sum())) return RiccatiStatus::kNan;
  return RiccatiStatus::kOk;
}

}  // namespace aclm::planning
