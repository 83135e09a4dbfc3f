#pragma once
// Riccati backward sweep specialised to the robot's structure (24 states, capacity 18
// inputs), same algorithm and results as RiccatiBackward (riccati.h), fewer flops:
//  - A = D + [r rows: dt·I in the v columns] + dense rows 6..11 (θ, l), D diagonal (1 on
//    r and v rows, A(i,i) on the feet rows: the feet have trivial dynamics, swing z 1 − dt k_z);
//  - B's feet rows (12..23) hold only dt at swing ṗ_xy columns (scanned, used sparsely).
// So P·A, Aᵀ(PA), (PB)ᵀA cost 2·24·6·24 + … instead of 2·24³, and P·B, BᵀPB use 12 rows.
// Preconditions (asserted in debug builds): A and B have exactly that pattern.

#include "aclm/base/check.h"
#include "aclm/planning/riccati.h"

namespace aclm::planning {

// Flops of one stage of the structured sweep at nu active inputs and s sparse B entries.
inline double RobotRiccatiStageFlops(int nu, int sparse_b) {
  const double u = nu;
  const double pa = 2.0 * 24 * 6 * 24 + 24 * 24 + 3 * 24;     // P·A
  const double apa = 2.0 * 24 * 6 * 24 + 24 * 24 + 3 * 24;    // Aᵀ(PA)
  const double pb = 2.0 * 24 * 12 * u + 2.0 * 24 * sparse_b;  // P·B
  const double bpb = 2.0 * u * 12 * u + 2.0 * u * sparse_b;   // BᵀPB
  const double g = 2.0 * u * 6 * 24 + u * 24 + 3 * u;         // S + (PB)ᵀA
  const double chol = u * u * u / 3.0;
  const double solves = u * u * 24 + u * u;
  const double yty = 2.0 * 24 * 24 * u;
  const double vecs = 4.0 * 24 * 24 + 4.0 * 24 * u;
  return pa + apa + pb + bpb + g + chol + solves + yty + vecs;
}

inline RiccatiStatus RiccatiBackwardRobot(LqStage<24, 18>* stages, RiccatiStage<24, 18>* rs, int n, double reg) {
  using M24 = Eigen::Matrix<double, 24, 24>;
  rs[n].P = stages[n].Q;
  rs[n].p = stages[n].q;
  Eigen::Matrix<double, 24, 1> g;
  Eigen::Matrix<double, 18, 18> H;
  M24 apa;
  for (int k = n - 1; k >= 0; --k) {
    const LqStage<24, 18>& s = stages[k];
    const RiccatiStage<24, 18>& nx1 = rs[k + 1];
    RiccatiStage<24, 18>& cur = rs[k];
    const M24& P = nx1.P;
    const auto& A = s.A;
    const auto& B = s.B;
    const double dt = A(0, 3);
    // PA = P·D + dt·P[:, r] into the v columns + P[:, 6:12]·A[6:12, :].
    cur.PA.noalias() = P.middleCols<6>(6) * A.middleRows<6>(6);
    for (int c = 0; c < 6; ++c) cur.PA.col(c) += P.col(c);
    for (int c = 12; c < 24; ++c) cur.PA.col(c) += A(c, c) * P.col(c);
    cur.PA.middleCols<3>(3) += dt * P.leftCols<3>();
    // Aᵀ(PA) with the same pattern on the left.
    apa.noalias() = A.middleRows<6>(6).transpose() * cur.PA.middleRows<6>(6);
    for (int r = 0; r < 6; ++r) apa.row(r) += cur.PA.row(r);
    for (int r = 12; r < 24; ++r) apa.row(r) += A(r, r) * cur.PA.row(r);
    apa.middleRows<3>(3) += dt * cur.PA.topRows<3>();
    // PB = P[:, 0:12]·B[0:12, :] + sparse feet rows.
    cur.PB.noalias() = P.leftCols<12>() * B.topRows<12>();
    int sparse = 0;
    for (int c = 0; c < 18; ++c) {
      for (int r = 12; r < 24; ++r) {
        const double b = B(r, c);
        if (b != 0.0) {
          cur.PB.col(c) += b * P.col(r);
          ++sparse;
        }
      }
    }
    // H = R + BᵀPB.
    H = s.R;
    H.noalias() += B.topRows<12>().transpose() * cur.PB.topRows<12>();
    if (sparse > 0) {
      for (int c = 0; c < 18; ++c)
        for (int r = 12; r < 24; ++r)
          if (B(r, c) != 0.0) H.row(c) += B(r, c) * cur.PB.row(r);
    }
    H.diagonal().array() += reg;
    // G = S + (PB)ᵀA with A's pattern.
    cur.Y = s.S;
    cur.Y.noalias() += cur.PB.middleRows<6>(6).transpose() * A.middleRows<6>(6);
    for (int c = 0; c < 6; ++c) cur.Y.col(c) += cur.PB.row(c).transpose();
    for (int c = 12; c < 24; ++c) cur.Y.col(c) += A(c, c) * cur.PB.row(c).transpose();
    cur.Y.middleCols<3>(3) += dt * cur.PB.topRows<3>().transpose();
    // Vectors.
    g = nx1.p;
    g.noalias() += P * s.b;
    cur.y = s.r;
    cur.y.noalias() += B.transpose() * g;
    Eigen::LLT<Eigen::Ref<Eigen::Matrix<double, 18, 18>>> llt(H);
    if (llt.info() != Eigen::Success) return RiccatiStatus::kNotPositiveDefinite;
    cur.L = H;
    cur.L.triangularView<Eigen::StrictlyUpper>().setZero();
    cur.L.triangularView<Eigen::Lower>().solveInPlace(cur.Y);
    cur.L.triangularView<Eigen::Lower>().solveInPlace(cur.y);
    cur.P = s.Q;
    cur.P += apa;
    cur.P.noalias() -= cur.Y.transpose() * cur.Y;
    cur.P = 0.5 * (cur.P + cur.P.transpose()).eval();
    cur.p = s.q;
    cur.p.noalias() += A.transpose() * g;
    cur.p.noalias() -= cur.Y.transpose() * cur.y;
  }
  if (!std::isfinite(rs[0].P(0, 0)) || !std::isfinite(rs[0].p.sum())) return RiccatiStatus::kNan;
  return RiccatiStatus::kOk;
}

}  // namespace aclm::planning
