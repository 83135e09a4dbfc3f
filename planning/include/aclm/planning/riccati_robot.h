#pragma once
// Riccati backward sweep specialised to the robot's structure (24 states, capacity 18
// inputs), same algorithm and results as RiccatiBackward (riccati.h), fewer flops:
//  - A = D + [r rows: dt·I in the v columns] + dense rows 6..11 (θ, l), D diagonal (1 on
//    r and v rows, A(i,i) on the feet rows: the feet have trivial dynamics, swing z 1 − dt k_z);
//  - B's feet rows (12..23) hold only dt at swing ṗ_xy columns (scanned, used sparsely).
// So P·A, Aᵀ(PA), (PB)ᵀA cost 2·24·6·24 + … instead of 2·24³, and P·B, BᵀPB use 12 rows.
// Preconditions: A and B have exactly that pattern (Riccati.RobotStructuredSweepEqualsDense
// compares with the dense sweep on real trot linearizations).

#include <algorithm>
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

// Per-node storage of the structured sweep: riccati.h's RiccatiStage without its scratch
// (PA, PB: per sweep here, RobotRiccatiScratch) and with Y stored transposed, as the sweep
// forms it (Gᵀ solved as Gᵀ L⁻ᵀ, read by YᵀY): no per-stage transpose into Y. The forward
// pass reads Yᵀ's columns (RobotInputStep). 11 kB per node instead of riccati.h's 19 kB.
struct RobotRiccatiStage {
  Eigen::Matrix<double, 24, 24> P;   // (24, 24) cost-to-go Hessian
  Eigen::Matrix<double, 24, 1> p;    // (24) cost-to-go gradient
  Eigen::Matrix<double, 18, 18> L;   // (18, 18) Cholesky factor of H (lower)
  Eigen::Matrix<double, 24, 18> Yt;  // (24, 18) Yᵀ = (L⁻¹G)ᵀ; columns from nu on are +0
  Eigen::Matrix<double, 18, 1> y;    // (18) L⁻¹ h
};

// Per-stage scratch of the structured sweep (one per sweep, on the caller's stack: 16 kB;
// the solver threads pre-fault 256 kB). PA and PB live here rather than in the per-node
// RiccatiStage: nothing after the sweep reads them, and not storing them per node halves
// the sweep's memory traffic.
struct RobotRiccatiScratch {
  Eigen::Matrix<double, 24, 24> pa;   // (24, 24) P A
  Eigen::Matrix<double, 24, 24> apa;  // (24, 24) Aᵀ(P A)
  Eigen::Matrix<double, 24, 18> pb;   // (24, 18) P B
  Eigen::Matrix<double, 24, 6> at;    // (24, 6) A[6:12, :]ᵀ: the dense rows, transposed
  Eigen::Matrix<double, 18, 12> bt;   // (18, 12) B[0:12, :]ᵀ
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
inline bool RobotBackwardStage(const LqStage<24, 18>& s, const RobotRiccatiStage& nx1, RobotRiccatiStage& cur,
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
  // Column pairs in registers: the dense rows' chain over k = 6..11 from 0 (GemmNN's), then
  // the pattern's terms in the order in which separate passes over PA added them (D's 1 on
  // columns 0..5, then dt·P[:, j − 3] on columns 3..5; the feet's A(j,j)·P[:, j]): one pass
  // over PA instead of four.
  // (Rows in blocks of ≤ kBlockPackets packets: the whole column at AVX2, two halves at SSE.)
  constexpr int kRowPackets = std::min(kColPackets, blas::kBlockPackets);
  static_assert(kColPackets % kRowPackets == 0);
  for (int j = 0; j < 24; j += 2) {
    for (int r0 = 0; r0 < 24; r0 += kRowPackets * blas::kPacket) {
      Packet acc[2][kRowPackets];
      for (int n = 0; n < 2; ++n)
        for (int v = 0; v < kRowPackets; ++v) acc[n][v] = pset1<Packet>(0.0);
      for (int k = 6; k < 12; ++k) {
        const double* pk = P.data() + 24 * k + r0;
        const Packet b0 = pset1<Packet>(A(k, j)), b1 = pset1<Packet>(A(k, j + 1));
        for (int v = 0; v < kRowPackets; ++v) {
          const Packet pv = ploadu<Packet>(pk + v * blas::kPacket);
          acc[0][v] = pmadd(pv, b0, acc[0][v]);
          acc[1][v] = pmadd(pv, b1, acc[1][v]);
        }
      }
      for (int n = 0; n < 2; ++n) {
        const int c = j + n;
        const double* pc = P.data() + 24 * c + r0;
        if (c < 6) {
          for (int v = 0; v < kRowPackets; ++v)
            acc[n][v] = Eigen::internal::padd(acc[n][v], ploadu<Packet>(pc + v * blas::kPacket));
        }
        if (c >= 3 && c < 6) {
          const Packet d = pset1<Packet>(dt);
          const double* pr = P.data() + 24 * (c - 3) + r0;
          for (int v = 0; v < kRowPackets; ++v) acc[n][v] = pmadd(d, ploadu<Packet>(pr + v * blas::kPacket), acc[n][v]);
        }
        if (c >= 12) {
          const Packet d = pset1<Packet>(A(c, c));
          for (int v = 0; v < kRowPackets; ++v) acc[n][v] = pmadd(d, ploadu<Packet>(pc + v * blas::kPacket), acc[n][v]);
        }
        for (int v = 0; v < kRowPackets; ++v) pstoreu(w.pa.data() + 24 * c + r0 + v * blas::kPacket, acc[n][v]);
      }
    }
  }
  // Aᵀ(PA) with the same pattern on the left (the pattern's rows as column-wise blocks),
  // then P = Q + Aᵀ(PA) (− YᵀY below). P is symmetric: only its lower triangle is formed
  // (at packet granularity: block b of four columns from row 4b down, as GemmLower would)
  // and mirrored at the end. Nothing here needs L: the six column blocks run between the
  // Cholesky's last steps (below), whose updates are short and whose pivots' sqrt/divide
  // chain would otherwise leave the FMA units idle.
  const auto p_block = [&]<int Bk>(std::integer_sequence<int, Bk>) {
    constexpr int j0 = 4 * Bk;
    blas::Gemm<24 - j0, 4, 6, false, false, false>(w.at.data() + j0, 24, w.pa.data() + 6 + 24 * j0, 24,
                                                   w.apa.data() + j0 + 24 * j0, 24);
    AddRobotATransposePattern<4>(w.a_feet.data(), dt, w.pa.data() + 24 * j0, 24, w.apa.data() + 24 * j0, 24);
    // P = Q + Aᵀ(PA) on the block's rows from j0 (the upper rest is mirrored at the end).
    for (int c = j0; c < j0 + 4; ++c)
      for (int r = j0; r < 24; r += blas::kPacket)
        pstoreu(cur.P.data() + r + 24 * c, Eigen::internal::padd(ploadu<Packet>(s.Q.data() + r + 24 * c),
                                                                 ploadu<Packet>(w.apa.data() + r + 24 * c)));
  };
  // PB = P[:, 0:12]·B[0:12, :] + sparse feet rows. B's rows 0..5 hold at most two entries
  // per column (a force's dt²/m on r and dt/m on v): their terms first, in row order and
  // chained from 0 as in the dense product, then rows 6..11 onto the same registers (the
  // column stays in registers: one store) — the dense product's multiply-adds minus those
  // that add ±0.
  for (int c = 0; c < Nc; ++c) {
    const double* bc = B.data() + 24 * c;
    Packet acc[kColPackets];
    for (int v = 0; v < kColPackets; ++v) acc[v] = pset1<Packet>(0.0);
    for (int k = 0; k < 6; ++k) {
      if (bc[k] == 0.0) continue;
      const Packet bk = pset1<Packet>(bc[k]);
      for (int v = 0; v < kColPackets; ++v) acc[v] = pmadd(ploadu<Packet>(P.data() + 24 * k + v * blas::kPacket), bk, acc[v]);
    }
    // Rows 6..11 onto the same registers (the GEMM's chain, accumulating), one store.
    for (int k = 6; k < 12; ++k) {
      const Packet bk = pset1<Packet>(bc[k]);
      for (int v = 0; v < kColPackets; ++v) acc[v] = pmadd(ploadu<Packet>(P.data() + 24 * k + v * blas::kPacket), bk, acc[v]);
    }
    for (int v = 0; v < kColPackets; ++v) pstoreu(w.pb.data() + 24 * c + v * blas::kPacket, acc[v]);
  }
  for (int e = 0; e < w.sparse; ++e) {
    const auto i = static_cast<std::size_t>(e);
    w.pb.col(w.sparse_col[i]) += w.sparse_val[i] * P.col(w.sparse_row[i]);
  }
  // H = R + BᵀPB in the node's L, factored there; only its lower triangle is formed (the
  // factorization reads nothing else).
  cur.L = s.R;
  blas::GemmLowerTiled<Nc, 12, false, false, true>(w.bt.data(), 18, w.pb.data(), 24, cur.L.data(), 18);
  for (int e = 0; e < w.sparse; ++e) {
    const auto i = static_cast<std::size_t>(e);
    cur.L.row(w.sparse_col[i]).template head<Nc>() += w.sparse_val[i] * w.pb.row(w.sparse_row[i]).template head<Nc>();
  }
  cur.L.diagonal().array() += reg;
  // Gᵀ = Sᵀ + Aᵀ(PB) with A's pattern, one column per Cholesky step: it does not need L,
  // and placed between the steps it runs while the pivot's sqrt/divide chain is in flight.
  blas::Transpose<18, 24>(s.S.data(), 18, cur.Yt.data(), 24);
  const auto gt_column = [&](int c) {
    blas::Gemm<24, 1, 6, false, false, true>(w.at.data(), 24, w.pb.data() + 6 + 24 * c, 24, cur.Yt.data() + 24 * c,
                                             24);
    AddRobotATransposePattern<1>(w.a_feet.data(), dt, w.pb.data() + 24 * c, 24, cur.Yt.data() + 24 * c, 24);
  };
  // Vectors: g = p' + P'b, y = r + Bᵀg, p = q + Aᵀg (− Yᵀy below); none needs L either,
  // so they go between the first Cholesky steps too (at step 0: y's solve starts there).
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
  // y ← L⁻¹y, step c (SolveLower's column-oriented step: y(c) final, then subtracted from
  // the later entries) as soon as the Cholesky's column c is final, so that the solve no
  // longer runs serially after the factorization; the same operations as SolveLower.
  const auto y_step = [&](int c, int last) {
    const double yc = cur.y(c) * (1.0 / cur.L(c, c));
    cur.y(c) = yc;
    for (int i = c + 1; i < last; ++i) cur.y(i) = blas::MulAdd(cur.L(i, c), -yc, cur.y(i));
  };
  const auto between = [&](int c) {
    if (c == 0) vectors();
    gt_column(c);
    y_step(c, Nc);
    switch (c - (Nc - 7)) {
      case 0: p_block(std::integer_sequence<int, 0>{}); break;
      case 1: p_block(std::integer_sequence<int, 1>{}); break;
      case 2: p_block(std::integer_sequence<int, 2>{}); break;
      case 3: p_block(std::integer_sequence<int, 3>{}); break;
      case 4: p_block(std::integer_sequence<int, 4>{}); break;
      case 5: p_block(std::integer_sequence<int, 5>{}); break;
      default: break;
    }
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
  // Yᵀ = Gᵀ L⁻ᵀ in the node (y ← L⁻¹y ran in the Cholesky's gaps).
  ACLM_ASSERT((cur.Yt.rightCols(18 - nu).array() == 0.0).all());  // inert padding columns
  blas::SolveRightLowerTransposed(cur.L, &cur.Yt, nu);
  // The padded inputs' steps (their y is 0 and their rows of L are 0 off the diagonal; the
  // Cholesky steps above skipped those rows, whose terms would add ±0).
  for (int c = Nc; c < 18; ++c) y_step(c, 18);
  // P −= YᵀY on the lower triangle, mirrored; p −= Yᵀy.
  blas::GemmLowerTiled<24, 18, true, true, true>(cur.Yt.data(), 24, cur.Yt.data(), 24, cur.P.data(), 24, nu);
  blas::MirrorLower(&cur.P);
  blas::GemmNN<true, true>(cur.Yt, cur.y, cur.p);
  return true;
}
}  // namespace detail

// Every product goes through the fixed-size kernels of small_blas.h with the left operand
// column-major (the transposed factors Aᵀ, Bᵀ are copied once per stage), and G is formed
// and solved as Gᵀ = Aᵀ(PB) so that L⁻¹G is a sequence of 24-long axpys. Stages with 16
// free inputs (two swing feet, the trot) run at that width; others at the full 18.
inline RiccatiStatus RiccatiBackwardRobot(LqStage<24, 18>* stages, RobotRiccatiStage* rs, int n, double reg) {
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
// δu = −L⁻ᵀ(y + Y·δx): v = y + Y·δx from the node's Yᵀ (RobotYTimes: dot products of its
// columns, the padded ones giving v = y = 0, δu = −0 as in riccati.h); then Lᵀ back
// substitution over the nu free inputs only: v_i = (v_i − Σ_{j>i} L(j,i)·v_j)·(1/L(i,i)), the
// sum taken from j = nu − 1 down (the order in which the v_j become known, so the chain waits
// only on the newest), the reciprocals formed first, off the chain. Eigen's GEMV (one chain
// per row over the columns in order) and solve (blocked, a tree reduction per row, a
// division) round differently: these are the steps of the forward pass that are not
// bit-identical to RiccatiForward.
namespace detail {
// v = y + Y·δx from the node's Yᵀ: each v_i a dot product of Yᵀ's column i with δx in
// packets (the 24 rows as 24/kPacket multiply-add chains, then the lanes summed: four columns
// at a time through an in-register transpose at four doubles per packet), so it rounds
// differently from riccati.h's GEMV over Y. Yᵀ's columns from nu on are +0: v_i = y_i (= 0)
// there without the product, so a 16-input stage takes four groups and no single columns.
inline void RobotYTimes(const RobotRiccatiStage& r, int nu, const double* x, double* v) {
  using blas::Packet;
  using Eigen::internal::padd;
  using Eigen::internal::ploadu;
  using Eigen::internal::pmadd;
  using Eigen::internal::pmul;
  using Eigen::internal::pstoreu;
  constexpr int kV = 24 / blas::kPacket;
  constexpr int kP = blas::kPacket;
  Packet xv[kV];
  for (int q = 0; q < kV; ++q) xv[q] = ploadu<Packet>(x + q * kP);
  const double* yt = r.Yt.data();
  // Columns in groups of kPacket: acc[c] = Σ_q Yᵀ(q-th packet, i + c) ∘ δx(q-th packet).
  constexpr int kGroups = 18 / kP;
  const int groups = std::min(kGroups, (nu + kP - 1) / kP);
  for (int g = 0; g < groups; ++g) {
    blas::PacketBlock blk;
    for (int c = 0; c < kP; ++c) {
      const double* col = yt + 24 * (g * kP + c);
      Packet acc = pmul(ploadu<Packet>(col), xv[0]);
      for (int q = 1; q < kV; ++q) acc = pmadd(ploadu<Packet>(col + q * kP), xv[q], acc);
      blk.packet[c] = acc;
    }
    Eigen::internal::ptranspose(blk);  // packet l: lane l of every column's accumulator
    Packet sum = blk.packet[0];
    for (int l = 1; l < kP; ++l) sum = padd(sum, blk.packet[l]);
    pstoreu(v + g * kP, padd(sum, ploadu<Packet>(r.y.data() + g * kP)));
  }
  for (int i = groups * kP; i < 18; ++i) {
    if (i >= nu) {
      v[i] = r.y(i);
      continue;
    }
    const double* col = yt + 24 * i;
    Packet acc = pmul(ploadu<Packet>(col), xv[0]);
    for (int q = 1; q < kV; ++q) acc = pmadd(ploadu<Packet>(col + q * kP), xv[q], acc);
    v[i] = Eigen::internal::predux(acc) + r.y(i);
  }
}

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

inline void RobotInputStep(const RobotRiccatiStage& r, int nu, const double* x, double* u) {
  alignas(64) double v[18];
  alignas(64) double inv[18];
  const double* l = r.L.data();
  for (int i = 0; i < nu; ++i) inv[i] = 1.0 / l[19 * i];
  detail::RobotYTimes(r, nu, x, v);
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

// RobotInputStep fused with B·δu (the forward pass's): each δu_i = −v_i, as the back
// substitution finalizes it (i = nu − 1 down to 0), is multiplied into B's column i at once,
// so those multiply-adds fill the substitution's serial chain instead of waiting for its end.
// δu as RobotInputStep's (bit for bit); bu = B·δu summed from column nu − 1 down, which rounds
// differently from RobotTransition's column order (Riccati.RobotFusedInputStepEqualsTheSteps).
namespace detail {
inline constexpr int kBuPackets = 24 / blas::kPacket;  // packets of one 24-row column
template <int Nu, int Ld, int I>
inline void BackSubstituteRowBu(const double* l, const double* inv, double* v, const double* b,
                                blas::Packet (&acc)[kBuPackets]) {
  BackSubstituteRow<Nu, Ld, I>(l, inv, v);
  const blas::Packet ui = Eigen::internal::pset1<blas::Packet>(-v[I]);
  for (int p = 0; p < 24 / blas::kPacket; ++p)
    acc[p] = Eigen::internal::pmadd(Eigen::internal::ploadu<blas::Packet>(b + 24 * I + p * blas::kPacket), ui, acc[p]);
}
template <int Nu, int Ld>
inline void BackSubstituteBu(const double* l, const double* inv, double* v, const double* b, blas::Packet (&acc)[kBuPackets]) {
  [&]<int... I>(std::integer_sequence<int, I...>) {
    (BackSubstituteRowBu<Nu, Ld, Nu - 1 - I>(l, inv, v, b, acc), ...);
  }(std::make_integer_sequence<int, Nu>{});
}
}  // namespace detail

inline void RobotInputStepBu(const RobotRiccatiStage& r, const LqStage<24, 18>& s, const double* x, double* u,
                             double* bu) {
  using Eigen::internal::pmadd;
  using Eigen::internal::pset1;
  using Eigen::internal::pstoreu;
  const int nu = s.nu;
  alignas(64) double v[18];
  alignas(64) double inv[18];
  const double* l = r.L.data();
  const double* b = s.B.data();
  for (int i = 0; i < nu; ++i) inv[i] = 1.0 / l[19 * i];
  detail::RobotYTimes(r, nu, x, v);
  blas::Packet acc[detail::kBuPackets];
  for (auto& a : acc) a = pset1<blas::Packet>(0.0);
  switch (nu) {
    case 18: detail::BackSubstituteBu<18, 18>(l, inv, v, b, acc); break;
    case 17: detail::BackSubstituteBu<17, 18>(l, inv, v, b, acc); break;
    case 16: detail::BackSubstituteBu<16, 18>(l, inv, v, b, acc); break;
    case 15: detail::BackSubstituteBu<15, 18>(l, inv, v, b, acc); break;
    case 14: detail::BackSubstituteBu<14, 18>(l, inv, v, b, acc); break;
    default:
      for (int i = nu - 1; i >= 0; --i) {
        double a = v[i];
        for (int j = nu - 1; j > i; --j) a = blas::MulAdd(-l[18 * i + j], v[j], a);
        v[i] = a * inv[i];
        const blas::Packet ui = pset1<blas::Packet>(-v[i]);
        for (int p = 0; p < 24 / blas::kPacket; ++p)
          acc[p] = pmadd(Eigen::internal::ploadu<blas::Packet>(b + 24 * i + p * blas::kPacket), ui, acc[p]);
      }
  }
  for (int i = 0; i < 18; ++i) u[i] = -v[i];
  for (int p = 0; p < 24 / blas::kPacket; ++p) pstoreu(bu + p * blas::kPacket, acc[p]);
}

// t = A·δx over A's pattern (rows 0..2: D + the dt·I block, rows 3..5: D, rows 6..11 dense,
// the feet rows diagonal), each element the dense GEMV's multiply-add chain from 0 minus the
// terms that add ±0. The diagonal products are written as multiply-adds onto 0 so that the
// compiler cannot contract them with the + b that follows.
inline void RobotStateProduct(const LqStage<24, 18>& s, const double* x, double* t) {
  const auto& A = s.A;
  for (int i = 0; i < 3; ++i) t[i] = blas::MulAdd(A(i, i + 3), x[i + 3], blas::MulAdd(A(i, i), x[i], 0.0));
  for (int i = 3; i < 6; ++i) t[i] = blas::MulAdd(A(i, i), x[i], 0.0);
  blas::Gemm<6, 1, 24, false, false, false>(A.data() + 6, 24, x, 24, t + 6, 24);
  for (int i = 12; i < 24; ++i) t[i] = blas::MulAdd(A(i, i), x[i], 0.0);
}

// δx' = (b + A·δx) + bu for a precomputed bu = B·δu: RobotTransition with its B·δu product
// replaced.
inline void RobotTransitionBu(const LqStage<24, 18>& s, const double* x, const double* bu, double* x1) {
  using Eigen::internal::padd;
  using Eigen::internal::ploadu;
  using Eigen::internal::pstoreu;
  alignas(64) double t[24];
  RobotStateProduct(s, x, t);
  for (int i = 0; i < 24; i += blas::kPacket)
    pstoreu(x1 + i,
            padd(padd(ploadu<blas::Packet>(t + i), ploadu<blas::Packet>(s.b.data() + i)), ploadu<blas::Packet>(bu + i)));
}

// δx' = (b + A·δx) + B·δu with A's pattern (RobotStateProduct) and B over the nu free
// columns: every element is the dense GEMVs' multiply-add chain (from 0, columns in order)
// minus the terms that add ±0, so bit-identical to riccati.h's `b; += A·δx; += B·δu`
// (Riccati.RobotForwardPass* checks this).
inline void RobotTransition(const LqStage<24, 18>& s, const double* x, const double* u, double* x1) {
  alignas(64) double bu[24];
  blas::Gemm<24, 1, 18, false, false, false>(s.B.data(), 24, u, 18, bu, 24, s.nu);
  RobotTransitionBu(s, x, bu, x1);  // (b + A·δx) + B·δu: the same sums in the same order
}

// Forward pass from δx_0 for the robot's pattern: fills dx[0..n] and du[0..n). Equals
// RiccatiForward up to the rounding of the triangular solve (RobotInputStep) and of B·δu's
// order (RobotInputStepBu).
inline RiccatiStatus RiccatiForwardRobot(const LqStage<24, 18>* stages, const RobotRiccatiStage* rs, int n,
                                         const Eigen::Matrix<double, 24, 1>& dx0, Eigen::Matrix<double, 24, 1>* dx,
                                         Eigen::Matrix<double, 18, 1>* du) {
  dx[0] = dx0;
  for (int k = 0; k < n; ++k) {
    ACLM_ASSERT(stages[k].nu >= 0 && stages[k].nu <= 18);
    alignas(64) double bu[24];
    RobotInputStepBu(rs[k], stages[k], dx[k].data(), du[k].data(), bu);
    RobotTransitionBu(stages[k], dx[k].data(), bu, dx[k + 1].data());
  }
  if (!std::isfinite(dx[n].sum())) return RiccatiStatus::kNan;
  return RiccatiStatus::kOk;
}

}  // namespace aclm::planning
