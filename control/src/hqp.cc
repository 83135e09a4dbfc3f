// HQP solver: sequential levels, null-space projection of the equality rows, a primal
// active-set method per level on the piecewise-quadratic level cost (docs/wbc.md).
// No allocation: every matrix is a block of a fixed-capacity workspace member.
#include "aclm/control/hqp.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace aclm::control {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
using Square = HqpWorkspace::Square;
using Vec = HqpWorkspace::Vec;
using RefMat = Eigen::Ref<Eigen::MatrixXd>;
// SolveEqualityLevel's cap on the level's rows (its conditioning estimate is O(m³)).
constexpr int kDirectMaxRows = 16;

// Sequential Householder QR of the rows of `rows` (count × nz, given by row) taken as columns:
// rowsᵀ(kept) = Q1 R. Rows whose part orthogonal to the rows kept so far is below
// tol × (row norm) are dropped (rank-revealing without pivoting). Writes the full orthogonal
// Q (nz × nz; first `rank` columns span the kept rows, the rest their orthogonal complement),
// R (rank × rank) and the kept row indices. V and beta hold the reflectors (scratch).
template <typename Rows>
int RowQr(const Rows& rows, int count, int nz, double tol, Square* Q, Square* R, Square* V,
          Vec* beta, Vec* a, int* kept, bool form_q = true) noexcept {
  int rank = 0;
  for (int i = 0; i < count && rank < nz; ++i) {
    a->head(nz) = rows.row(i).head(nz).transpose();
    const double row_norm = a->head(nz).norm();
    if (!(row_norm > 0.0)) continue;
    for (int j = 0; j < rank; ++j) {
      const int len = nz - j;
      const double d = V->col(j).segment(j, len).dot(a->segment(j, len));
      a->segment(j, len).noalias() -= ((*beta)(j) * d) * V->col(j).segment(j, len);
    }
    const int len = nz - rank;
    const double tail = a->segment(rank, len).norm();
    if (tail <= tol * row_norm) continue;
    // Reflector mapping a[rank:] to alpha e1.
    const double x0 = (*a)(rank);
    const double alpha = x0 >= 0.0 ? -tail : tail;
    V->col(rank).segment(rank, len) = a->segment(rank, len);
    (*V)(rank, rank) -= alpha;
    const double vnorm2 = V->col(rank).segment(rank, len).squaredNorm();
    (*beta)(rank) = vnorm2 > 0.0 ? 2.0 / vnorm2 : 0.0;
    R->col(rank).head(rank) = a->head(rank);
    R->col(rank).segment(rank, nz - rank).setZero();
    (*R)(rank, rank) = alpha;
    kept[rank] = i;
    ++rank;
  }
  if (!form_q) return rank;
  // Q = H_0 H_1 … H_{rank−1} applied to the identity.
  Q->topLeftCorner(nz, nz).setIdentity();
  for (int j = rank - 1; j >= 0; --j) {
    const int len = nz - j;
    for (int col = 0; col < nz; ++col) {
      const double d = V->col(j).segment(j, len).dot(Q->col(col).segment(j, len));
      if (d != 0.0) Q->col(col).segment(j, len).noalias() -= ((*beta)(j) * d) * V->col(j).segment(j, len);
    }
  }
  return rank;
}

// Whether every entry of the m × n block at `data` (column-major, leading dimension ld) is
// finite, by the exponent bits (an integer test: it vectorises, where Eigen's allFinite() with
// its early exit was 8 % of a WBC solve).
bool AllFinite(const double* data, int m, int n, int ld) noexcept {
  constexpr std::uint64_t kExponent = 0x7ff0000000000000ULL;
  std::uint64_t bad = 0;
  for (int c = 0; c < n; ++c) {
    const double* col = data + static_cast<std::ptrdiff_t>(c) * ld;
    for (int i = 0; i < m; ++i) {
      std::uint64_t bits;
      std::memcpy(&bits, col + i, sizeof bits);
      bad |= static_cast<std::uint64_t>((bits & kExponent) == kExponent);
    }
  }
  return bad == 0;
}

// Nonzero column range [lo, hi) of each of the m rows of an m × n block (hi = lo = 0: a zero
// row), found from both ends of the row: cheap for the dense rows, at most n reads for the
// sparse ones.
template <typename Mat>
void RowRanges(const Mat& M, int m, int n, std::int16_t* lo, std::int16_t* hi) noexcept {
  for (int i = 0; i < m; ++i) {
    int a = 0;
    while (a < n && M(i, a) == 0.0) ++a;
    int b = n;
    if (a < n) {
      while (M(i, b - 1) == 0.0) --b;
    } else {
      a = b = 0;
    }
    lo[i] = static_cast<std::int16_t>(a);
    hi[i] = static_cast<std::int16_t>(b);
  }
}

// out (m × nz) ← rows r0 … r0+m−1 of M (their columns 0 … n−1) times Z (n × nz). Rows whose
// nonzero range spans at most half the columns are multiplied on that range alone (the WBC's
// friction, wrench-box, joint-limit, trunk and regularisation rows: 1–9 nonzeros), runs of the
// other rows as one matrix product. Zero entries contribute exact zeros, so only the order of
// the sums differs from the full product.
// With ws->wy_rank = r > 0 (Z = I_{:, r:} − U Yᵀ, nz = n − r) the dense runs are
// M_{:, r:} − (M U) Yᵀ: 2·m·r·(n + nz) flops instead of 2·m·n·nz.
template <typename Mat, typename Out>
void ProjectRows(const Mat& M, int r0, int m, const std::int16_t* lo, const std::int16_t* hi,
                 int n, int nz, HqpWorkspace* ws, Out* out) noexcept {
  const Square& Z = ws->Z;
  const int r = ws->wy_rank;
  const bool wy = r > 0 && nz == n - r;
  int i = 0;
  while (i < m) {
    const int len = hi[r0 + i] - lo[r0 + i];
    if (2 * len > n) {
      int j = i + 1;
      while (j < m && 2 * (hi[r0 + j] - lo[r0 + j]) > n) ++j;
      if (wy) {
        ws->MU.topLeftCorner(j - i, r).noalias() = M.block(r0 + i, 0, j - i, n) * ws->U_wy.topLeftCorner(n, r);
        out->block(i, 0, j - i, nz) = M.block(r0 + i, r, j - i, nz);
        out->block(i, 0, j - i, nz).noalias() -=
            ws->MU.topLeftCorner(j - i, r) * ws->Y_wy.topLeftCorner(nz, r).transpose();
      } else {
        out->block(i, 0, j - i, nz).noalias() = M.block(r0 + i, 0, j - i, n) * Z.topLeftCorner(n, nz);
      }
      i = j;
    } else {
      if (len == 0) {
        out->row(i).head(nz).setZero();
      } else if (len == 1) {
        out->row(i).head(nz) = M(r0 + i, lo[r0 + i]) * Z.row(lo[r0 + i]).head(nz);
      } else {
        out->row(i).head(nz).noalias() =
            M.row(r0 + i).segment(lo[r0 + i], len) * Z.block(lo[r0 + i], 0, len, nz);
      }
      ++i;
    }
  }
}

// Z (n × nz) ← its basis of what the level's QR leaves free: Z Q2, Q = H_0 H_1 … H_{rank−1}
// (reflectors V, β of RowQr), Q2 its last nz − rank columns, written to Z's first columns.
// Three ways, whichever needs fewest flops: Q2 formed explicitly by the reflectors
// (4·nz·(nz−rank)·rank) and one product Z Q2 (2·n·nz·(nz−rank)), which wins where few columns
// are left (the WBC's task level: 19 → 1); or the compact WY form Q = I − V T Vᵀ (T upper
// triangular, LAPACK's dlarft), Z Q2 = Z_{:,rank:} − ((Z V) T) V_{rank:,:}ᵀ: matrix products
// instead of one matrix–vector pass over Z per reflector. With Z = I (nothing frozen yet),
// Z V = V, and the result is kept in factored form too (ws->U_wy = V T, Y_wy = V_{rank:,:}):
// the next update (the WBC's contact level, 37 → 19 in four-foot stance) then forms
// Q2 = I_{:,rank:} − (V T) V_{rank:,:}ᵀ in the nz-space and Z Q2 = [0; Q2] − U_wy (Y_wyᵀ Q2)
// without reading Z. Scratch: ws->HQ2, Hred, Q, H, R.
void ShrinkNullSpace(int n, int nz, int rank, bool z_identity, bool keep_wy, HqpWorkspace* ws) noexcept {
  const Square& V = ws->Znew;
  const Vec& beta = ws->tmp2;
  Square& Z = ws->Z;
  const int keep = nz - rank;
  if (rank == 0 || keep == 0) {
    // Nothing changes / nothing is left to keep (then no later level reads Z).
    if (keep == 0) ws->wy_rank = 0;
    return;
  }
  const int r_wy = ws->wy_rank;
  const bool factored = !z_identity && r_wy > 0 && nz == n - r_wy;
  ws->wy_rank = 0;
  double wy = 2.0 * n * rank * (nz + keep) + 1.0 * n * rank * rank, explicit_q2 = 2.0 * n * nz * keep;
  for (int j = 0; j < rank; ++j) explicit_q2 += 4.0 * (nz - j) * keep;
  if (z_identity) wy -= 2.0 * n * nz * rank;
  const double wy_factored = factored ? 2.0 * nz * rank * keep + 1.0 * nz * rank * rank +
                                            2.0 * r_wy * keep * (nz + n)
                                      : std::numeric_limits<double>::infinity();
  if (explicit_q2 < wy && explicit_q2 < wy_factored) {
    Square& W = ws->HQ2;
    W.topLeftCorner(nz, keep).setZero();
    for (int c = 0; c < keep; ++c) W(rank + c, c) = 1.0;
    for (int j = rank - 1; j >= 0; --j) {
      const int len = nz - j;
      ws->tmp.head(keep).noalias() = W.block(j, 0, len, keep).transpose() * V.col(j).segment(j, len);
      W.block(j, 0, len, keep).noalias() -= (beta(j) * V.col(j).segment(j, len)) * ws->tmp.head(keep).transpose();
    }
    if (z_identity) {
      Z.topLeftCorner(n, keep) = W.topLeftCorner(nz, keep);
    } else {
      ws->H.topLeftCorner(n, keep).noalias() = Z.topLeftCorner(n, nz) * W.topLeftCorner(nz, keep);
      Z.topLeftCorner(n, keep) = ws->H.topLeftCorner(n, keep);
    }
    return;
  }
  // Vc (nz × rank): the reflectors with their zeros above the diagonal (V's are stale there).
  Square& Vc = ws->HQ2;
  Vc.topLeftCorner(nz, rank) = V.topLeftCorner(nz, rank).triangularView<Eigen::Lower>();
  Square& T = ws->R;
  for (int j = 0; j < rank; ++j) {
    if (j > 0) {
      ws->tmp.head(j).noalias() = Vc.block(0, 0, nz, j).transpose() * Vc.col(j).head(nz);
      T.col(j).head(j).noalias() = T.topLeftCorner(j, j).triangularView<Eigen::Upper>() * ws->tmp.head(j);
      T.col(j).head(j) *= -beta(j);
    }
    T(j, j) = beta(j);
  }
  Square& M1 = ws->Hred;
  // With Z = I, V T and Q2 are written where they are kept (U_wy, Z).
  Square& M2 = z_identity ? ws->U_wy : ws->Q;
  Square& P = z_identity ? ws->Z : ws->H;
  if (z_identity || wy_factored <= wy) {
    // Q2 itself (nz × keep), in P.
    M2.topLeftCorner(nz, rank).noalias() = Vc.topLeftCorner(nz, rank) * T.topLeftCorner(rank, rank).triangularView<Eigen::Upper>();
    P.topLeftCorner(nz, keep).setZero();
    for (int c = 0; c < keep; ++c) P(rank + c, c) = 1.0;
    P.topLeftCorner(nz, keep).noalias() -= M2.topLeftCorner(nz, rank) * Vc.block(rank, 0, keep, rank).transpose();
    if (z_identity) {
      ws->Y_wy.topLeftCorner(keep, rank) = Vc.block(rank, 0, keep, rank);
      ws->wy_rank = keep_wy ? rank : 0;
    } else {
      // Z Q2 = [0; Q2] − U_wy (Y_wyᵀ Q2).
      M1.topLeftCorner(r_wy, keep).noalias() = ws->Y_wy.topLeftCorner(nz, r_wy).transpose() * P.topLeftCorner(nz, keep);
      Z.topLeftCorner(r_wy, keep).setZero();
      Z.block(r_wy, 0, nz, keep) = P.topLeftCorner(nz, keep);
      Z.topLeftCorner(n, keep).noalias() -= ws->U_wy.topLeftCorner(n, r_wy) * M1.topLeftCorner(r_wy, keep);
    }
    return;
  }
  M1.topLeftCorner(n, rank).noalias() = Z.topLeftCorner(n, nz) * Vc.topLeftCorner(nz, rank);
  M2.topLeftCorner(n, rank).noalias() = M1.topLeftCorner(n, rank) * T.topLeftCorner(rank, rank).triangularView<Eigen::Upper>();
  P.topLeftCorner(n, keep) = Z.block(0, rank, n, keep);
  P.topLeftCorner(n, keep).noalias() -= M2.topLeftCorner(n, rank) * Vc.block(rank, 0, keep, rank).transpose();
  Z.topLeftCorner(n, keep) = P.topLeftCorner(n, keep);
}

}  // namespace

void HqpProblem::Reset(int num_vars) noexcept {
  n = num_vars;
  levels = 0;
  eq_begin.fill(0);
  ineq_begin.fill(0);
}

bool HqpProblem::BeginLevel() noexcept {
  if (levels >= kHqpMaxLevels) return false;
  eq_begin[levels + 1] = eq_begin[levels];
  ineq_begin[levels + 1] = ineq_begin[levels];
  ++levels;
  return true;
}

int HqpProblem::AddEqRows(int count) noexcept {
  if (levels == 0 || eq_begin[levels] + count > kHqpMaxEqRows) return -1;
  const int first = eq_begin[levels];
  eq_begin[levels] += count;
  A.block(first, 0, count, n).setZero();
  b.segment(first, count).setZero();
  return first;
}

int HqpProblem::AddIneqRows(int count) noexcept {
  if (levels == 0 || ineq_begin[levels] + count > kHqpMaxIneqRows) return -1;
  const int first = ineq_begin[levels];
  ineq_begin[levels] += count;
  C.block(first, 0, count, n).setZero();
  l.segment(first, count).setConstant(-kInf);
  u.segment(first, count).setConstant(kInf);
  return first;
}

namespace {

// Keeps only the working-set entries active at the current point (g_val on the entry's
// bound); returns whether any was dropped. Pinned entries (side 0) are active by definition.
bool KeepActiveWorkingSet(double tol_feas, HqpWorkspace* ws) noexcept {
  int keep = 0;
  for (int i = 0; i < ws->w_count; ++i) {
    const int j = ws->w_row[static_cast<std::size_t>(i)];
    const int side = ws->w_side[static_cast<std::size_t>(i)];
    const double bound = side < 0 ? ws->g_lo(j) : ws->g_hi(j);
    if (side == 0 || std::abs(ws->g_val(j) - bound) <= tol_feas) {
      ws->w_row[static_cast<std::size_t>(keep)] = j;
      ws->w_side[static_cast<std::size_t>(keep)] = side;
      ++keep;
    }
  }
  const bool dropped = keep < ws->w_count;
  ws->w_count = keep;
  if (dropped) ws->qr_count = -1;
  return dropped;
}

void ClearImplied(int mh, HqpWorkspace* ws) noexcept {
  std::fill(ws->implied.begin(), ws->implied.begin() + mh, std::int8_t{0});
  ws->last_added = -1;
}

// The working set's QR after one row joined it (appended last; Q, R factor the others):
// q = Qᵀ e for the new row e, R gains the column [q_{0:r}; α], and one reflector on q's tail
// (α e1) updates Q's last nz − r columns, Q ← Q diag(I, H) — what RowQr computes for that row
// from scratch (Qᵀ e is the row after the earlier reflectors), at O(nz²) instead of a new
// factorisation and Q. A row whose tail is below tol × its norm (dependent), or with no free
// column left, is dropped, as RowQr drops it. Returns the new rank. Scratch: ws->tmp, tmp2.
int AppendWorkingSetRow(int nz, double tol, HqpWorkspace* ws) noexcept {
  const int r = ws->w_count - 1;
  const int j = ws->w_row[static_cast<std::size_t>(r)];
  Vec& e = ws->tmp;
  Vec& q = ws->tmp2;
  if (r == 0) ws->Q.topLeftCorner(nz, nz).setIdentity();  // no factorisation of an empty set
  e.head(nz) = ws->G.row(j).head(nz).transpose();
  const double row_norm = e.head(nz).norm();
  q.head(nz).noalias() = ws->Q.topLeftCorner(nz, nz).transpose() * e.head(nz);
  const int len = nz - r;
  const double tail = len > 0 ? q.segment(r, len).norm() : 0.0;
  if (!(row_norm > 0.0) || len == 0 || tail <= tol * row_norm) {
    ws->w_count = r;
    return r;
  }
  const double alpha = q(r) >= 0.0 ? -tail : tail;
  ws->R.col(r).head(r) = q.head(r);
  ws->R.col(r).segment(r, len).setZero();
  ws->R(r, r) = alpha;
  // Reflector v (in e's storage) with H q_tail = α e1, applied to Q's columns r … nz−1.
  e.head(len) = q.segment(r, len);
  e(0) -= alpha;
  const double vnorm2 = e.head(len).squaredNorm();
  if (vnorm2 > 0.0) {
    const double beta = 2.0 / vnorm2;
    q.head(nz).noalias() = ws->Q.block(0, r, nz, len) * e.head(len);
    ws->Q.block(0, r, nz, len).noalias() -= (beta * q.head(nz)) * e.head(len).transpose();
  }
  return r + 1;
}

// One level's working-set QP: minimise the regime model ½vᵀHv + cᵀv subject to the working
// set as equalities. Writes ws->vhat and ws->mu (per kept working-set entry; dependent
// entries are dropped from the working set). With `refactor` false the QR of the working
// set and the Cholesky factor of the reduced Hessian from the previous call are reused
// (same working set and regime, new linear term: the proximal passes). Returns false if the
// reduced Hessian is not positive definite (numerically).
bool SolveEqp(int nz, bool refactor, const HqpSettings& settings, HqpWorkspace* ws) noexcept {
  if (refactor) {
    const int wc = ws->w_count;
    int rank = 0;
    if (wc > 0 && ws->qr_count == wc) {
      rank = wc;  // Q, R still factor the working set (only the regime changed)
    } else if (wc > 0 && ws->qr_count == wc - 1 && settings.update_factors) {
      rank = AppendWorkingSetRow(nz, settings.rank_tolerance, ws);
      ++ws->qr_updates;
    } else if (wc > 0) {
      for (int i = 0; i < wc; ++i) {
        const int j = ws->w_row[static_cast<std::size_t>(i)];
        ws->E.row(i).head(nz) = ws->G.row(j).head(nz);
      }
      rank = RowQr(ws->E, wc, nz, settings.rank_tolerance, &ws->Q, &ws->R, &ws->Znew,
                   &ws->tmp2, &ws->tmp, ws->kept.data());
      if (rank < wc) {
        for (int i = 0; i < rank; ++i) {
          const int src = ws->kept[static_cast<std::size_t>(i)];
          ws->w_row[static_cast<std::size_t>(i)] = ws->w_row[static_cast<std::size_t>(src)];
          ws->w_side[static_cast<std::size_t>(i)] = ws->w_side[static_cast<std::size_t>(src)];
        }
        ws->w_count = rank;
      }
    }
    ws->qr_count = ws->w_count;
    ws->eqp_rank = rank;
    const int nf = nz - rank;
    if (rank == 0) {
      ws->Hred.topLeftCorner(nz, nz) = ws->H.topLeftCorner(nz, nz);
    } else if (nf > 0) {
      ws->HQ2.topLeftCorner(nz, nf).noalias() =
          ws->H.topLeftCorner(nz, nz) * ws->Q.block(0, rank, nz, nf);
      ws->Hred.topLeftCorner(nf, nf).noalias() =
          ws->Q.block(0, rank, nz, nf).transpose() * ws->HQ2.topLeftCorner(nz, nf);
    }
    if (nf > 0) {
      RefMat hr(ws->Hred.topLeftCorner(nf, nf));
      Eigen::LLT<RefMat> llt(hr);
      if (llt.info() != Eigen::Success) return false;
    }
  }
  const int rank = ws->eqp_rank;
  const int nf = nz - rank;
  // v_p = Q1 R^{-T} e (the working set's rows met exactly).
  if (rank > 0) {
    for (int i = 0; i < rank; ++i) {
      const int j = ws->w_row[static_cast<std::size_t>(i)];
      ws->y(i) = ws->w_side[static_cast<std::size_t>(i)] < 0 ? ws->g_lo(j) : ws->g_hi(j);
    }
    ws->R.topLeftCorner(rank, rank).transpose().triangularView<Eigen::Lower>().solveInPlace(
        ws->y.head(rank));
    ws->vhat.head(nz).noalias() = ws->Q.topLeftCorner(nz, rank) * ws->y.head(rank);
  } else {
    ws->vhat.head(nz).setZero();
  }
  if (nf > 0) {
    // The factor L is in the lower triangle of Hred: solve L Lᵀ y = rhs.
    if (rank == 0) {
      ws->vhat.head(nz) = -ws->c.head(nz);
      ws->Hred.topLeftCorner(nf, nf).triangularView<Eigen::Lower>().solveInPlace(ws->vhat.head(nz));
      ws->Hred.topLeftCorner(nf, nf).transpose().triangularView<Eigen::Upper>().solveInPlace(
          ws->vhat.head(nz));
    } else {
      ws->p.head(nz) = ws->c.head(nz);
      ws->p.head(nz).noalias() += ws->H.topLeftCorner(nz, nz) * ws->vhat.head(nz);
      ws->y.head(nf).noalias() = -(ws->Q.block(0, rank, nz, nf).transpose() * ws->p.head(nz));
      ws->Hred.topLeftCorner(nf, nf).triangularView<Eigen::Lower>().solveInPlace(ws->y.head(nf));
      ws->Hred.topLeftCorner(nf, nf).transpose().triangularView<Eigen::Upper>().solveInPlace(
          ws->y.head(nf));
      ws->vhat.head(nz).noalias() += ws->Q.block(0, rank, nz, nf) * ws->y.head(nf);
    }
  }
  // Multipliers: grad + E_keptᵀ μ = 0  →  μ = −R^{-1} Q1ᵀ grad.
  if (rank > 0) {
    ws->grad.head(nz) = ws->c.head(nz);
    ws->grad.head(nz).noalias() += ws->H.topLeftCorner(nz, nz) * ws->vhat.head(nz);
    ws->mu.head(rank).noalias() = -(ws->Q.topLeftCorner(nz, rank).transpose() * ws->grad.head(nz));
    ws->R.topLeftCorner(rank, rank).triangularView<Eigen::Upper>().solveInPlace(ws->mu.head(rank));
  }
  return true;
}

// The EQP of a level without a working set (no hard rows above it),
//   min_v ½‖B v − t‖² + ½ε‖v − v_c‖²,  B = [A_k Z; S_r] (m = me + nr rows: the level's
//   equality rows and the soft rows of the current regime), t = [r; s_target],
// in the range space of B: v̂ = v_c + Bᵀ K⁻¹ (t − B v_c), K = B Bᵀ + ε I (m × m). The same
// v̂ as SolveEqp's null-space solve with H = Bᵀ B + ε I (push-through identity), from an m × m
// Cholesky factor instead of an nz × nz one (the WBC's contact level: 12–18 rows against
// 31–37 columns). With `refactor` false the factor of the previous call is reused (same
// regime, new v_c: the proximal passes). Requires m < nz (≤ kHqpMaxVars). Allocation-free.
//
// Only for rows that are well independent: K's Cholesky pivots L_ii² are the squared parts of
// row i orthogonal to the rows before it (plus ε); where one is below kRangeSpaceMinPivot ×
// K_ii (a rank-deficient level: K's smallest eigenvalue is then ≈ ε and its inverse amplifies
// round-off by 1/ε) the result is kIllConditioned and the caller takes the null-space path,
// whose error does not grow that way. The WBC's contact level has min L_ii² / K_ii ≈ 0.54.
enum class RangeSpaceResult { kSolved, kIllConditioned, kFailed };
constexpr double kRangeSpaceMinPivot = 1e-4;

RangeSpaceResult SolveRangeSpaceEqp(int nz, int me, int nr, bool refactor, double eps,
                                    bool* kaa_ready, HqpWorkspace* ws) noexcept {
  const int m = me + nr;
  if (refactor) {
    if (!*kaa_ready) {
      ws->Kaa.topLeftCorner(me, me).noalias() =
          ws->At.topLeftCorner(me, nz) * ws->At.topLeftCorner(me, nz).transpose();
      ws->Kaa.topLeftCorner(me, me).diagonal().array() += eps;
      *kaa_ready = true;
    }
    // Lower triangle only (the factorisation reads nothing else).
    ws->K.topLeftCorner(me, me) = ws->Kaa.topLeftCorner(me, me);
    // K's diagonal before the factorisation overwrites it (scratch: tmp).
    ws->tmp.head(me) = ws->Kaa.diagonal().head(me);
    if (nr > 0) {
      ws->K.block(me, 0, nr, me).noalias() =
          ws->Sr.topLeftCorner(nr, nz) * ws->At.topLeftCorner(me, nz).transpose();
      ws->K.block(me, me, nr, nr).noalias() =
          ws->Sr.topLeftCorner(nr, nz) * ws->Sr.topLeftCorner(nr, nz).transpose();
      ws->K.block(me, me, nr, nr).diagonal().array() += eps;
      ws->tmp.segment(me, nr) = ws->K.block(me, me, nr, nr).diagonal();
    }
    if (m > 0) {
      RefMat km(ws->K.topLeftCorner(m, m));
      Eigen::LLT<RefMat> llt(km);
      if (llt.info() != Eigen::Success) return RangeSpaceResult::kIllConditioned;
      for (int i = 0; i < m; ++i) {
        if (!(ws->K(i, i) * ws->K(i, i) >= kRangeSpaceMinPivot * ws->tmp(i))) {
          return RangeSpaceResult::kIllConditioned;
        }
      }
    }
  }
  ws->eqp_rank = 0;
  ws->vhat.head(nz) = ws->vc.head(nz);
  if (m == 0) return RangeSpaceResult::kSolved;
  // y = K⁻¹ (t − B v_c) through the factor L (lower triangle of K).
  ws->y.head(me) = ws->r.head(me);
  ws->y.head(me).noalias() -= ws->At.topLeftCorner(me, nz) * ws->vc.head(nz);
  if (nr > 0) {
    ws->y.segment(me, nr) = ws->sr_target.head(nr);
    ws->y.segment(me, nr).noalias() -= ws->Sr.topLeftCorner(nr, nz) * ws->vc.head(nz);
  }
  ws->K.topLeftCorner(m, m).triangularView<Eigen::Lower>().solveInPlace(ws->y.head(m));
  ws->K.topLeftCorner(m, m).transpose().triangularView<Eigen::Upper>().solveInPlace(ws->y.head(m));
  ws->vhat.head(nz).noalias() += ws->At.topLeftCorner(me, nz).transpose() * ws->y.head(me);
  if (nr > 0) ws->vhat.head(nz).noalias() += ws->Sr.topLeftCorner(nr, nz).transpose() * ws->y.segment(me, nr);
  return RangeSpaceResult::kSolved;
}

// H = H_task + S_rᵀ S_r for the null-space path, H_task = (A_k Z)ᵀ A_k Z + ε I formed on
// first use in the level.
void BuildLevelHessian(int nz, int me, int nr, double eps, bool* h_task_ready,
                       HqpWorkspace* ws) noexcept {
  if (!*h_task_ready) {
    ws->H_task.topLeftCorner(nz, nz).noalias() =
        ws->At.topLeftCorner(me, nz).transpose() * ws->At.topLeftCorner(me, nz);
    ws->H_task.topLeftCorner(nz, nz).diagonal().array() += eps;
    *h_task_ready = true;
  }
  ws->H.topLeftCorner(nz, nz) = ws->H_task.topLeftCorner(nz, nz);
  if (nr > 0) {
    ws->H.topLeftCorner(nz, nz).noalias() +=
        ws->Sr.topLeftCorner(nr, nz).transpose() * ws->Sr.topLeftCorner(nr, nz);
  }
}

// φ'(α) of the level cost along p (convex piecewise linear in α).
double LineDerivative(double alpha, double a_task, double b_task, int ms,
                      const HqpWorkspace& ws) noexcept {
  double d = a_task + alpha * b_task;
  for (int i = 0; i < ms; ++i) {
    const double di = ws.s_dir(i);
    if (di == 0.0) continue;
    const double val = ws.s_val(i) + alpha * di;
    if (val > ws.s_hi(i)) {
      d += di * (val - ws.s_hi(i));
    } else if (val < ws.s_lo(i)) {
      d += di * (val - ws.s_lo(i));
    }
  }
  return d;
}

// Exact minimiser of the convex piecewise quadratic φ on [0, alpha_max].
double LineSearch(double alpha_max, double a_task, double b_task, int ms,
                  HqpWorkspace* ws) noexcept {
  if (LineDerivative(alpha_max, a_task, b_task, ms, *ws) <= 0.0) return alpha_max;
  int nb = 0;
  for (int i = 0; i < ms; ++i) {
    const double di = ws->s_dir(i);
    if (di == 0.0) continue;
    const double t_hi = (ws->s_hi(i) - ws->s_val(i)) / di;
    const double t_lo = (ws->s_lo(i) - ws->s_val(i)) / di;
    if (t_hi > 0.0 && t_hi < alpha_max) ws->breaks(nb++) = t_hi;
    if (t_lo > 0.0 && t_lo < alpha_max) ws->breaks(nb++) = t_lo;
  }
  std::sort(ws->breaks.data(), ws->breaks.data() + nb);
  double lo = 0.0;
  double d_lo = LineDerivative(0.0, a_task, b_task, ms, *ws);
  for (int k = 0; k <= nb; ++k) {
    const double hi = k < nb ? ws->breaks(k) : alpha_max;
    const double d_hi = LineDerivative(hi, a_task, b_task, ms, *ws);
    if (d_hi >= 0.0) {
      // φ' is linear on [lo, hi]: interpolate its root.
      if (d_hi - d_lo <= 0.0) return lo;
      return lo + (hi - lo) * (-d_lo) / (d_hi - d_lo);
    }
    lo = hi;
    d_lo = d_hi;
  }
  return alpha_max;
}

// A level with equality rows only and no hard rows above it (the WBC's level 0, the
// floating-base equations of motion): its optimum is the minimum-norm least-squares v, which
// the active-set path reaches as the limit of its proximal passes. Here it comes straight from
// the rank-revealing QR that freezes the level anyway (A_k Z)ᵀ = Q1 R: with every row kept,
// A_k Z v = r is consistent and v = Q1 R^{-T} r. Only taken where it agrees with the passes to
// round-off: every row kept, and the bias factor ρ = ε / (σ_min² + ε) of the Tikhonov term
// after refinements + 1 passes below 1e-14 (σ_min bounded below by 1 / ‖R^{-1}‖_F). Otherwise
// returns false with nothing changed but scratch. On success V, β of the QR are in ws->Znew,
// ws->tmp2 for ShrinkNullSpace and ws->eqp_rank holds the rank.
bool SolveEqualityLevel(const HqpProblem& pb, int k, bool z_identity, int nz,
                        const HqpSettings& settings, HqpWorkspace* ws) noexcept {
  const int n = pb.n;
  const int e0 = pb.eq_begin[static_cast<std::size_t>(k)];
  const int me = pb.EqRows(k);
  if (me > nz || me > kDirectMaxRows) return false;
  if (z_identity) {
    ws->At.topLeftCorner(me, nz) = pb.A.block(e0, 0, me, nz);
  } else {
    ProjectRows(pb.A, e0, me, ws->a_lo.data(), ws->a_hi.data(), n, nz, ws, &ws->At);
  }
  const int rank = RowQr(ws->At, me, nz, settings.rank_tolerance, &ws->Q, &ws->R, &ws->Znew,
                         &ws->tmp2, &ws->tmp, ws->kept.data(), /*form_q=*/false);
  if (rank < me) return false;
  double scale = 1.0;
  for (int i = 0; i < nz; ++i) scale = std::max(scale, ws->At.col(i).head(me).squaredNorm());
  const double eps = settings.regularization * scale;
  if (eps > 0.0) {
    // ‖R^{-1}‖_F² column by column of R^{-T} (lower triangular solves of unit vectors).
    double inv_f2 = 0.0;
    for (int j = 0; j < me; ++j) {
      ws->y.head(me).setZero();
      ws->y(j) = 1.0;
      ws->R.topLeftCorner(me, me).transpose().triangularView<Eigen::Lower>().solveInPlace(
          ws->y.head(me));
      inv_f2 += ws->y.head(me).squaredNorm();
    }
    if (!(inv_f2 > 0.0) || !std::isfinite(inv_f2)) return false;
    const double sigma2 = 1.0 / inv_f2;
    const double rho = eps / (sigma2 + eps);
    if (std::pow(rho, settings.refinements + 1) > 1e-14) return false;
  }
  // r = b − A x; w = R^{-T} r; v = H_0 … H_{rank−1} [w; 0].
  ws->r.head(me) = pb.b.segment(e0, me);
  ws->r.head(me).noalias() -= pb.A.block(e0, 0, me, n) * ws->x.head(n);
  ws->v.head(nz).setZero();
  ws->v.head(me) = ws->r.head(me);
  ws->R.topLeftCorner(me, me).transpose().triangularView<Eigen::Lower>().solveInPlace(ws->v.head(me));
  for (int j = rank - 1; j >= 0; --j) {
    const int len = nz - j;
    const double d = ws->Znew.col(j).segment(j, len).dot(ws->v.segment(j, len));
    ws->v.segment(j, len).noalias() -= (ws->tmp2(j) * d) * ws->Znew.col(j).segment(j, len);
  }
  ws->eqp_rank = rank;
  return true;
}

// The 1-D level of SolveHqp (nz = 1, no soft rows): ws->G, g_lo, g_hi, At, c_task set up.
// Writes ws->v(0), the working set (the bound's row where v ends on one) and the iteration
// counts; returns false, with nothing written, where a pinned hard row has a nonzero
// coefficient.
bool SolveOneDimensionalLevel(int me, int mh, double eps, const HqpSettings& settings,
                              int* total_iterations, int* level_iterations, HqpStatus* status,
                              HqpWorkspace* ws) noexcept {
  double lo = -kInf, hi = kInf;
  int lo_row = -1, hi_row = -1, lo_side = 0, hi_side = 0;
  for (int j = 0; j < mh; ++j) {
    const double gj = ws->G(j, 0);
    if (gj == 0.0) continue;
    if (ws->g_hi(j) - ws->g_lo(j) <= settings.feasibility_tolerance) return false;
    // g_lo ≤ G_j v ≤ g_hi, with g_lo ≤ 0 ≤ g_hi (v = 0 feasible).
    const double a = (gj > 0.0 ? ws->g_lo(j) : ws->g_hi(j)) / gj;
    const double b = (gj > 0.0 ? ws->g_hi(j) : ws->g_lo(j)) / gj;
    if (a > lo) {
      lo = a;
      lo_row = j;
      lo_side = gj > 0.0 ? -1 : +1;
    }
    if (b < hi) {
      hi = b;
      hi_row = j;
      hi_side = gj > 0.0 ? +1 : -1;
    }
  }
  const double h = ws->At.col(0).head(me).squaredNorm() + eps;
  double v = 0.0, u = 0.0;
  for (int pass = 0; pass <= settings.refinements; ++pass) {
    if (*total_iterations >= settings.max_iterations) {
      *status = HqpStatus::kIterationLimit;
      break;
    }
    ++*total_iterations;
    ++*level_iterations;
    u = -(ws->c_task(0) - eps * v) / h;  // v_c = the previous pass's v (0 in pass 0)
    v = std::clamp(u, std::min(lo, 0.0), std::max(hi, 0.0));
  }
  ws->v(0) = v;
  ws->w_count = 0;
  if (u > hi && hi_row >= 0) {
    ws->w_row[0] = hi_row;
    ws->w_side[0] = hi_side;
    ws->w_count = 1;
  } else if (u < lo && lo_row >= 0) {
    ws->w_row[0] = lo_row;
    ws->w_side[0] = lo_side;
    ws->w_count = 1;
  }
  return true;
}

}  // namespace

void HqpWorkspace::RemapWarmStart(const HqpProblem& pb, const int* var_from,
                                  const int* ineq_from) noexcept {
  if (!have_previous || pb.levels != prev_levels || pb.n <= 0 || pb.n > kHqpMaxVars) {
    have_previous = false;
    return;
  }
  const int n_old = previous_n;
  // Variables: x_prev and every level's x, through scratch (tmp).
  auto remap = [&](auto&& col) {
    tmp.head(n_old) = col.head(n_old);
    for (int j = 0; j < pb.n; ++j) {
      const int from = var_from[j];
      col(j) = from >= 0 && from < n_old ? tmp(from) : std::numeric_limits<double>::quiet_NaN();
    }
  };
  remap(x_prev);
  for (int k = 0; k < pb.levels; ++k) remap(x_level_prev.col(k));
  // Rows: old → new (−1: gone).
  std::array<int, kHqpMaxIneqRows> to_new;
  to_new.fill(-1);
  const int mi_new = pb.TotalIneqRows();
  const int mi_old = prev_ineq_begin[static_cast<std::size_t>(prev_levels)];
  for (int i = 0; i < mi_new; ++i) {
    const int from = ineq_from[i];
    if (from >= 0 && from < mi_old) to_new[static_cast<std::size_t>(from)] = i;
  }
  for (int k = 0; k < pb.levels; ++k) {
    const std::size_t ks = static_cast<std::size_t>(k);
    int keep = 0;
    for (int i = 0; i < prev_w_count[ks]; ++i) {
      const int row = prev_w_row[ks][static_cast<std::size_t>(i)];
      const int mapped = row >= 0 && row < mi_old ? to_new[static_cast<std::size_t>(row)] : -1;
      if (mapped < 0) continue;
      prev_w_row[ks][static_cast<std::size_t>(keep)] = mapped;
      prev_w_side[ks][static_cast<std::size_t>(keep)] = prev_w_side[ks][static_cast<std::size_t>(i)];
      ++keep;
    }
    prev_w_count[ks] = keep;
    // Regime guesses, level-local indices; rows of another level do not carry over.
    const int old_begin = prev_ineq_begin[ks], old_end = prev_ineq_begin[ks + 1];
    const int new_begin = pb.ineq_begin[ks], ms_new = pb.IneqRows(k);
    if (prev_ms[ks] != old_end - old_begin) {
      prev_ms[ks] = -1;
      continue;
    }
    std::array<std::int8_t, kHqpMaxIneqRows>& guess = prev_regime[ks];
    std::array<std::int8_t, kHqpMaxIneqRows> old_guess = guess;
    for (int i = 0; i < ms_new; ++i) {
      const int from = ineq_from[new_begin + i];
      guess[static_cast<std::size_t>(i)] =
          from >= old_begin && from < old_end ? old_guess[static_cast<std::size_t>(from - old_begin)] : std::int8_t{0};
    }
    prev_ms[ks] = ms_new;
  }
  for (int k = 0; k <= pb.levels; ++k) prev_ineq_begin[static_cast<std::size_t>(k)] = pb.ineq_begin[static_cast<std::size_t>(k)];
  previous_n = pb.n;
}

HqpStatus SolveHqp(const HqpProblem& pb, const HqpSettings& settings, HqpWorkspace* ws,
                   HqpSolution* sol) noexcept {
  const int n = pb.n;
  sol->n = n;
  sol->iterations = 0;
  sol->status = HqpStatus::kOk;
  for (HqpLevelInfo& li : sol->level) li = HqpLevelInfo{};
  sol->x.setZero();
  // Validate.
  if (n <= 0 || n > kHqpMaxVars || pb.levels < 0 || pb.levels > kHqpMaxLevels ||
      pb.eq_begin[0] != 0 || pb.ineq_begin[0] != 0) {
    sol->status = HqpStatus::kInvalidProblem;
    return sol->status;
  }
  for (int k = 0; k < pb.levels; ++k) {
    if (pb.eq_begin[k + 1] < pb.eq_begin[k] || pb.ineq_begin[k + 1] < pb.ineq_begin[k] ||
        pb.eq_begin[k + 1] > kHqpMaxEqRows || pb.ineq_begin[k + 1] > kHqpMaxIneqRows) {
      sol->status = HqpStatus::kInvalidProblem;
      return sol->status;
    }
  }
  const int me_all = pb.TotalEqRows();
  const int mi_all = pb.TotalIneqRows();
  if (!AllFinite(pb.A.data(), me_all, n, kHqpMaxEqRows) || !AllFinite(pb.b.data(), me_all, 1, kHqpMaxEqRows) ||
      !AllFinite(pb.C.data(), mi_all, n, kHqpMaxIneqRows)) {
    sol->status = HqpStatus::kNonFinite;
    return sol->status;
  }
  for (int i = 0; i < mi_all; ++i) {
    if (std::isnan(pb.l(i)) || std::isnan(pb.u(i)) || pb.l(i) > pb.u(i) ||
        pb.l(i) == kInf || pb.u(i) == -kInf) {
      sol->status = HqpStatus::kInvalidProblem;
      return sol->status;
    }
  }

  RowRanges(pb.A, me_all, n, ws->a_lo.data(), ws->a_hi.data());
  RowRanges(pb.C, mi_all, n, ws->c_lo.data(), ws->c_hi.data());
  for (int i = 0; i < mi_all; ++i) {
    const int lo = ws->c_lo[static_cast<std::size_t>(i)], len = ws->c_hi[static_cast<std::size_t>(i)] - lo;
    ws->c_norm(i) = len > 0 ? pb.C.row(i).segment(lo, len).cwiseAbs().maxCoeff() : 0.0;
  }

  const bool warm = settings.warm_start && ws->have_previous && ws->previous_n == n;
  ws->x.head(n).setZero();
  ws->Z.topLeftCorner(n, n).setIdentity();
  ws->wy_rank = 0;
  int nz = n;
  bool z_identity = true;  // Z = I (no level has frozen anything yet)
  HqpStatus status = HqpStatus::kOk;

  for (int k = 0; k < pb.levels; ++k) {
    const int e0 = pb.eq_begin[k];
    const int me = pb.EqRows(k);
    const int i0 = pb.ineq_begin[k];
    const int ms = pb.IneqRows(k);
    const int mh = i0;  // hard rows: every inequality row of the levels above
    HqpLevelInfo& info = sol->level[static_cast<std::size_t>(k)];
    info.free_dims = nz;
    ws->w_count = 0;
    ws->qr_count = -1;

    bool frozen = false;  // A_k Z factorised already (SolveEqualityLevel)
    bool solved_iteratively = false;  // the active-set path ran (ws->regime is this level's)
    if (nz > 0 && me > 0 && ms == 0 && mh == 0 && status == HqpStatus::kOk &&
        sol->iterations < settings.max_iterations &&
        SolveEqualityLevel(pb, k, z_identity, nz, settings, ws)) {
      // Counted as one iteration: the cap and the diagnostics see the level was solved.
      ++sol->iterations;
      ++info.iterations;
      if (z_identity) {
        ws->x.head(n) += ws->v.head(n);  // Z = I
      } else {
        ws->x.head(n).noalias() += ws->Z.topLeftCorner(n, nz) * ws->v.head(nz);
      }
      frozen = true;
    } else if (nz > 0 && (me > 0 || ms > 0) && status == HqpStatus::kOk) {
      solved_iteratively = true;
      // Level data in null-space coordinates.
      ProjectRows(pb.A, e0, me, ws->a_lo.data(), ws->a_hi.data(), n, nz, ws, &ws->At);
      ws->r.head(me) = pb.b.segment(e0, me);
      ws->r.head(me).noalias() -= pb.A.block(e0, 0, me, n) * ws->x.head(n);
      ProjectRows(pb.C, i0, ms, ws->c_lo.data(), ws->c_hi.data(), n, nz, ws, &ws->S);
      ws->s_val.head(ms).noalias() = pb.C.block(i0, 0, ms, n) * ws->x.head(n);
      ws->s_lo.head(ms) = pb.l.segment(i0, ms) - ws->s_val.head(ms);
      ws->s_hi.head(ms) = pb.u.segment(i0, ms) - ws->s_val.head(ms);
      if (mh > 0) {
        ProjectRows(pb.C, 0, mh, ws->c_lo.data(), ws->c_hi.data(), n, nz, ws, &ws->G);
        // Row scales for the ratio test (fixed during the level).
        ws->g_norm.head(mh) = ws->G.topLeftCorner(mh, nz).cwiseAbs().rowwise().maxCoeff();
        // A hard row whose part in the remaining freedom is round-off (‖C_j Z‖ ≤ rank_tolerance
        // × ‖C_j‖: C_j lies in the span of the frozen rows, so the levels above fix its value)
        // is exactly zero here: no v moves it. Kept at its round-off (1e-17 … 1e-16 in the WBC's
        // last level, whose free dimension is the stance feet's internal force, for the joint
        // acceleration rows) it was a working-set equality G_j v = g with a huge or arbitrary
        // solution, which the path then declared optimal: the level's answer froze where the
        // start point was (docs/wbc.md "Tried and reverted").
        for (int j = 0; j < mh; ++j) {
          if (ws->g_norm(j) <= settings.rank_tolerance * ws->c_norm(j)) {
            ws->G.row(j).head(nz).setZero();
            ws->g_norm(j) = 0.0;
          }
        }
        ws->g_val.head(mh).noalias() = pb.C.topLeftCorner(mh, n) * ws->x.head(n);
        for (int j = 0; j < mh; ++j) {
          // v = 0 is feasible by construction; clamp round-off so that it stays so.
          ws->g_lo(j) = std::min(ws->hard_lo(j) - ws->g_val(j), 0.0);
          ws->g_hi(j) = std::max(ws->hard_hi(j) - ws->g_val(j), 0.0);
        }
      }
      // A level with no hard rows above it has no working set: its EQPs are solved in the
      // range space of the level's rows while they are fewer than nz (SolveRangeSpaceEqp),
      // and H_task is formed only if a regime needs the null-space path.
      bool range_ok = mh == 0 && settings.range_space;
      bool h_task_ready = false, kaa_ready = false, rs_mode = false;
      double scale = 1.0;
      if (range_ok) {
        for (int i = 0; i < nz; ++i) scale = std::max(scale, ws->At.col(i).head(me).squaredNorm());
      } else {
        ws->H_task.topLeftCorner(nz, nz).noalias() =
            ws->At.topLeftCorner(me, nz).transpose() * ws->At.topLeftCorner(me, nz);
        for (int i = 0; i < nz; ++i) scale = std::max(scale, ws->H_task(i, i));
      }
      for (int i = 0; i < nz; ++i) scale = std::max(scale, ws->S.col(i).head(ms).squaredNorm());
      const double eps = settings.regularization * scale;
      if (!range_ok) {
        ws->H_task.topLeftCorner(nz, nz).diagonal().array() += eps;
        h_task_ready = true;
      }
      ws->c_task.head(nz).noalias() = -(ws->At.topLeftCorner(me, nz).transpose() * ws->r.head(me));
      const double tol_feas = settings.feasibility_tolerance;

      // One free dimension and no soft rows (the WBC's last level in a trot): each proximal
      // pass minimises ½ h v² + (c_task − ε v_c) v, h = ‖A_k Z‖² + ε, over the interval the
      // hard rows leave, so its minimiser is clamp(−(c_task − ε v_c) / h, lo, hi): the point the
      // active-set passes reach, without their iterations (one counted per pass). Not taken
      // where a pinned hard row constrains v (the active set then picks among bounds equal to
      // within the feasibility tolerance, so this would not be the same answer).
      const bool one_dimensional = settings.one_dimensional && nz == 1 && ms == 0 && SolveOneDimensionalLevel(
          me, mh, eps, settings, &sol->iterations, &info.iterations, &status, ws);
      info.one_dimensional = one_dimensional;
      if (!one_dimensional) {
        // Start point: towards the previous solve's x after this level, as far as the hard
        // rows allow. (Not its final x: the lower levels move x along this level's flat
        // directions, away from the point this level's ε term picks, the one nearest to
        // x_{k−1}; starting there cost long steps back across the soft rows' kinks.)
        ws->v.head(nz).setZero();
        if (warm) {
          for (int j = 0; j < n; ++j) {
            // NaN: a variable new since the previous solve (RemapWarmStart) stays where it is.
            const double target = ws->x_level_prev(j, k);
            ws->tmp(j) = std::isnan(target) ? 0.0 : target - ws->x(j);
          }
          ws->p.head(nz).noalias() = ws->Z.topLeftCorner(n, nz).transpose() * ws->tmp.head(n);
          double alpha = 1.0;
          if (mh > 0) {
            ws->g_dir.head(mh).noalias() = ws->G.topLeftCorner(mh, nz) * ws->p.head(nz);
            for (int j = 0; j < mh; ++j) {
              const double gd = ws->g_dir(j);
              if (gd > 0.0) alpha = std::min(alpha, ws->g_hi(j) / gd);
              if (gd < 0.0) alpha = std::min(alpha, ws->g_lo(j) / gd);
            }
          }
          alpha = std::max(alpha, 0.0);
          ws->v.head(nz) = alpha * ws->p.head(nz);
          const int pc = ws->prev_w_count[static_cast<std::size_t>(k)];
          for (int i = 0; i < pc && ws->w_count < nz; ++i) {
            const int row = ws->prev_w_row[static_cast<std::size_t>(k)][static_cast<std::size_t>(i)];
            if (row < 0 || row >= mh || ws->g_norm(row) == 0.0) continue;
            const int side = ws->prev_w_side[static_cast<std::size_t>(k)][static_cast<std::size_t>(i)];
            // A row pinned in the previous solve (side 0) but not in this one is no guess for
            // either bound: as an equality at its upper bound it was never dropped (pinned
            // entries have no multiplier test and count as active), however wrong.
            if (side == 0 && ws->g_hi(row) - ws->g_lo(row) > tol_feas) continue;
            ws->w_row[static_cast<std::size_t>(ws->w_count)] = row;
            ws->w_side[static_cast<std::size_t>(ws->w_count)] = side;
            ++ws->w_count;
          }
        }
        // Pinned hard rows (violated at their own level) join the working set as equalities
        // (if not already there; RowQr drops the dependent ones).
        for (int j = 0; j < mh && ws->w_count < kHqpMaxIneqRows; ++j) {
          if (ws->hard_hi(j) - ws->hard_lo(j) > tol_feas || ws->g_norm(j) == 0.0) continue;
          bool present = false;
          for (int i = 0; i < ws->w_count; ++i) {
            if (ws->w_row[static_cast<std::size_t>(i)] == j) present = true;
          }
          if (present) continue;
          ws->w_row[static_cast<std::size_t>(ws->w_count)] = j;
          ws->w_side[static_cast<std::size_t>(ws->w_count)] = 0;
          ++ws->w_count;
        }
        ws->s_val.head(ms).noalias() = ws->S.topLeftCorner(ms, nz) * ws->v.head(nz);
        if (mh > 0) ws->g_val.head(mh).noalias() = ws->G.topLeftCorner(mh, nz) * ws->v.head(nz);
        for (int i = 0; i < ws->w_count; ++i) {
          const int j = ws->w_row[static_cast<std::size_t>(i)];
          if (ws->g_hi(j) - ws->g_lo(j) <= tol_feas) ws->w_side[static_cast<std::size_t>(i)] = 0;
        }

        // Proximal passes: pass 0 centres the Tikhonov term at v_c = 0 (the higher levels'
        // solution), each further pass at the previous optimum, removing the ε bias. Within a
        // pass the objective F(v) = f(v) + ½ε‖v − v_c‖² is fixed, so every accepted step
        // decreases it (exact line search) and the method terminates.
        ws->vc.head(nz).setZero();
        bool refactor = true;
        bool guess_regime = warm && ms > 0 && ws->prev_ms[static_cast<std::size_t>(k)] == ms;
        for (int pass = 0; pass <= settings.refinements && status == HqpStatus::kOk; ++pass) {
          if (pass > 0) ws->vc.head(nz) = ws->v.head(nz);
          int stalls = 0;
          bool full_step = false;  // the last step reached v̂ with nothing blocking
          ClearImplied(mh, ws);
          for (;;) {
            if (sol->iterations >= settings.max_iterations) {
              status = HqpStatus::kIterationLimit;
              break;
            }
            ++sol->iterations;
            ++info.iterations;
            // Regime of the soft rows at v (rows on their bound count as violated: at a kink
            // the model then carries the row, and its gradient equals the true one).
            bool regime_changed = false;
            int nr = 0;
            // The warm start's regime guess (first iteration only): rows that ended the
            // previous solve in the model join it now, instead of one per iteration as the
            // steps reach them.
            const bool guessing = guess_regime;
            guess_regime = false;
            bool guessed = false;
            for (int i = 0; i < ms; ++i) {
              const double tol_i = 1e-12 * (1.0 + std::abs(ws->s_val(i)));
              std::int8_t side = 0;
              if (ws->s_val(i) >= ws->s_hi(i) - tol_i) {
                side = 1;
              } else if (ws->s_val(i) <= ws->s_lo(i) + tol_i) {
                side = -1;
              } else if (guessing) {
                const std::int8_t g = ws->prev_regime[static_cast<std::size_t>(k)][static_cast<std::size_t>(i)];
                if (g > 0 && std::isfinite(ws->s_hi(i))) side = 1;
                if (g < 0 && std::isfinite(ws->s_lo(i))) side = -1;
                if (side != 0) guessed = true;
              }
              if (ws->regime[static_cast<std::size_t>(i)] != side) regime_changed = true;
              ws->regime[static_cast<std::size_t>(i)] = side;
              if (side != 0) ++nr;
            }
            if (regime_changed || refactor) {
              ws->c_soft.head(nz).setZero();
              int row = 0;
              for (int i = 0; i < ms; ++i) {
                const std::int8_t side = ws->regime[static_cast<std::size_t>(i)];
                if (side == 0) continue;
                ws->Sr.row(row).head(nz) = ws->S.row(i).head(nz);
                ws->sr_target(row) = side > 0 ? ws->s_hi(i) : ws->s_lo(i);
                ++row;
              }
              rs_mode = range_ok && me + nr < nz;
              if (!rs_mode) BuildLevelHessian(nz, me, nr, eps, &h_task_ready, ws);
              if (nr > 0) {
                ws->c_soft.head(nz).noalias() =
                    -(ws->Sr.topLeftCorner(nr, nz).transpose() * ws->sr_target.head(nr));
              }
              refactor = true;
            }
            // After a full step with the same regime and working set, v = v̂ is the EQP's
            // solution already (and μ its multipliers): go straight to the KKT check.
            const bool skip_solve = full_step && !regime_changed && !refactor;
            full_step = false;
            if (skip_solve) {
              ws->p.head(nz).setZero();
            } else {
              ws->c.head(nz) = ws->c_task.head(nz) + ws->c_soft.head(nz) - eps * ws->vc.head(nz);
              const int w_before = ws->w_count;
              bool solved = true;
              if (rs_mode) {
                const RangeSpaceResult rs = SolveRangeSpaceEqp(nz, me, nr, refactor, eps, &kaa_ready, ws);
                info.range_space = rs == RangeSpaceResult::kSolved;
                if (rs == RangeSpaceResult::kIllConditioned) {
                  // Rows (nearly) dependent: the null-space path for the rest of the level.
                  range_ok = false;
                  rs_mode = false;
                  BuildLevelHessian(nz, me, nr, eps, &h_task_ready, ws);
                  refactor = true;
                }
                solved = rs != RangeSpaceResult::kFailed;
              }
              if (solved && !rs_mode) solved = SolveEqp(nz, refactor, settings, ws);
              if (!solved) {
                status = HqpStatus::kNonFinite;
                break;
              }
              refactor = ws->w_count != w_before;  // dependent entries dropped: refactor next time
              if (ws->last_added >= 0) {
                bool kept_it = false;
                for (int i = 0; i < ws->w_count; ++i) {
                  if (ws->w_row[static_cast<std::size_t>(i)] == ws->last_added) kept_it = true;
                }
                if (!kept_it) ws->implied[static_cast<std::size_t>(ws->last_added)] = 1;
                ws->last_added = -1;
              }
              ws->p.head(nz) = ws->vhat.head(nz) - ws->v.head(nz);
            }
            const double pnorm = ws->p.head(nz).lpNorm<Eigen::Infinity>();
            const double vscale = 1.0 + ws->vhat.head(nz).lpNorm<Eigen::Infinity>();
            bool stationary = !(pnorm > 1e-13 * vscale);
            if (guessed && stationary) {
              // v is optimal for the guessed model, whose extra rows are not active at v: the
              // true regime decides (next iteration).
              refactor = true;
              continue;
            }
            double a_task = 0.0, b_task = 0.0;
            if (!stationary) {
              if (!h_task_ready) {
                // H_task = A_k Zᵀ A_k Z + ε I through A_k Z p and A_k Z v (me rows, not nz).
                ws->r_p.head(me).noalias() = ws->At.topLeftCorner(me, nz) * ws->p.head(nz);
                ws->r_v.head(me).noalias() = ws->At.topLeftCorner(me, nz) * ws->v.head(nz);
                b_task = ws->r_p.head(me).squaredNorm() + eps * ws->p.head(nz).squaredNorm();
                a_task = ws->r_v.head(me).dot(ws->r_p.head(me)) + eps * ws->v.head(nz).dot(ws->p.head(nz)) +
                         (ws->c_task.head(nz) - eps * ws->vc.head(nz)).dot(ws->p.head(nz));
              } else {
                ws->tmp.head(nz).noalias() = ws->H_task.topLeftCorner(nz, nz) * ws->p.head(nz);
                b_task = ws->p.head(nz).dot(ws->tmp.head(nz));
                a_task = ws->v.head(nz).dot(ws->tmp.head(nz)) +
                         (ws->c_task.head(nz) - eps * ws->vc.head(nz)).dot(ws->p.head(nz));
              }
              ws->s_dir.head(ms).noalias() = ws->S.topLeftCorner(ms, nz) * ws->p.head(nz);
              const double d0 = LineDerivative(0.0, a_task, b_task, ms, *ws);
              if (!(d0 < 0.0) && guessed) {
                // The guessed model's step does not descend: drop the guess.
                refactor = true;
                continue;
              }
              if (!(d0 < 0.0)) {
                // Not a descent direction: working-set entries not yet active at v (warm
                // start) pull the wrong way; drop them. Otherwise p is round-off.
                if (KeepActiveWorkingSet(tol_feas, ws)) {
                  ClearImplied(mh, ws);
                  refactor = true;
                  continue;
                }
                stationary = true;
              }
            }
            if (stationary) {
              // KKT point of the working set: check the multipliers' signs.
              const double mtol =
                  settings.multiplier_tolerance * (1.0 + ws->c.head(nz).lpNorm<Eigen::Infinity>());
              int worst = -1;
              double worst_val = -mtol;
              for (int i = 0; i < ws->w_count; ++i) {
                const int side = ws->w_side[static_cast<std::size_t>(i)];
                if (side == 0) continue;
                const double signed_mu = side * ws->mu(i);
                if (signed_mu < worst_val) {
                  worst_val = signed_mu;
                  worst = i;
                }
              }
              if (worst < 0) break;  // optimal for this pass
              ws->qr_count = -1;  // (the factors of a shorter working set are not kept)
            for (int i = worst; i + 1 < ws->w_count; ++i) {
                ws->w_row[static_cast<std::size_t>(i)] = ws->w_row[static_cast<std::size_t>(i + 1)];
                ws->w_side[static_cast<std::size_t>(i)] = ws->w_side[static_cast<std::size_t>(i + 1)];
              }
              --ws->w_count;
              ClearImplied(mh, ws);
              refactor = true;
              continue;
            }
            // Ratio test over the hard rows outside the working set.
            double alpha_block = kInf;
            int block_row = -1, block_side = 0;
            if (mh > 0) {
              for (int j = 0; j < mh; ++j) ws->in_w[static_cast<std::size_t>(j)] = 0;
              for (int i = 0; i < ws->w_count; ++i) ws->in_w[static_cast<std::size_t>(ws->w_row[static_cast<std::size_t>(i)])] = 1;
              ws->g_dir.head(mh).noalias() = ws->G.topLeftCorner(mh, nz) * ws->p.head(nz);
              for (int j = 0; j < mh; ++j) {
                if (ws->in_w[static_cast<std::size_t>(j)] != 0) continue;
                if (ws->implied[static_cast<std::size_t>(j)] != 0) continue;
                // Pinned rows are all put in W at the level start; those the QR dropped are
                // implied by the kept ones.
                if (ws->g_hi(j) - ws->g_lo(j) <= tol_feas) continue;
                const double gd = ws->g_dir(j);
                const double gscale = 1e-13 * ws->g_norm(j) * pnorm;
                if (gd > gscale) {
                  const double t = std::max(0.0, (ws->g_hi(j) - ws->g_val(j)) / gd);
                  if (t < alpha_block) {
                    alpha_block = t;
                    block_row = j;
                    block_side = +1;
                  }
                } else if (gd < -gscale) {
                  const double t = std::max(0.0, (ws->g_lo(j) - ws->g_val(j)) / gd);
                  if (t < alpha_block) {
                    alpha_block = t;
                    block_row = j;
                    block_side = -1;
                  }
                }
              }
            }
            const double alpha_max = std::min(1.0, alpha_block);
            double alpha = LineSearch(alpha_max, a_task, b_task, ms, ws);
            if (alpha_max == 1.0 && alpha > 1.0 - 1e-12) alpha = 1.0;
            ws->v.head(nz).noalias() += alpha * ws->p.head(nz);
            ws->s_val.head(ms).noalias() += alpha * ws->s_dir.head(ms);
            if (mh > 0) ws->g_val.head(mh).noalias() += alpha * ws->g_dir.head(mh);
            const bool blocked = block_row >= 0 && alpha >= alpha_block && alpha_block < 1.0;
            // Before a blocking row joins, the warm start's guesses that are still inactive
            // at v leave the working set: with them in it, p does not keep the working set's
            // rows fixed, so a row in their span can block at α = 0, be dropped by the QR as
            // dependent and block again, forever (seen in the WBC, docs/wbc.md).
            if (blocked && KeepActiveWorkingSet(tol_feas, ws)) {
              ClearImplied(mh, ws);
              refactor = true;
            }
            if (blocked && ws->w_count < nz) {
              const bool pinned = ws->g_hi(block_row) - ws->g_lo(block_row) <= tol_feas;
              ws->last_added = block_row;
              ws->w_row[static_cast<std::size_t>(ws->w_count)] = block_row;
              ws->w_side[static_cast<std::size_t>(ws->w_count)] = pinned ? 0 : block_side;
              ++ws->w_count;
              refactor = true;
            } else if (alpha == 1.0) {
              full_step = true;
            } else if (alpha * pnorm <= 1e-13 * vscale) {
              // No progress (a kink of the soft cost right at v): after a few such steps the
              // point is optimal to round-off.
              if (++stalls >= 3) break;
            }
          }
        }
      }
      // x ← x + Z v.
      ws->x.head(n).noalias() += ws->Z.topLeftCorner(n, nz) * ws->v.head(nz);
    }
    ws->x_level_prev.col(k).head(n) = ws->x.head(n);
    info.active_hard = ws->w_count;
    // The soft rows' final regime, the next solve's guess (only where this level was solved).
    ws->prev_ms[static_cast<std::size_t>(k)] = -1;
    ws->prev_ineq_begin[static_cast<std::size_t>(k)] = i0;
    ws->prev_ineq_begin[static_cast<std::size_t>(k + 1)] = i0 + ms;
    if (solved_iteratively && status == HqpStatus::kOk) {
      ws->prev_ms[static_cast<std::size_t>(k)] = ms;
      std::copy(ws->regime.begin(), ws->regime.begin() + ms,
                ws->prev_regime[static_cast<std::size_t>(k)].begin());
    }
    ws->prev_w_count[static_cast<std::size_t>(k)] = std::min(ws->w_count, kHqpMaxVars);
    for (int i = 0; i < ws->prev_w_count[static_cast<std::size_t>(k)]; ++i) {
      ws->prev_w_row[static_cast<std::size_t>(k)][static_cast<std::size_t>(i)] =
          ws->w_row[static_cast<std::size_t>(i)];
      ws->prev_w_side[static_cast<std::size_t>(k)][static_cast<std::size_t>(i)] =
          ws->w_side[static_cast<std::size_t>(i)];
    }

    // Slacks of this level at x, and its rows become hard with relaxed bounds.
    sol->eq_slack.segment(e0, me).noalias() = pb.A.block(e0, 0, me, n) * ws->x.head(n);
    sol->eq_slack.segment(e0, me) -= pb.b.segment(e0, me);
    // C_k x in one product (row by row it was strided reads of C).
    ws->s_dir.head(ms).noalias() = pb.C.block(i0, 0, ms, n) * ws->x.head(n);
    for (int i = 0; i < ms; ++i) {
      const int row = i0 + i;
      const double cx = ws->s_dir(i);
      const double w = cx - std::clamp(cx, pb.l(row), pb.u(row));
      sol->ineq_slack(row) = w;
      if (std::abs(w) > settings.feasibility_tolerance) {
        // A violated row is pinned: every optimal point of this level has C x = u + w (or
        // l − w), else a smaller slack would exist. The lower levels get it as an equality.
        ws->hard_lo(row) = cx;
        ws->hard_hi(row) = cx;
      } else {
        ws->hard_lo(row) = std::min(pb.l(row), cx);
        ws->hard_hi(row) = std::max(pb.u(row), cx);
      }
    }
    info.eq_residual = sol->eq_slack.segment(e0, me).norm();
    info.ineq_violation = sol->ineq_slack.segment(i0, ms).norm();

    // Freeze A_k x: the remaining freedom is the null space of A_k Z.
    if (nz > 0 && me > 0) {
      int rank = ws->eqp_rank;
      if (!frozen) {
        if (status != HqpStatus::kOk) {
          // Not solved: At is stale only if the level was skipped; recompute it.
          ws->At.topLeftCorner(me, nz).noalias() = pb.A.block(e0, 0, me, n) * ws->Z.topLeftCorner(n, nz);
        }
        rank = RowQr(ws->At, me, nz, settings.rank_tolerance, &ws->Q, &ws->R, &ws->Znew,
                     &ws->tmp2, &ws->tmp, ws->kept.data(), /*form_q=*/false);
      }
      info.rank = rank;
      ShrinkNullSpace(n, nz, rank, z_identity, settings.compact_wy, ws);
      if (rank > 0) z_identity = false;
      nz -= rank;
    }
  }

  sol->x.head(n) = ws->x.head(n);
  if (status == HqpStatus::kOk && !sol->x.head(n).allFinite()) status = HqpStatus::kNonFinite;
  sol->status = status;
  ws->prev_levels = pb.levels;
  if (status == HqpStatus::kOk) {
    ws->x_prev.head(n) = ws->x.head(n);
    ws->have_previous = true;
    ws->previous_n = n;
  } else {
    ws->have_previous = false;
  }
  return status;
}

}  // namespace aclm::control
