#pragma once
// Fixed-size dense kernels for the Riccati sweeps (riccati_robot.h, riccati_payload.h).
// Eigen sends products of these sizes (24×24×6, 24×18×12, …) through its general
// blocked GEMM, which packs both operands on every call; the profile of `aclm bench sqp`
// showed packing and the blocked triangular solve dominating the robot sweep. These
// kernels work in place on column-major storage with every size a template parameter:
// the row loop is unrolled into SIMD packets (Eigen's packet layer: AVX2 + FMA on
// x86-64-v3, SSE2 on x86-64-v2, NEON on aarch64), two output columns are kept in
// registers at a time, and nothing is packed, allocated or bounds-checked. Preconditions
// (sizes, leading dimensions) are the caller's.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <utility>

namespace aclm::planning::blas {

using Packet = Eigen::internal::packet_traits<double>::type;
inline constexpr int kPacket = Eigen::internal::packet_traits<double>::size;
// Half packet (SSE's two doubles under AVX; the packet itself where it already holds two).
using HalfPacket = Eigen::internal::packet_traits<double>::half;
inline constexpr int kHalfPacket = static_cast<int>(sizeof(HalfPacket) / sizeof(double));
// Accumulator packets one register block of Gemm keeps per output column: two columns of
// six packets plus the broadcasts and one operand fit the 16 vector registers of x86-64
// (at SSE width a 24-row column is twelve packets and would spill: it is split in two).
inline constexpr int kBlockPackets = 6;
// kPacket packets, for Eigen's in-register transpose (ptranspose). The pragma silences GCC's
// note that the vector type's alignment attribute does not take part in the template
// argument (harmless: the block is a local of that type).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wignored-attributes"
using PacketBlock = Eigen::internal::PacketBlock<Packet, kPacket>;
#pragma GCC diagnostic pop

// c + a·b with one rounding where the ISA has FMA, two at SSE2: the scalar counterpart of
// pmadd, so that scalar tails round as the packets do (the compiler's own contraction of
// `c + a * b` is not dependable: it is skipped where it pairs scalars into a vector).
inline double MulAdd(double a, double b, double c) {
#if defined(__FMA__) || defined(__ARM_FEATURE_FMA)
  return std::fma(a, b, c);
#else
  return c + a * b;
#endif
}

namespace detail {

// A block of rows of C = [C +] s·A·op(B): Vb full packets, then Hb rows as one half
// packet, then Tb scalar rows, for Nb (1 or 2) columns starting at column j. Every output
// element is one multiply-add chain over k in order, each step fused where the ISA has FMA
// (pmadd, MulAdd), so results do not depend on how rows are blocked.
template <int Vb, int Hb, int Tb, int Nb, int K, bool kTransB, bool kSubtract, bool kAccumulate>
inline void GemmBlock(const double* a, int lda, const double* b, int ldb, double* c, int ldc, int j, int kc) {
  using Eigen::internal::ploadu;
  using Eigen::internal::pmadd;
  using Eigen::internal::pset1;
  using Eigen::internal::pstoreu;
  constexpr double sign = kSubtract ? -1.0 : 1.0;
  constexpr int kH0 = Vb * kPacket;  // first half-packet row
  constexpr int kT0 = kH0 + Hb;      // first scalar row
  Packet p[Nb][Vb > 0 ? Vb : 1];
  HalfPacket h[Nb];
  double t[Nb][Tb > 0 ? Tb : 1];
  for (int n = 0; n < Nb; ++n) {
    const double* cn = c + (j + n) * ldc;
    for (int v = 0; v < Vb; ++v) p[n][v] = kAccumulate ? ploadu<Packet>(cn + v * kPacket) : pset1<Packet>(0.0);
    if constexpr (Hb > 0) h[n] = kAccumulate ? ploadu<HalfPacket>(cn + kH0) : pset1<HalfPacket>(0.0);
    for (int r = 0; r < Tb; ++r) t[n][r] = kAccumulate ? cn[kT0 + r] : 0.0;
  }
  for (int k = 0; k < kc; ++k) {
    const double* ak = a + k * lda;
    double s[Nb];
    for (int n = 0; n < Nb; ++n) s[n] = sign * (kTransB ? b[(j + n) + k * ldb] : b[k + (j + n) * ldb]);
    for (int v = 0; v < Vb; ++v) {
      const Packet av = ploadu<Packet>(ak + v * kPacket);
      for (int n = 0; n < Nb; ++n) p[n][v] = pmadd(av, pset1<Packet>(s[n]), p[n][v]);
    }
    if constexpr (Hb > 0) {
      const HalfPacket av = ploadu<HalfPacket>(ak + kH0);
      for (int n = 0; n < Nb; ++n) h[n] = pmadd(av, pset1<HalfPacket>(s[n]), h[n]);
    }
    for (int r = 0; r < Tb; ++r)
      for (int n = 0; n < Nb; ++n) t[n][r] = MulAdd(ak[kT0 + r], s[n], t[n][r]);
  }
  for (int n = 0; n < Nb; ++n) {
    double* cn = c + (j + n) * ldc;
    for (int v = 0; v < Vb; ++v) pstoreu(cn + v * kPacket, p[n][v]);
    if constexpr (Hb > 0) pstoreu(cn + kH0, h[n]);
    for (int r = 0; r < Tb; ++r) cn[kT0 + r] = t[n][r];
  }
}

// One row block (Vb packets and the given tails) over all N columns, two at a time.
template <int Vb, int Hb, int Tb, int N, int K, bool kTransB, bool kSubtract, bool kAccumulate>
inline void GemmRows(const double* a, int lda, const double* b, int ldb, double* c, int ldc, int kc) {
  int j = 0;
  for (; j + 1 < N; j += 2) GemmBlock<Vb, Hb, Tb, 2, K, kTransB, kSubtract, kAccumulate>(a, lda, b, ldb, c, ldc, j, kc);
  if constexpr (N % 2 == 1) {
    GemmBlock<Vb, Hb, Tb, 1, K, kTransB, kSubtract, kAccumulate>(a, lda, b, ldb, c, ldc, j, kc);
  }
}

}  // namespace detail

// C(M×N) = [C +] s·A·op(B), A (M×K) column-major with leading dimension lda; op(B) = B
// (K×N, ldb) or, with kTransB, Bᵀ for B stored N×K (ldb). s = −1 with kSubtract.
// Rows go in register blocks of at most kBlockPackets packets; the last block takes the
// tail rows (a half packet where one fits, then scalars). kc ≤ K: only the first kc terms
// of the inner dimension (the caller's others are zero).
template <int M, int N, int K, bool kTransB, bool kSubtract, bool kAccumulate>
inline void Gemm(const double* a, int lda, const double* b, int ldb, double* c, int ldc, int kc = K) {
  constexpr int kV = M / kPacket;  // full packets per column
  constexpr int kT = M % kPacket;  // tail rows
  constexpr int kH = (kHalfPacket < kPacket && kT >= kHalfPacket) ? kHalfPacket : 0;
  constexpr int kBlocks = kV > kBlockPackets ? (kV + kBlockPackets - 1) / kBlockPackets : 1;
  constexpr int kVb = (kV + kBlocks - 1) / kBlocks;  // packets in each block but the last
  constexpr int kR0 = (kBlocks - 1) * kVb * kPacket;  // first row of the last block
  [&]<int... I>(std::integer_sequence<int, I...>) {
    (detail::GemmRows<kVb, 0, 0, N, K, kTransB, kSubtract, kAccumulate>(a + I * kVb * kPacket, lda, b, ldb,
                                                                          c + I * kVb * kPacket, ldc, kc),
     ...);
  }(std::make_integer_sequence<int, kBlocks - 1>{});
  detail::GemmRows<kV - (kBlocks - 1) * kVb, kH, kT - kH, N, K, kTransB, kSubtract, kAccumulate>(a + kR0, lda, b, ldb,
                                                                                                 c + kR0, ldc, kc);
}

// The lower triangle of C(M×M) = [C +] s·A·op(B), at packet granularity: column j gets the
// rows from the packet that holds row j down (the few rows above j in that packet are
// computed too; the rest of the upper triangle is left as it was). For a product of which
// only the lower triangle is read (the input Hessian before its Cholesky). Each element
// rounds as in Gemm. Column pairs are unrolled at compile time (every block a fixed size).
template <int M, int K, bool kTransB, bool kSubtract, bool kAccumulate>
inline void GemmLower(const double* a, int lda, const double* b, int ldb, double* c, int ldc, int kc = K) {
  [&]<int... J>(std::integer_sequence<int, J...>) {
    const auto pair = [&]<int j>(std::integral_constant<int, j>) {
      constexpr int r0 = j / kPacket * kPacket;  // first row computed in columns j, j + 1
      constexpr int rows = M - r0;
      constexpr int kV = rows / kPacket, kT = rows % kPacket;
      constexpr int kH = (kHalfPacket < kPacket && kT >= kHalfPacket) ? kHalfPacket : 0;
      constexpr int kCols = (j + 1 < M) ? 2 : 1;
      detail::GemmBlock<kV, kH, kT - kH, kCols, K, kTransB, kSubtract, kAccumulate>(a + r0, lda, b, ldb, c + r0, ldc,
                                                                                    j, kc);
    };
    (pair(std::integral_constant<int, 2 * J>{}), ...);
  }(std::make_integer_sequence<int, (M + 1) / 2>{});
}

// Eigen-typed front ends (any fixed-size block with a compile-time shape).
template <bool kSubtract = false, bool kAccumulate = false, class DA, class DB, class DC>
inline void GemmNN(const Eigen::MatrixBase<DA>& a, const Eigen::MatrixBase<DB>& b, Eigen::MatrixBase<DC> const& c) {
  constexpr int M = DA::RowsAtCompileTime, K = DA::ColsAtCompileTime, N = DB::ColsAtCompileTime;
  static_assert(DB::RowsAtCompileTime == K && DC::RowsAtCompileTime == M && DC::ColsAtCompileTime == N);
  auto& cc = const_cast<Eigen::MatrixBase<DC>&>(c);
  Gemm<M, N, K, false, kSubtract, kAccumulate>(a.derived().data(), static_cast<int>(a.outerStride()),
                                              b.derived().data(), static_cast<int>(b.outerStride()),
                                              cc.derived().data(), static_cast<int>(cc.outerStride()));
}
// C = [C ±] A·Bᵀ with B stored N×K (only the first kc columns of A and B).
template <bool kSubtract = false, bool kAccumulate = false, class DA, class DB, class DC>
inline void GemmNT(const Eigen::MatrixBase<DA>& a, const Eigen::MatrixBase<DB>& b, Eigen::MatrixBase<DC> const& c,
                   int kc = DA::ColsAtCompileTime) {
  constexpr int M = DA::RowsAtCompileTime, K = DA::ColsAtCompileTime, N = DB::RowsAtCompileTime;
  static_assert(DB::ColsAtCompileTime == K && DC::RowsAtCompileTime == M && DC::ColsAtCompileTime == N);
  auto& cc = const_cast<Eigen::MatrixBase<DC>&>(c);
  Gemm<M, N, K, true, kSubtract, kAccumulate>(a.derived().data(), static_cast<int>(a.outerStride()),
                                             b.derived().data(), static_cast<int>(b.outerStride()),
                                             cc.derived().data(), static_cast<int>(cc.outerStride()), kc);
}

// True when x[0, n) are all zero (±0); NaN counts as nonzero, as in `x != 0.0`.
template <int Nn>
inline bool AllZero(const double* x) {
  std::uint64_t bits = 0;
  for (int i = 0; i < Nn; ++i) {
    std::uint64_t u;
    std::memcpy(&u, x + i, sizeof u);
    bits |= u;
  }
  return (bits << 1) == 0;  // the sign bit shifted out
}

// dst (C×R, leading dimension ldd) = srcᵀ for src (R×C, lds), both column-major: square
// blocks of kPacket rows are transposed in registers, the edge rows and columns one by one.
template <int R, int C>
inline void Transpose(const double* src, int lds, double* dst, int ldd) {
  using Eigen::internal::ploadu;
  using Eigen::internal::pstoreu;
  constexpr int kRb = R / kPacket * kPacket, kCb = C / kPacket * kPacket;
  for (int c = 0; c < kCb; c += kPacket) {
    for (int r = 0; r < kRb; r += kPacket) {
      PacketBlock blk;
      for (int i = 0; i < kPacket; ++i) blk.packet[i] = ploadu<Packet>(src + r + (c + i) * lds);
      Eigen::internal::ptranspose(blk);  // packet i: row r + i of src, columns c…
      for (int i = 0; i < kPacket; ++i) pstoreu(dst + c + (r + i) * ldd, blk.packet[i]);
    }
  }
  for (int c = 0; c < C; ++c)
    for (int r = kRb; r < R; ++r) dst[c + r * ldd] = src[r + c * lds];
  for (int c = kCb; c < C; ++c)
    for (int r = 0; r < kRb; ++r) dst[c + r * ldd] = src[r + c * lds];
}

namespace detail {
// x[0, Len) ← x − y·s, or x ← x·s, at a compile-time length so that the packets and the
// scalar rest unroll without branches. x − y·s is one fused multiply-add where the ISA has
// FMA (pmadd and MulAdd with −s), as the compiler contracted the former scalar loop.
template <int Len, bool kScaleOnly>
inline void Axpy(double* x, const double* y, double s) {
  using Eigen::internal::ploadu;
  using Eigen::internal::pmadd;
  using Eigen::internal::pmul;
  using Eigen::internal::pset1;
  using Eigen::internal::pstoreu;
  constexpr int kV = Len / kPacket;
  const Packet sp = pset1<Packet>(kScaleOnly ? s : -s);
  for (int v = 0; v < kV; ++v) {
    const Packet xv = ploadu<Packet>(x + v * kPacket);
    if constexpr (kScaleOnly) {
      pstoreu(x + v * kPacket, pmul(xv, sp));
    } else {
      pstoreu(x + v * kPacket, pmadd(ploadu<Packet>(y + v * kPacket), sp, xv));
    }
  }
  for (int i = kV * kPacket; i < Len; ++i) {
    if constexpr (kScaleOnly) {
      x[i] *= s;
    } else {
      x[i] = MulAdd(y[i], -s, x[i]);
    }
  }
}

// Step K of the right-looking Cholesky: column K's pivot, its scaling, and its update of
// every later column J (rows J…Nn−1). Every loop bound is a template constant.
template <int Nn, int Ld, int K, class Between>
inline bool CholeskyStep(double* m, Between& between) {
  double* ck = m + K * Ld;
  const double d = ck[K];
  if (!(d > 0.0)) return false;
  const double s = std::sqrt(d);
  const double inv = 1.0 / s;
  ck[K] = s;
  Axpy<Nn - K - 1, true>(ck + K + 1, nullptr, inv);
  between(K);
  [&]<int... J>(std::integer_sequence<int, J...>) {
    (Axpy<Nn - (K + 1 + J), false>(m + (K + 1 + J) * (Ld + 1), ck + K + 1 + J, ck[K + 1 + J]), ...);
  }(std::make_integer_sequence<int, Nn - K - 1>{});
  return true;
}
}  // namespace detail

// In-place Cholesky H = LLᵀ of a symmetric positive definite n×n matrix (lower triangle
// read and overwritten, upper triangle zeroed). Returns false at the first pivot that is
// not > 0 (or NaN), as Eigen's LLT reports NumericalIssue.
// Right-looking and unrolled: once column k is final it updates every later column (packets
// down each column, all lengths compile-time), so the updates of different columns overlap
// instead of waiting on one column's chain; each L(i,j) still sees its updates in the order
// k = 0, 1, …, j − 1, fused where the ISA has FMA, as in the former scalar loop.
// `between(k)` runs after column k is final and before its updates: the caller's work that
// does not depend on the factor, placed there so that it executes while the pivot's
// sqrt/divide chain is in flight (it must not touch h).
// The leading Nn×Nn block of a column-major matrix with leading dimension Ld ≥ Nn (the
// rest is neither read nor written).
template <int Nn, int Ld, class Between>
inline bool CholeskyLowerBlock(double* m, Between&& between) {
  const bool ok = [&]<int... K>(std::integer_sequence<int, K...>) {
    return (detail::CholeskyStep<Nn, Ld, K>(m, between) && ...);
  }(std::make_integer_sequence<int, Nn>{});
  if (!ok) return false;
  for (int j = 1; j < Nn; ++j)
    for (int i = 0; i < j; ++i) m[i + j * Ld] = 0.0;
  return true;
}
template <int Nn, class Between>
inline bool CholeskyLower(Eigen::Matrix<double, Nn, Nn>* h, Between&& between) {
  return CholeskyLowerBlock<Nn, Nn>(h->data(), between);
}
template <int Nn>
inline bool CholeskyLower(Eigen::Matrix<double, Nn, Nn>* h) {
  return CholeskyLower(h, [](int) {});
}

// Xt ← Xt·L⁻ᵀ for Xt (M×Nn) column-major and L (Nn×Nn) lower: the transpose of L⁻¹X,
// column by column; column j stays in registers while the earlier columns are subtracted
// from it (M-long multiply-adds), then is scaled by 1/L(j,j). Only the first `cols` columns
// are solved: the caller's columns from `cols` on are zero and L is diagonal there (inert
// padding), where the solve would leave them +0.
template <int M, int Nn>
inline void SolveRightLowerTransposed(const Eigen::Matrix<double, Nn, Nn>& l, Eigen::Matrix<double, M, Nn>* xt,
                                      int cols = Nn) {
  using Eigen::internal::ploadu;
  using Eigen::internal::pmadd;
  using Eigen::internal::pmul;
  using Eigen::internal::pset1;
  using Eigen::internal::pstoreu;
  constexpr int kV = M / kPacket, kT = M % kPacket;
  double* x = xt->data();
  for (int j = 0; j < cols; ++j) {
    double* xj = x + j * M;
    Packet acc[kV > 0 ? kV : 1];
    double t[kT > 0 ? kT : 1];
    for (int v = 0; v < kV; ++v) acc[v] = ploadu<Packet>(xj + v * kPacket);
    for (int r = 0; r < kT; ++r) t[r] = xj[kV * kPacket + r];
    for (int i = 0; i < j; ++i) {
      const double* xi = x + i * M;
      const double s = -l(j, i);
      const Packet sp = pset1<Packet>(s);
      for (int v = 0; v < kV; ++v) acc[v] = pmadd(ploadu<Packet>(xi + v * kPacket), sp, acc[v]);
      for (int r = 0; r < kT; ++r) t[r] = MulAdd(xi[kV * kPacket + r], s, t[r]);
    }
    const double inv = 1.0 / l(j, j);
    const Packet ip = pset1<Packet>(inv);
    for (int v = 0; v < kV; ++v) pstoreu(xj + v * kPacket, pmul(acc[v], ip));
    for (int r = 0; r < kT; ++r) xj[kV * kPacket + r] = t[r] * inv;
  }
}

// y ← L⁻¹y (forward substitution).
template <int Nn>
inline void SolveLower(const Eigen::Matrix<double, Nn, Nn>& l, Eigen::Matrix<double, Nn, 1>* y) {
  Eigen::Matrix<double, Nn, 1>& v = *y;
  for (int i = 0; i < Nn; ++i) {
    double s = v(i);
    for (int k = 0; k < i; ++k) s -= l(i, k) * v(k);
    v(i) = s * (1.0 / l(i, i));  // the reciprocal is off the dependency chain
  }
}

// In-place LU with partial pivoting of a general n×n matrix: on return m holds the unit
// lower factor below the diagonal and U on and above it, row i was swapped with piv[i] at
// step i. Returns false on an exactly zero or non-finite pivot.
template <int Nn>
inline bool LuFactor(Eigen::Matrix<double, Nn, Nn>* mat, Eigen::Matrix<int, Nn, 1>* piv) {
  Eigen::Matrix<double, Nn, Nn>& m = *mat;
  for (int k = 0; k < Nn; ++k) {
    int best = k;
    double best_abs = std::abs(m(k, k));
    for (int i = k + 1; i < Nn; ++i) {
      if (std::abs(m(i, k)) > best_abs) {
        best_abs = std::abs(m(i, k));
        best = i;
      }
    }
    (*piv)(k) = best;
    if (!(best_abs > 0.0) || !std::isfinite(best_abs)) return false;
    if (best != k) m.row(k).swap(m.row(best));
    const double inv = 1.0 / m(k, k);
    for (int i = k + 1; i < Nn; ++i) m(i, k) *= inv;
    for (int j = k + 1; j < Nn; ++j) {
      const double ukj = m(k, j);
      for (int i = k + 1; i < Nn; ++i) m(i, j) -= m(i, k) * ukj;
    }
  }
  return true;
}

// X ← M⁻¹X for the factors of LuFactor; X is n×Ncols column-major.
template <int Nn, int Ncols>
inline void LuSolve(const Eigen::Matrix<double, Nn, Nn>& lu, const Eigen::Matrix<int, Nn, 1>& piv,
                    Eigen::Matrix<double, Nn, Ncols>* xs) {
  Eigen::Matrix<double, Nn, Ncols>& x = *xs;
  for (int k = 0; k < Nn; ++k) {
    const int pk = piv(k);
    if (pk != k) x.row(k).swap(x.row(pk));
  }
  // Column loops innermost: the right-hand sides are independent, so their updates overlap
  // instead of waiting on one dependency chain per column.
  for (int k = 0; k < Nn; ++k) {
    for (int c = 0; c < Ncols; ++c) {
      const double xk = x(k, c);
      for (int i = k + 1; i < Nn; ++i) x(i, c) -= lu(i, k) * xk;
    }
  }
  for (int k = Nn - 1; k >= 0; --k) {
    const double inv = 1.0 / lu(k, k);
    for (int c = 0; c < Ncols; ++c) {
      const double xk = x(k, c) * inv;
      x(k, c) = xk;
      for (int i = 0; i < k; ++i) x(i, c) -= lu(i, k) * xk;
    }
  }
}

// m's strict upper triangle ← its strict lower triangle transposed (a product of which only
// the lower triangle was formed, made whole). Blocks of kPacket columns go through
// registers (ptranspose) where n is a multiple of the packet size.
template <int Nn>
inline void MirrorLower(Eigen::Matrix<double, Nn, Nn>* mat) {
  Eigen::Matrix<double, Nn, Nn>& m = *mat;
  constexpr int kBlocked = (kPacket > 1 && Nn % kPacket == 0) ? Nn : 0;
  for (int j0 = 0; j0 < kBlocked; j0 += kPacket) {
    for (int i0 = j0 + kPacket; i0 < kBlocked; i0 += kPacket) {
      using Eigen::internal::ploadu;
      using Eigen::internal::pstoreu;
      const double* lo = m.data() + i0 + j0 * Nn;  // rows i0…, columns j0…
      double* up = m.data() + j0 + i0 * Nn;        // rows j0…, columns i0…
      PacketBlock l;
      for (int c = 0; c < kPacket; ++c) l.packet[c] = ploadu<Packet>(lo + c * Nn);
      Eigen::internal::ptranspose(l);
      for (int c = 0; c < kPacket; ++c) pstoreu(up + c * Nn, l.packet[c]);
    }
    for (int j = j0; j < j0 + kPacket; ++j)  // inside the diagonal block
      for (int i = j + 1; i < j0 + kPacket; ++i) m(j, i) = m(i, j);
  }
  if constexpr (kBlocked == 0) {
    for (int j = 0; j < Nn; ++j)
      for (int i = j + 1; i < Nn; ++i) m(j, i) = m(i, j);
  }
}

// m ← ½(m + mᵀ) in place. With n a multiple of the packet size, the off-diagonal blocks
// go in pairs (lower block, transposed upper block) through registers; every element is
// ½·(m(i,j) + m(j,i)) as in the scalar loop.
template <int Nn>
inline void Symmetrize(Eigen::Matrix<double, Nn, Nn>* mat) {
  Eigen::Matrix<double, Nn, Nn>& m = *mat;
  constexpr int kBlocked = (kPacket > 1 && Nn % kPacket == 0) ? Nn : 0;
  for (int j0 = 0; j0 < kBlocked; j0 += kPacket) {
    for (int i0 = j0 + kPacket; i0 < kBlocked; i0 += kPacket) {
      using Eigen::internal::padd;
      using Eigen::internal::ploadu;
      using Eigen::internal::pmul;
      using Eigen::internal::pset1;
      using Eigen::internal::pstoreu;
      double* lo = m.data() + i0 + j0 * Nn;  // rows i0…, columns j0…
      double* up = m.data() + j0 + i0 * Nn;  // rows j0…, columns i0…
      PacketBlock l, u;
      for (int c = 0; c < kPacket; ++c) {
        l.packet[c] = ploadu<Packet>(lo + c * Nn);
        u.packet[c] = ploadu<Packet>(up + c * Nn);
      }
      Eigen::internal::ptranspose(u);  // u.packet[c]: m(j0 + c, i0…), lined up with l.packet[c]
      const Packet half = pset1<Packet>(0.5);
      for (int c = 0; c < kPacket; ++c) l.packet[c] = pmul(half, padd(l.packet[c], u.packet[c]));
      for (int c = 0; c < kPacket; ++c) pstoreu(lo + c * Nn, l.packet[c]);
      Eigen::internal::ptranspose(l);
      for (int c = 0; c < kPacket; ++c) pstoreu(up + c * Nn, l.packet[c]);
    }
    for (int j = j0; j < j0 + kPacket; ++j) {  // inside the diagonal block
      for (int i = j + 1; i < j0 + kPacket; ++i) {
        const double v = 0.5 * (m(i, j) + m(j, i));
        m(i, j) = v;
        m(j, i) = v;
      }
    }
  }
  if constexpr (kBlocked == 0) {
    for (int j = 0; j < Nn; ++j) {
      for (int i = j + 1; i < Nn; ++i) {
        const double v = 0.5 * (m(i, j) + m(j, i));
        m(i, j) = v;
        m(j, i) = v;
      }
    }
  }
}

}  // namespace aclm::planning::blas
