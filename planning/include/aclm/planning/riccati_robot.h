#pragma once
// Riccati backward sweep specialised to the robot's structure (24 states, capacity 18
// inputs), same algorithm and results as RiccatiBackward (riccati.h), fewer flops:
//  - A = D + [r rows: dt·I in the v columns] + dense rows 6..11 (θ, l), D diagonal (1 on
//    r and v rows, A(i,i) on the feet rows: the feet have trivial dynamics, swing z 1 − dt k_z);
//  - B's feet rows (12..23) hold only dt at swing ṗ_xy columns (scanned, used sparsely).
// So P·A, Aᵀ(PA), (PB)ᵀA cost 2·24·6·24 + … instead of 2·24³, and P·B, BᵀPB use 12 rows.
// Preconditions: A and B have exactly that pattern (Riccati.RobotStructuredSweepEqualsDense
// compares with the dense sweep on real trot linearizations).

#include <array>
#include <cstdint>
#include <utility>

#include "aclm/base/check.h"
#include "aclm/planning/riccati.h"
#include "aclm/planning/small_blas.h"

namespace aclm::planning {

// Flops of one stage of the structured sweep at nu active inputs, s sparse feet-row B
// entries and t nonzero entries of B's rows 0..5: what it computes (P's products Aᵀ(PA) and
// YᵀY on P's lower triangle, 300 of its 576 entries; BᵀPB on its lower triangle; the solve
// and YᵀY over the nu free inputs).
inline double RobotRiccatiStageFlops(int nu, int sparse_b, int top_b) {
  const double u = nu;
  const double lower = 24.0 * 25 / 2;                       // P's lower triangle
  const double pa = 2.0 * 24 * 6 * 24 + 24 * 24 + 3 * 24;     // P·A
  const double apa = 2.0 * 6 * lower + 24 * 24 + 3 * 24;      // Aᵀ(PA), lower triangle
  const double pb = 2.0 * 24 * 6 * u + 2.0 * 24 * top_b + 2.0 * 24 * sparse_b;  // P·B
  const double bpb = 12.0 * u * (u + 1) + 2.0 * u * sparse_b;  // BᵀPB, lower triangle
  const double g = 2.0 * u * 6 * 24 + u * 24 + 3 * u;         // S + (PB)ᵀA
  const double chol = u * u * u / 3.0;
  const double solves = u * u * 24 + u * u;
  const double yty = 2.0 * lower * u;                         // YᵀY, lower triangle
  const double vecs = 4.0 * 24 * 24 + 4.0 * 24 * u;
  return pa + apa + pb + bpb + g + chol + solves + yty + vecs;
}

// Per-stage scratch of the structured sweep (one per sweep, on the caller's stack: 20 kB;
// the solver threads pre-fault 256 kB). PA and PB live here rather than in the per-node
// RiccatiStage: nothing after the sweep reads them, and not storing them per node halves
// the sweep's memory traffic.
struct RobotRiccatiScratch {
  Eigen::Matrix<double, 24, 24> pa;   // (24, 24) P A
  Eigen::Matrix<double, 24, 24> apa;  // (24, 24) Aᵀ(P A)
  Eigen::Matrix<double, 24, 18> pb;   // (24, 18) P B
  Eigen::Matrix<double, 24, 6> at;    // (24, 6) A[6:12, :]ᵀ: the dense rows, transposed
  Eigen::Matrix<double, 18, 12> bt;   // (18, 12) B[0:12, :]ᵀ
  Eigen::Matrix<double, 24, 18> yt;   // (24, 18) Gᵀ, then Yᵀ = Gᵀ L⁻ᵀ
  Eigen::Matrix<double, 24, 1> g;     // (24) p' + P' b
  Eigen::Matrix<double, 24, 1> atg;   // (24) Aᵀ g
  Eigen::Matrix<double, 12, 1> a_feet;  // (12) A's diagonal on the feet rows 12..23
  // B's nonzero feet-row entries (swing ṗ_xy: at most 4 feet × 2).
  std::array<std::int8_t, 12> sparse_row{}, sparse_col{};
  std::array<double, 12> sparse_val{};
  int sparse = 0;
};

// C(24×N) += the structured rows of Aᵀ·X for X (24×N), column by column: rows 0..5 take
// X's rows 0..5 (D = 1), rows 3..5 then dt·X's rows 0..2 (the dt·I block), the feet rows
// A(r,r)·X(r,:) (a_feet = A's diagonal from row 12). The dense rows 6..11 (A[6:12, :]ᵀ·X) are
// the caller's GEMM. The multiply-adds are fused where the ISA has FMA.
template <int N>
inline void AddRobotATransposePattern(const double* a_feet, double dt, const double* x, int ldx, double* c,
                                      int ldc) {
  using blas::Packet;
  using Eigen::internal::ploadu;
  using Eigen::internal::pmadd;
  using Eigen::internal::pstoreu;
  constexpr int kFeetPackets = 12 / blas::kPacket;
  Packet d[kFeetPackets];
  for (int v = 0; v < kFeetPackets; ++v) d[v] = ploadu<Packet>(a_feet + v * blas::kPacket);
  for (int j = 0; j < N; ++j) {
    const double* xj = x + j * ldx;
    double* cj = c + j * ldc;
    for (int r = 0; r < 6; ++r) cj[r] += xj[r];
    for (int r = 3; r < 6; ++r) cj[r] = blas::MulAdd(dt, xj[r - 3], cj[r]);
    for (int v = 0; v < kFeetPackets; ++v) {
      const int r = 12 + v * blas::kPacket;
      pstoreu(cj + r, pmadd(d[v], ploadu<Packet>(xj + r), ploadu<Packet>(cj + r)));
    }
    for (int r = 12 + kFeetPackets * blas::kPacket; r < 24; ++r) cj[r] = blas::MulAdd(a_feet[r - 12], xj[r], cj[r]);
  }
}

// x ← Aᵀv for the robot's A pattern, with at = A[6:12, :]ᵀ.
inline void RobotATransposeTimes(const Eigen::Matrix<double, 24, 24>& a, const Eigen::Matrix<double, 24, 6>& at,
                                 const Eigen::Matrix<double, 24, 1>& v, Eigen::Matrix<double, 24, 1>* x) {
  blas::GemmNN(at, v.segment<6>(6), *x);
  x->head<6>() += v.head<6>();
  for (int r = 12; r < 24; ++r) (*x)(r) += a(r, r) * v(r);
  x->segment<3>(3) += a(0, 3) * v.head<3>();
}

namespace detail {
// One stage of the structured sweep with the input columns processed up to Nc (nu ≤ Nc ≤ 18;
// the columns from nu on are inert padding, and any of them below Nc is computed as zeros,
// exactly as the full-width sweep computes them). Nc = nu for the common contact modes lets
// every GEMM, the Hessian and its Cholesky run at the free inputs' size.
template <int Nc>
inline bool RobotBackwardStage(const LqStage<24, 18>& s, const RiccatiStage<24, 18>& nx1, RiccatiStage<24, 18>& cur,
                               RobotRiccatiScratch& w, double reg) {
  using blas::Packet;
  using Eigen::internal::ploadu;
  using Eigen::internal::pmadd;
  using Eigen::internal::pset1;
  using Eigen::internal::pstoreu;
  constexpr int kColPackets = 24 / blas::kPacket;
  const Eigen::Matrix<double, 24, 24>& P = nx1.P;
  const auto& A = s.A;
  const auto& B = s.B;
  const double dt = A(0, 3);
  // Free inputs: columns from nu on are inert padding (B = 0, S = 0, r = 0, R = I, as
  // riccati.h requires), so Yᵀ is zero there and the solve and YᵀY skip them exactly.
  const int nu = s.nu;
  ACLM_ASSERT(nu >= 0 && nu <= Nc);
  blas::Transpose<6, 24>(A.data() + 6, 24, w.at.data(), 24);
  blas::Transpose<12, 18>(B.data(), 24, w.bt.data(), 18);
  w.sparse = 0;
  for (int c = 0; c < Nc; ++c) {
    if (blas::AllZero<12>(B.data() + 12 + 24 * c)) continue;  // most columns: no feet-row entry
    for (int r = 12; r < 24; ++r) {
      if (B(r, c) != 0.0 && w.sparse < 12) {
        const auto i = static_cast<std::size_t>(w.sparse++);
        w.sparse_row[i] = static_cast<std::int8_t>(r);
        w.sparse_col[i] = static_cast<std::int8_t>(c);
        w.sparse_val[i] = B(r, c);
      }
    }
  }
  w.a_feet = A.diagonal().tail<12>();
  // PA = P·D + dt·P[:, r] into the v columns + P[:, 6:12]·A[6:12, :].
  blas::GemmNN(P.middleCols<6>(6), A.middleRows<6>(6), w.pa);
  w.pa.leftCols<6>() += P.leftCols<6>();
  for (int c = 12; c < 24; ++c) w.pa.col(c) += A(c, c) * P.col(c);
  w.pa.middleCols<3>(3) += dt * P.leftCols<3>();
  // Aᵀ(PA) with the same pattern on the left (the pattern's rows as column-wise blocks),
  // then P = Q + Aᵀ(PA) (− YᵀY below). P is symmetric: only its lower triangle is formed
  // (at packet granularity) and mirrored at the end.
  blas::GemmLower<24, 6, false, false, false>(w.at.data(), 24, w.pa.data() + 6, 24, w.apa.data(), 24);
  AddRobotATransposePattern<24>(w.a_feet.data(), dt, w.pa.data(), 24, w.apa.data(), 24);
  cur.P = s.Q + w.apa;
  // PB = P[:, 0:12]·B[0:12, :] + sparse feet rows. B's rows 0..5 hold at most two entries
  // per column (a force's dt²/m on r and dt/m on v): their terms first, in row order and
  // chained from 0 as in the dense product, then rows 6..11 as a GEMM accumulating onto
  // them — the dense product's multiply-adds minus those that add ±0.
  for (int c = 0; c < Nc; ++c) {
    const double* bc = B.data() + 24 * c;
    Packet acc[kColPackets];
    for (int v = 0; v < kColPackets; ++v) acc[v] = pset1<Packet>(0.0);
    for (int k = 0; k < 6; ++k) {
      if (bc[k] == 0.0) continue;
      const Packet bk = pset1<Packet>(bc[k]);
      for (int v = 0; v < kColPackets; ++v) acc[v] = pmadd(ploadu<Packet>(P.data() + 24 * k + v * blas::kPacket), bk, acc[v]);
    }
    for (int v = 0; v < kColPackets; ++v) pstoreu(w.pb.data() + 24 * c + v * blas::kPacket, acc[v]);
  }
  blas::Gemm<24, Nc, 6, false, false, true>(P.data() + 24 * 6, 24, B.data() + 6, 24, w.pb.data(), 24);
  for (int e = 0; e < w.sparse; ++e) {
    const auto i = static_cast<std::size_t>(e);
    w.pb.col(w.sparse_col[i]) += w.sparse_val[i] * P.col(w.sparse_row[i]);
  }
  // H = R + BᵀPB in the node's L, factored there; only its lower triangle is formed (the
  // factorization reads nothing else).
  cur.L = s.R;
  blas::GemmLower<Nc, 12, false, false, true>(w.bt.data(), 18, w.pb.data(), 24, cur.L.data(), 18);
  for (int e = 0; e < w.sparse; ++e) {
    const auto i = static_cast<std::size_t>(e);
    cur.L.row(w.sparse_col[i]).template head<Nc>() += w.sparse_val[i] * w.pb.row(w.sparse_row[i]).template head<Nc>();
  }
  cur.L.diagonal().array() += reg;
  // Gᵀ = Sᵀ + Aᵀ(PB) with A's pattern, one column per Cholesky step: it does not need L,
  // and placed between the steps it runs while the pivot's sqrt/divide chain is in flight.
  blas::Transpose<18, 24>(s.S.data(), 18, w.yt.data(), 24);
  const auto gt_column = [&](int c) {
    blas::Gemm<24, 1, 6, false, false, true>(w.at.data(), 24, w.pb.data() + 6 + 24 * c, 24, w.yt.data() + 24 * c,
                                             24);
    AddRobotATransposePattern<1>(w.a_feet.data(), dt, w.pb.data() + 24 * c, 24, w.yt.data() + 24 * c, 24);
  };
  // Vectors: g = p' + P'b, y = r + Bᵀg, p = q + Aᵀg (− Yᵀy below); none needs L either,
  // so they go between the first Cholesky steps too.
  const auto vectors = [&] {
    w.g = nx1.p;
    blas::GemmNN<false, true>(P, s.b, w.g);
    cur.y = s.r;
    blas::GemmNN<false, true>(w.bt, w.g.head<12>(), cur.y);
    for (int e = 0; e < w.sparse; ++e) {
      const auto i = static_cast<std::size_t>(e);
      cur.y(w.sparse_col[i]) += w.sparse_val[i] * w.g(w.sparse_row[i]);
    }
    RobotATransposeTimes(A, w.at, w.g, &w.atg);
    cur.p = s.q + w.atg;
  };
  const auto between = [&](int c) {
    gt_column(c);
    if (c == 1) vectors();
  };
  if (!blas::CholeskyLowerBlock<Nc, 18>(cur.L.data(), between)) return false;
  // The padded inputs past Nc: L = √(R + reg) on the diagonal (what the full factorization
  // gives there: their rows and columns of H are zero off the diagonal), 0 elsewhere.
  for (int j = Nc; j < 18; ++j) {
    const double d = cur.L(j, j);
    if (!(d > 0.0)) return false;
    cur.L.col(j).setZero();
    cur.L(j, j) = std::sqrt(d);
  }
  // Yᵀ = Gᵀ L⁻ᵀ, y ← L⁻¹y; the node keeps Y (the forward pass reads it).
  ACLM_ASSERT((w.yt.rightCols(18 - nu).array() == 0.0).all());  // inert padding columns
  blas::SolveRightLowerTransposed(cur.L, &w.yt, nu);
  blas::Transpose<24, 18>(w.yt.data(), 24, cur.Y.data(), 18);
  blas::SolveLower(cur.L, &cur.y);
  // P −= YᵀY on the lower triangle, mirrored; p −= Yᵀy.
  blas::GemmLower<24, 18, true, true, true>(w.yt.data(), 24, w.yt.data(), 24, cur.P.data(), 24, nu);
  blas::MirrorLower(&cur.P);
  blas::GemmNN<true, true>(w.yt, cur.y, cur.p);
  return true;
}
}  // namespace detail

// Every product goes through the fixed-size kernels of small_blas.h with the left operand
// column-major (the transposed factors Aᵀ, Bᵀ are copied once per stage), and G is formed
// and solved as Gᵀ = Aᵀ(PB) so that L⁻¹G is a sequence of 24-long axpys. Stages with 16
// free inputs (two swing feet, the trot) run at that width; others at the full 18.
inline RiccatiStatus RiccatiBackwardRobot(LqStage<24, 18>* stages, RiccatiStage<24, 18>* rs, int n, double reg) {
  rs[n].P = stages[n].Q;
  rs[n].p = stages[n].q;
  RobotRiccatiScratch w;
  for (int k = n - 1; k >= 0; --k) {
    const bool ok = stages[k].nu == 16 ? detail::RobotBackwardStage<16>(stages[k], rs[k + 1], rs[k], w, reg)
                                       : detail::RobotBackwardStage<18>(stages[k], rs[k + 1], rs[k], w, reg);
    if (!ok) return RiccatiStatus::kNotPositiveDefinite;
  }
  if (!std::isfinite(rs[0].P(0, 0)) || !std::isfinite(rs[0].p.sum())) return RiccatiStatus::kNan;
  return RiccatiStatus::kOk;
}

// The forward pass's two halves for the robot's pattern (RiccatiForwardRobot below).
//
// δu = −L⁻ᵀ(y + Y·δx): v = Y·δx as riccati.h's GEMV computes it, every element one
// multiply-add chain over the 24 columns in order from 0, then + y (all 18 rows: the padded
// ones give v = y + 0 = 0, δu = −0 as there); then Lᵀ back substitution over the nu free
// inputs only: v_i = (v_i − Σ_{j>i} L(j,i)·v_j)·(1/L(i,i)), the sum taken from j = nu − 1
// down (the order in which the v_j become known, so the chain waits only on the newest), the
// reciprocals formed first, off the chain. Eigen's solve (blocked, a tree reduction per row,
// a division) rounds differently: this is the one step of the forward pass that is not
// bit-identical to RiccatiForward.
namespace detail {
// Row I of the back substitution Lᵀv = w over Nu unknowns (L column-major, leading
// dimension Ld), every index a compile-time constant.
template <int Nu, int Ld, int I>
inline void BackSubstituteRow(const double* l, const double* inv, double* v) {
  double acc = v[I];
  [&]<int... J>(std::integer_sequence<int, J...>) {
    ((acc = blas::MulAdd(-l[Ld * I + (Nu - 1 - J)], v[Nu - 1 - J], acc)), ...);
  }(std::make_integer_sequence<int, Nu - 1 - I>{});
  v[I] = acc * inv[I];
}
template <int Nu, int Ld>
inline void BackSubstitute(const double* l, const double* inv, double* v) {
  [&]<int... I>(std::integer_sequence<int, I...>) {
    (BackSubstituteRow<Nu, Ld, Nu - 1 - I>(l, inv, v), ...);
  }(std::make_integer_sequence<int, Nu>{});
}
}  // namespace detail

inline void RobotInputStep(const RiccatiStage<24, 18>& r, int nu, const double* x, double* u) {
  alignas(64) double v[18];
  alignas(64) double inv[18];
  const double* l = r.L.data();
  for (int i = 0; i < nu; ++i) inv[i] = 1.0 / l[19 * i];
  blas::Gemm<18, 1, 24, false, false, false>(r.Y.data(), 18, x, 24, v, 18);
  for (int i = 0; i < 18; ++i) v[i] = v[i] + r.y(i);
  // Unrolled for the contact modes' input counts (12 forces + 6 handle inputs, each swing
  // foot trading its 3 forces for 2 velocities: 14..18); a loop for any other.
  switch (nu) {
    case 18: detail::BackSubstitute<18, 18>(l, inv, v); break;
    case 17: detail::BackSubstitute<17, 18>(l, inv, v); break;
    case 16: detail::BackSubstitute<16, 18>(l, inv, v); break;
    case 15: detail::BackSubstitute<15, 18>(l, inv, v); break;
    case 14: detail::BackSubstitute<14, 18>(l, inv, v); break;
    default:
      for (int i = nu - 1; i >= 0; --i) {
        double acc = v[i];
        for (int j = nu - 1; j > i; --j) acc = blas::MulAdd(-l[18 * i + j], v[j], acc);
        v[i] = acc * inv[i];
      }
  }
  for (int i = 0; i < 18; ++i) u[i] = -v[i];
}

// δx' = (b + A·δx) + B·δu with A's pattern (rows 0..2: D + the dt·I block, rows 3..5: D,
// rows 6..11 dense, the feet rows diagonal) and B over the nu free columns: every element is
// the dense GEMVs' multiply-add chain (from 0, columns in order) minus the terms that add ±0,
// so bit-identical to riccati.h's `b; += A·δx; += B·δu` (Riccati.RobotForwardPass* checks
// this). The diagonal products are written as multiply-adds onto 0 so that the compiler
// cannot contract them with the + b that follows.
inline void RobotTransition(const LqStage<24, 18>& s, const double* x, const double* u, double* x1) {
  using Eigen::internal::padd;
  using Eigen::internal::ploadu;
  using Eigen::internal::pstoreu;
  alignas(64) double t[24];
  const auto& A = s.A;
  for (int i = 0; i < 3; ++i) t[i] = blas::MulAdd(A(i, i + 3), x[i + 3], blas::MulAdd(A(i, i), x[i], 0.0));
  for (int i = 3; i < 6; ++i) t[i] = blas::MulAdd(A(i, i), x[i], 0.0);
  blas::Gemm<6, 1, 24, false, false, false>(A.data() + 6, 24, x, 24, t + 6, 24);
  for (int i = 12; i < 24; ++i) t[i] = blas::MulAdd(A(i, i), x[i], 0.0);
  for (int i = 0; i < 24; i += blas::kPacket)
    pstoreu(x1 + i, padd(ploadu<blas::Packet>(t + i), ploadu<blas::Packet>(s.b.data() + i)));
  blas::Gemm<24, 1, 18, false, false, false>(s.B.data(), 24, u, 18, t, 24, s.nu);
  for (int i = 0; i < 24; i += blas::kPacket)
    pstoreu(x1 + i, padd(ploadu<blas::Packet>(x1 + i), ploadu<blas::Packet>(t + i)));
}

// Forward pass from δx_0 for the robot's pattern: fills dx[0..n] and du[0..n). Equals
// RiccatiForward up to the rounding of the triangular solve (RobotInputStep).
inline RiccatiStatus RiccatiForwardRobot(const LqStage<24, 18>* stages, const RiccatiStage<24, 18>* rs, int n,
                                         const Eigen::Matrix<double, 24, 1>& dx0, Eigen::Matrix<double, 24, 1>* dx,
                                         Eigen::Matrix<double, 18, 1>* du) {
  dx[0] = dx0;
  for (int k = 0; k < n; ++k) {
    const int nu = stages[k].nu;
    ACLM_ASSERT(nu >= 0 && nu <= 18);
    RobotInputStep(rs[k], nu, dx[k].data(), du[k].data());
    RobotTransition(stages[k], dx[k].data(), du[k].data(), dx[k + 1].data());
  }
  if (!std::isfinite(dx[n].sum())) return RiccatiStatus::kNan;
  return RiccatiStatus::kOk;
}

}  // namespace aclm::planning
