#pragma once
// Fixed-size Riccati recursion for the linear-quadratic subproblem of one SQP iteration
// (multiple shooting, DESIGN.md "Core math"):
//   min Σ_k ½[δx;δu]ᵀ[Q Sᵀ; S R][δx;δu] + qᵀδx + rᵀδu + ½δx_NᵀQ_Nδx_N + q_Nᵀδx_N
//   s.t. δx_{k+1} = A δx_k + B δu_k + b_k,  δx_0 given.
// Backward sweep in the square-root-free "Y" form: H = R + BᵀPB = LLᵀ, Y = L⁻¹(S + BᵀPA),
// y = L⁻¹(r + Bᵀ(p + Pb)), P ← Q + AᵀPA − YᵀY, p ← q + Aᵀ(p + Pb) − Yᵀy; forward
// δu = −L⁻ᵀ(Y δx + y). Compared with forming K = −H⁻¹G and GᵀK this saves one nu×nu×nx
// solve and one nx×nu×nx product per stage.
// Stages carry a number of active inputs nu ≤ Nu (inputs eliminated by the contact mode):
// inactive columns must have B = 0, S = 0, r = 0 and R = I, so they stay exactly zero.
// Storage is the caller's (a workspace created at start-up); nothing here allocates.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <cstdint>

namespace aclm::planning {

enum class [[nodiscard]] RiccatiStatus : std::int32_t {
  kOk = 0,
  kNotPositiveDefinite = 1,  // H lost positive definiteness (even after regularization)
  kNan = 2,
};

// Every field starts at zero (at start-up, where the workspace is created), so that a
// problem whose stages have a fixed zero pattern (the payload's A, B, S and R) writes only
// the entries that can be nonzero on each linearization instead of re-zeroing the blocks.
template <int Nx, int Nu>
struct LqStage {
  Eigen::Matrix<double, Nx, Nx> A = Eigen::Matrix<double, Nx, Nx>::Zero();  // (nx, nx)
  Eigen::Matrix<double, Nx, Nu> B = Eigen::Matrix<double, Nx, Nu>::Zero();  // (nx, nu)
  Eigen::Matrix<double, Nx, 1> b = Eigen::Matrix<double, Nx, 1>::Zero();    // (nx) affine term
  Eigen::Matrix<double, Nx, Nx> Q = Eigen::Matrix<double, Nx, Nx>::Zero();  // (nx, nx) symmetric
  Eigen::Matrix<double, Nu, Nx> S = Eigen::Matrix<double, Nu, Nx>::Zero();  // (nu, nx)
  Eigen::Matrix<double, Nu, Nu> R = Eigen::Matrix<double, Nu, Nu>::Zero();  // (nu, nu) symmetric
  Eigen::Matrix<double, Nx, 1> q = Eigen::Matrix<double, Nx, 1>::Zero();    // (nx)
  Eigen::Matrix<double, Nu, 1> r = Eigen::Matrix<double, Nu, 1>::Zero();    // (nu)
  int nu = Nu;                                                              // active inputs (for flop counts; padding is inert)
};

template <int Nx, int Nu>
struct RiccatiStage {
  Eigen::Matrix<double, Nx, Nx> P;   // (nx, nx) cost-to-go Hessian
  Eigen::Matrix<double, Nx, 1> p;    // (nx) cost-to-go gradient
  Eigen::Matrix<double, Nu, Nu> L;   // (nu, nu) Cholesky factor of H (lower)
  Eigen::Matrix<double, Nu, Nx> Y;   // (nu, nx) L⁻¹ G
  Eigen::Matrix<double, Nu, 1> y;    // (nu) L⁻¹ h
  // Scratch (kept here so that nothing large lives on the stack).
  Eigen::Matrix<double, Nx, Nu> PB;  // (nx, nu)
  Eigen::Matrix<double, Nx, Nx> PA;  // (nx, nx)
};

// Flops of one backward sweep stage for the dense algorithm above at effective sizes
// (nx, nu): PB 2nx²nu, PA 2nx³, BᵀPB 2nu²nx, BᵀPA 2nu nx², AᵀPA 2nx³, Cholesky nu³/3,
// two triangular solves nu²nx + nu², YᵀY 2nx²nu (documented in docs/planning.md).
inline double RiccatiStageFlops(int nx, int nu) {
  const double x = nx, u = nu;
  return 2 * x * x * u + 2 * x * x * x + 2 * u * u * x + 2 * u * x * x + 2 * x * x * x + u * u * u / 3.0 +
         u * u * x + u * u + 2 * x * x * u;
}

// Backward sweep over stages[0..n) and terminal (Q_N, q_N) in stages[n].
template <int Nx, int Nu>
RiccatiStatus RiccatiBackward(LqStage<Nx, Nu>* stages, RiccatiStage<Nx, Nu>* rs, int n, double reg) {
  rs[n].P = stages[n].Q;
  rs[n].p = stages[n].q;
  Eigen::Matrix<double, Nx, 1> g;
  Eigen::Matrix<double, Nu, Nu> H;
  for (int k = n - 1; k >= 0; --k) {
    const LqStage<Nx, Nu>& s = stages[k];
    const RiccatiStage<Nx, Nu>& nx1 = rs[k + 1];
    RiccatiStage<Nx, Nu>& cur = rs[k];
    g = nx1.p;
    g.noalias() += nx1.P * s.b;
    cur.PB.noalias() = nx1.P * s.B;
    cur.PA.noalias() = nx1.P * s.A;
    H = s.R;
    H.noalias() += s.B.transpose() * cur.PB;
    H.diagonal().array() += reg;
    cur.Y = s.S;
    cur.Y.noalias() += cur.PB.transpose() * s.A;
    cur.y = s.r;
    cur.y.noalias() += s.B.transpose() * g;
    Eigen::LLT<Eigen::Ref<Eigen::Matrix<double, Nu, Nu>>> llt(H);
    if (llt.info() != Eigen::Success) return RiccatiStatus::kNotPositiveDefinite;
    cur.L = H;  // lower triangle holds the factor
    cur.L.template triangularView<Eigen::StrictlyUpper>().setZero();
    cur.L.template triangularView<Eigen::Lower>().solveInPlace(cur.Y);
    cur.L.template triangularView<Eigen::Lower>().solveInPlace(cur.y);
    cur.P = s.Q;
    cur.P.noalias() += s.A.transpose() * cur.PA;
    cur.P.noalias() -= cur.Y.transpose() * cur.Y;
    cur.P = 0.5 * (cur.P + cur.P.transpose()).eval();
    cur.p = s.q;
    cur.p.noalias() += s.A.transpose() * g;
    cur.p.noalias() -= cur.Y.transpose() * cur.y;
  }
  if (!std::isfinite(rs[0].P(0, 0)) || !std::isfinite(rs[0].p.sum())) return RiccatiStatus::kNan;
  return RiccatiStatus::kOk;
}

// Forward pass from δx_0: fills dx[0..n] and du[0..n).
template <int Nx, int Nu>
RiccatiStatus RiccatiForward(const LqStage<Nx, Nu>* stages, const RiccatiStage<Nx, Nu>* rs, int n,
                             const Eigen::Matrix<double, Nx, 1>& dx0, Eigen::Matrix<double, Nx, 1>* dx,
                             Eigen::Matrix<double, Nu, 1>* du) {
  dx[0] = dx0;
  Eigen::Matrix<double, Nu, 1> v;
  for (int k = 0; k < n; ++k) {
    v = rs[k].y;
    v.noalias() += rs[k].Y * dx[k];
    rs[k].L.transpose().template triangularView<Eigen::Upper>().solveInPlace(v);
    du[k] = -v;
    dx[k + 1] = stages[k].b;
    dx[k + 1].noalias() += stages[k].A * dx[k];
    dx[k + 1].noalias() += stages[k].B * du[k];
  }
  if (!std::isfinite(dx[n].sum())) return RiccatiStatus::kNan;
  return RiccatiStatus::kOk;
}

}  // namespace aclm::planning
