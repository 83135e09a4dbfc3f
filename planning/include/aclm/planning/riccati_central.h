#pragma once
// Riccati backward sweep specialised to the centralized baseline's stacked team
// (centralized.h): the same algorithm and results as RiccatiBackward (riccati.h), with every
// product that touches A or B restricted to their nonzero blocks — what a careful
// implementer of a centralized solver exploits (issue 14 part 2; docs/centralized-baseline.md
// "Like for like"). P stays dense: after one stage the cost-to-go couples every robot.
//
// Stacked state X = [x0 (12); x_1 (24); …; x_R (24)], robot i's rows at O_i = 12 + 24i.
// Inputs: robot i's free inputs in the fixed slot [18i, 18i + 18), its handle wrench
// (f_h, τ_h) first (slot columns 0..5), then its feet (6..17); unused slot columns are
// inert padding (B = 0, S = 0, r = 0, R = I). The stage has, and nothing else:
//  A[0:12, 0:12]          = A0, the payload's own step (robots do not move the payload state);
//  A[O_i:O_i+12, 0:12]    = C_i = G_i A0 (the handle lever arm; the feet rows do not see x0);
//  A[O_i:O_i+24, O_i:…]   = A_i, robot i's own step with the robot pattern of
//                           riccati_robot.h (identity + dt·I in the r rows' v columns, dense
//                           rows 6..11, a diagonal on the feet rows);
//  B[0:12, handle_i]      = −B0_i (the payload's copy ū_i = −u_h,i);
//  B[O_j:O_j+12, handle_i] (every j: G_j B[0:12, handle_i], plus robot i's own rows for j = i);
//  B[O_i:O_i+12, feet_i]  = B_i's rows 0..11, and B[O_i+12:O_i+24, feet_i] the sparse swing
//                           ṗ_xy entries (dt).
// Preconditions are the caller's (Riccati.CentralStructuredSweepEqualsDense compares this
// sweep with the dense one on real stacked linearizations and checks the pattern).
//
// Per stage: P·A and P·B on those blocks (12-row payload and 24-row robot chunks through the
// fixed-size kernels of small_blas.h), Bᵀ(PA), Bᵀ(PB) and Aᵀ(PA) on the same blocks from the
// left, Eigen's LLT of the 18R × 18R H and its triangular solves, and −YᵀY on the lower
// block triangle only (P is symmetric; the upper triangle is mirrored).

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>

#include "aclm/planning/riccati.h"
#include "aclm/planning/small_blas.h"

namespace aclm::planning {

// The stacked team's layout, the one definition (CentralDims in centralized.h builds on it).
template <int R>
struct CentralRiccatiLayout {
  static constexpr int kNx = 12 + 24 * R;
  static constexpr int kNu = 18 * R;
  static constexpr int Row(int i) { return 12 + 24 * i; }  // robot i's first state row
  static constexpr int Col(int i) { return 18 * i; }       // robot i's first input column
};
template <int R>
using CentralLq = LqStage<CentralRiccatiLayout<R>::kNx, CentralRiccatiLayout<R>::kNu>;
template <int R>
using CentralRiccatiStage = RiccatiStage<CentralRiccatiLayout<R>::kNx, CentralRiccatiLayout<R>::kNu>;

// Flops of one stage of the structured sweep at nu active inputs (6 handle inputs per robot,
// the rest feet) and `sparse` nonzero entries in the feet rows of B. Counted as the products
// are formed; P·A and Aᵀ(PA) as in RobotRiccatiStageFlops per robot block.
inline double CentralRiccatiStageFlops(int robots, int nu, int sparse) {
  const double r = robots, x = 12.0 + 24.0 * robots, u = nu;
  const double feet = u - 6.0 * r;  // active feet inputs over the team
  const double robot_pattern = 2.0 * 24 * 6 + 24 + 3;  // per column (P·A) or row (Aᵀ·M) of a robot block
  const double pa = x * 12 * 12 * 2 * (1 + r) + r * x * robot_pattern;
  const double apa = pa;
  const double pb = 6 * r * x * 12 * 2 * (1 + r) + feet * x * 12 * 2 + sparse * 2 * x;
  const double bt_rows = 6 * r * 12 * 2 * (1 + r) + feet * 12 * 2 + sparse * 2;  // per column of M
  const double g = bt_rows * x;
  const double h = bt_rows * u;
  const double chol = u * u * u / 3.0;
  const double solves = u * u * x + u * u;
  const double yty = x * (x + 1) * u;  // lower block triangle (diagonal blocks whole)
  const double vecs = 4.0 * x * x + 4.0 * x * u;
  return pa + apa + pb + g + h + chol + solves + yty + vecs;
}

// Copies of the transposed blocks (the left operands of the kernels must be column-major) and
// the sparse feet entries of B, filled once per stage. ≈ 3.3k doubles at R = 4 (26 kB, on the
// solver thread's pre-faulted stack).
template <int R>
struct CentralRiccatiScratch {
  Eigen::Matrix<double, 12, 12> a0t;                                      // A0ᵀ
  std::array<Eigen::Matrix<double, 12, 12>, R> ct;                        // C_iᵀ
  std::array<Eigen::Matrix<double, 24, 6>, R> at;                         // A_i[6:12, :]ᵀ
  std::array<Eigen::Matrix<double, 6, 12>, R> bt0;                        // B[0:12, handle_i]ᵀ
  std::array<std::array<Eigen::Matrix<double, 6, 12>, R>, R> bth;         // [i][j]: B[O_j:O_j+12, handle_i]ᵀ
  std::array<Eigen::Matrix<double, 12, 12>, R> btf;                       // B[O_i:O_i+12, feet_i]ᵀ
  std::array<double, R> dt{};
  // Sparse feet entries of robot i: state row (absolute), input column (absolute), value.
  std::array<std::array<std::int16_t, 12>, R> sp_row{}, sp_col{};
  std::array<std::array<double, 12>, R> sp_val{};
  std::array<int, R> sparse{};
};

namespace central_detail {

using blas::Gemm;

// C(nx × N) [+]= A(nx × K)·B(K × N) with A's rows in the payload chunk (12) and robot chunks (24).
template <int R, int N, int K, bool kAcc>
inline void GemmTall(const double* a, int lda, const double* b, int ldb, double* c, int ldc) {
  Gemm<12, N, K, false, false, kAcc>(a, lda, b, ldb, c, ldc);
  for (int i = 0; i < R; ++i) {
    const int o = CentralRiccatiLayout<R>::Row(i);
    Gemm<24, N, K, false, false, kAcc>(a + o, lda, b, ldb, c + o, ldc);
  }
}

}  // namespace central_detail

// out (nx × Nc, leading dimension nx) += Aᵀ M for M (nx × Nc, leading dimension nx).
template <int R, int Nc>
inline void CentralATransposeTimes(const CentralRiccatiScratch<R>& w, const Eigen::Matrix<double, CentralRiccatiLayout<R>::kNx, CentralRiccatiLayout<R>::kNx>& a,
                                   const double* m, double* out) {
  using L = CentralRiccatiLayout<R>;
  constexpr int nx = L::kNx;
  blas::Gemm<12, Nc, 12, false, false, true>(w.a0t.data(), 12, m, nx, out, nx);
  for (int i = 0; i < R; ++i) {
    const int o = L::Row(i);
    const auto ui = static_cast<std::size_t>(i);
    blas::Gemm<12, Nc, 12, false, false, true>(w.ct[ui].data(), 12, m + o, nx, out, nx);
    blas::Gemm<24, Nc, 6, false, false, true>(w.at[ui].data(), 24, m + o + 6, nx, out + o, nx);
    const double dt = w.dt[ui];
    for (int c = 0; c < Nc; ++c) {
      const double* mc = m + c * nx + o;
      double* oc = out + c * nx + o;
      for (int r = 0; r < 6; ++r) oc[r] += mc[r];
      for (int r = 0; r < 3; ++r) oc[3 + r] += dt * mc[r];
      for (int r = 12; r < 24; ++r) oc[r] += a(o + r, o + r) * mc[r];
    }
  }
}

// out (nu × Nc, leading dimension ldo) += Bᵀ M for M (nx × Nc, leading dimension nx).
template <int R, int Nc>
inline void CentralBTransposeTimes(const CentralRiccatiScratch<R>& w, const double* m, double* out, int ldo) {
  using L = CentralRiccatiLayout<R>;
  constexpr int nx = L::kNx;
  for (int i = 0; i < R; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    double* oh = out + L::Col(i);
    blas::Gemm<6, Nc, 12, false, false, true>(w.bt0[ui].data(), 6, m, nx, oh, ldo);
    for (int j = 0; j < R; ++j)
      blas::Gemm<6, Nc, 12, false, false, true>(w.bth[ui][static_cast<std::size_t>(j)].data(), 6, m + L::Row(j), nx, oh,
                                                ldo);
    blas::Gemm<12, Nc, 12, false, false, true>(w.btf[ui].data(), 12, m + L::Row(i), nx, oh + 6, ldo);
    for (int e = 0; e < w.sparse[ui]; ++e) {
      const auto ue = static_cast<std::size_t>(e);
      const int r = w.sp_row[ui][ue], col = w.sp_col[ui][ue];
      const double v = w.sp_val[ui][ue];
      for (int c = 0; c < Nc; ++c) out[col + c * ldo] += v * m[r + c * nx];
    }
  }
}

template <int R>
inline void FillCentralRiccatiScratch(const CentralLq<R>& s, CentralRiccatiScratch<R>* w) {
  using L = CentralRiccatiLayout<R>;
  const auto& A = s.A;
  const auto& B = s.B;
  w->a0t = A.template topLeftCorner<12, 12>().transpose();
  for (int i = 0; i < R; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const int o = L::Row(i), c0 = L::Col(i);
    w->ct[ui] = A.template block<12, 12>(o, 0).transpose();
    w->at[ui] = A.template block<6, 24>(o + 6, o).transpose();
    w->dt[ui] = A(o, o + 3);
    w->bt0[ui] = B.template block<12, 6>(0, c0).transpose();
    for (int j = 0; j < R; ++j) w->bth[ui][static_cast<std::size_t>(j)] = B.template block<12, 6>(L::Row(j), c0).transpose();
    w->btf[ui] = B.template block<12, 12>(o, c0 + 6).transpose();
    int n = 0;
    for (int c = c0 + 6; c < c0 + 18; ++c) {
      for (int r = o + 12; r < o + 24; ++r) {
        if (B(r, c) != 0.0 && n < 12) {
          const auto un = static_cast<std::size_t>(n++);
          w->sp_row[ui][un] = static_cast<std::int16_t>(r);
          w->sp_col[ui][un] = static_cast<std::int16_t>(c);
          w->sp_val[ui][un] = B(r, c);
        }
      }
    }
    w->sparse[ui] = n;
  }
}

// Number of nonzero entries in robot i's feet rows of B (its feet columns), and over the team
// (for the flop count).
template <int R>
inline int CentralSparseFeetEntries(const CentralLq<R>& s, int i) {
  using L = CentralRiccatiLayout<R>;
  int n = 0;
  for (int c = L::Col(i) + 6; c < L::Col(i) + 18; ++c)
    for (int r = L::Row(i) + 12; r < L::Row(i) + 24; ++r) n += s.B(r, c) != 0.0 ? 1 : 0;
  return n;
}
template <int R>
inline int CentralSparseFeetEntries(const CentralLq<R>& s) {
  int n = 0;
  for (int i = 0; i < R; ++i) n += CentralSparseFeetEntries<R>(s, i);
  return n;
}

// True when stage s has the block pattern above (tests; exact zeros outside the blocks).
template <int R>
inline bool HasCentralStructure(const CentralLq<R>& s) {
  using L = CentralRiccatiLayout<R>;
  const auto& A = s.A;
  const auto& B = s.B;
  if (A.template block<12, 24 * R>(0, 12).cwiseAbs().maxCoeff() != 0.0) return false;
  for (int i = 0; i < R; ++i) {
    const int o = L::Row(i), c0 = L::Col(i);
    if (A.template block<12, 12>(o + 12, 0).cwiseAbs().maxCoeff() != 0.0) return false;
    for (int j = 0; j < R; ++j)
      if (j != i && A.template block<24, 24>(o, L::Row(j)).cwiseAbs().maxCoeff() != 0.0) return false;
    const double dt = A(o, o + 3);
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 24; ++c) {
        const double expect = (r == c ? 1.0 : 0.0) + (r < 3 && c == r + 3 ? dt : 0.0);
        if (A(o + r, o + c) != expect) return false;
      }
    for (int r = 12; r < 24; ++r)
      for (int c = 0; c < 24; ++c)
        if (r != c && A(o + r, o + c) != 0.0) return false;
    if (B.template block<12, 12>(0, c0 + 6).cwiseAbs().maxCoeff() != 0.0) return false;
    for (int j = 0; j < R; ++j) {
      if (B.template block<12, 6>(L::Row(j) + 12, c0).cwiseAbs().maxCoeff() != 0.0) return false;
      if (j != i && B.template block<24, 12>(L::Row(j), c0 + 6).cwiseAbs().maxCoeff() != 0.0) return false;
    }
  }
  for (int i = 0; i < R; ++i)
    if (CentralSparseFeetEntries<R>(s, i) > 12) return false;  // the scratch holds 12 per robot
  return true;
}

template <int R>
inline RiccatiStatus RiccatiBackwardCentral(CentralLq<R>* stages, CentralRiccatiStage<R>* rs, int n, double reg) {
  using L = CentralRiccatiLayout<R>;
  constexpr int nx = L::kNx, nu = L::kNu;
  using central_detail::GemmTall;
  rs[n].P = stages[n].Q;
  rs[n].p = stages[n].q;
  CentralRiccatiScratch<R> w;
  Eigen::Matrix<double, nx, 1> g;
  Eigen::Matrix<double, nu, nu> H;
  Eigen::Matrix<double, nx, nu> yt;  // Yᵀ (column-major, the left operand of −YᵀY)
  for (int k = n - 1; k >= 0; --k) {
    const LqStage<nx, nu>& s = stages[k];
    const RiccatiStage<nx, nu>& nx1 = rs[k + 1];
    RiccatiStage<nx, nu>& cur = rs[k];
    const double* P = nx1.P.data();
    const double* A = s.A.data();
    const double* B = s.B.data();
    FillCentralRiccatiScratch<R>(s, &w);
    // PA: the payload columns through A0 and every C_i, each robot's columns through A_i.
    double* pa = cur.PA.data();
    GemmTall<R, 12, 12, false>(P, nx, A, nx, pa, nx);
    for (int i = 0; i < R; ++i) {
      const int o = L::Row(i);
      const auto ui = static_cast<std::size_t>(i);
      GemmTall<R, 12, 12, true>(P + o * nx, nx, A + o, nx, pa, nx);
      GemmTall<R, 24, 6, false>(P + (o + 6) * nx, nx, A + (o + 6) + o * nx, nx, pa + o * nx, nx);
      for (int c = 0; c < 6; ++c) cur.PA.col(o + c) += nx1.P.col(o + c);
      for (int c = 0; c < 3; ++c) cur.PA.col(o + 3 + c) += w.dt[ui] * nx1.P.col(o + c);
      for (int c = 12; c < 24; ++c) cur.PA.col(o + c) += s.A(o + c, o + c) * nx1.P.col(o + c);
    }
    // PB: robot i's handle columns reach the payload rows and every robot's trunk rows;
    // its feet columns only its own trunk rows and the sparse feet entries.
    double* pb = cur.PB.data();
    for (int i = 0; i < R; ++i) {
      const int c0 = L::Col(i), o = L::Row(i);
      const auto ui = static_cast<std::size_t>(i);
      GemmTall<R, 6, 12, false>(P, nx, B + c0 * nx, nx, pb + c0 * nx, nx);
      for (int j = 0; j < R; ++j)
        GemmTall<R, 6, 12, true>(P + L::Row(j) * nx, nx, B + L::Row(j) + c0 * nx, nx, pb + c0 * nx, nx);
      GemmTall<R, 12, 12, false>(P + o * nx, nx, B + o + (c0 + 6) * nx, nx, pb + (c0 + 6) * nx, nx);
      for (int e = 0; e < w.sparse[ui]; ++e) {
        const auto ue = static_cast<std::size_t>(e);
        cur.PB.col(w.sp_col[ui][ue]) += w.sp_val[ui][ue] * nx1.P.col(w.sp_row[ui][ue]);
      }
    }
    // H = R + Bᵀ(PB), G = S + Bᵀ(PA) (= S + (PB)ᵀA, P symmetric).
    H = s.R;
    CentralBTransposeTimes<R, nu>(w, pb, H.data(), nu);
    H.diagonal().array() += reg;
    cur.Y = s.S;
    CentralBTransposeTimes<R, nx>(w, pa, cur.Y.data(), nu);
    // Vectors: g = p' + P'b, y = r + Bᵀg.
    g = nx1.p;
    g.noalias() += nx1.P * s.b;
    cur.y = s.r;
    cur.y.noalias() += s.B.transpose() * g;
    Eigen::LLT<Eigen::Ref<Eigen::Matrix<double, nu, nu>>> llt(H);
    if (llt.info() != Eigen::Success) return RiccatiStatus::kNotPositiveDefinite;
    cur.L = H;
    cur.L.template triangularView<Eigen::StrictlyUpper>().setZero();
    cur.L.template triangularView<Eigen::Lower>().solveInPlace(cur.Y);
    cur.L.template triangularView<Eigen::Lower>().solveInPlace(cur.y);
    // P = Q + Aᵀ(PA) − YᵀY: the first two whole, YᵀY on the lower block triangle, then the
    // lower triangle mirrored.
    cur.P = s.Q;
    CentralATransposeTimes<R, nx>(w, s.A, pa, cur.P.data());
    yt = cur.Y.transpose();
    double* p = cur.P.data();
    blas::Gemm<12, 12, nu, true, true, true>(yt.data(), nx, yt.data(), nx, p, nx);
    for (int i = 0; i < R; ++i) {
      const int o = L::Row(i);
      blas::Gemm<24, 12, nu, true, true, true>(yt.data() + o, nx, yt.data(), nx, p + o, nx);
      for (int j = 0; j <= i; ++j) {
        const int oj = L::Row(j);
        blas::Gemm<24, 24, nu, true, true, true>(yt.data() + o, nx, yt.data() + oj, nx, p + o + oj * nx, nx);
      }
    }
    for (int c = 0; c < nx; ++c)
      for (int r = c + 1; r < nx; ++r) cur.P(c, r) = cur.P(r, c);
    // p = q + Aᵀg − Yᵀy.
    cur.p = s.q;
    cur.p.noalias() += s.A.transpose() * g;
    cur.p.noalias() -= cur.Y.transpose() * cur.y;
  }
  if (!std::isfinite(rs[0].P(0, 0)) || !std::isfinite(rs[0].p.sum())) return RiccatiStatus::kNan;
  return RiccatiStatus::kOk;
}

}  // namespace aclm::planning
