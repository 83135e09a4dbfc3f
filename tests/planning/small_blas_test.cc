// The fixed-size kernels of small_blas.h against Eigen's own products and factorizations,
// at sizes that exercise every path (full SIMD packets, scalar tail rows, odd column count).
#include "aclm/planning/small_blas.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <limits>

#include "aclm/testing/alloc_guard.h"

namespace aclm::planning {
namespace {

template <int M, int N, int K>
void CheckGemm() {
  const Eigen::Matrix<double, M, K> a = Eigen::Matrix<double, M, K>::Random();
  const Eigen::Matrix<double, K, N> b = Eigen::Matrix<double, K, N>::Random();
  const Eigen::Matrix<double, M, N> c0 = Eigen::Matrix<double, M, N>::Random();
  Eigen::Matrix<double, M, N> c = Eigen::Matrix<double, M, N>::Constant(std::numeric_limits<double>::quiet_NaN());
  blas::GemmNN(a, b, c);  // overwrite: the NaN pre-fill must not survive
  EXPECT_LT((c - a * b).cwiseAbs().maxCoeff(), 1e-13) << M << "x" << N << "x" << K;
  c = c0;
  blas::GemmNN<true, true>(a, b, c);
  EXPECT_LT((c - (c0 - a * b)).cwiseAbs().maxCoeff(), 1e-13);
  if constexpr (N > 1) {  // an N×K matrix with N = 1 is an Eigen row vector: row-major, not accepted
    const Eigen::Matrix<double, N, K> bt = b.transpose();
    c = c0;
    blas::GemmNT<false, true>(a, bt, c);
    EXPECT_LT((c - (c0 + a * b)).cwiseAbs().maxCoeff(), 1e-13);
  }
}

TEST(SmallBlas, GemmMatchesEigenAtEveryShapeClass) {
  CheckGemm<24, 24, 6>();   // robot P·A
  CheckGemm<18, 18, 12>();  // robot BᵀPB: tail rows
  CheckGemm<24, 18, 12>();
  CheckGemm<12, 12, 48>();  // payload W at 8 robots
  CheckGemm<7, 5, 3>();     // odd everything
  CheckGemm<3, 1, 4>();     // fewer rows than a packet, matrix-vector
  CheckGemm<19, 4, 3>();    // packets, a half packet and a scalar row
  CheckGemm<30, 3, 5>();    // more packets than one register block holds: two row blocks
  CheckGemm<50, 2, 2>();    // three row blocks at SSE width
}

// Only the first kc terms of the inner dimension.
TEST(SmallBlas, GemmTakesARuntimeInnerCount) {
  const Eigen::Matrix<double, 24, 18> y = Eigen::Matrix<double, 24, 18>::Random();
  const Eigen::Matrix<double, 24, 24> c0 = Eigen::Matrix<double, 24, 24>::Random();
  Eigen::Matrix<double, 24, 24> c = c0;
  blas::GemmNT<true, true>(y, y, c, 11);
  const Eigen::Matrix<double, 24, 24> expect = c0 - y.leftCols<11>() * y.leftCols<11>().transpose();
  EXPECT_LT((c - expect).cwiseAbs().maxCoeff(), 1e-13);
}

TEST(SmallBlas, GemmLowerFormsTheLowerTriangle) {
  const Eigen::Matrix<double, 12, 18> a = Eigen::Matrix<double, 12, 18>::Random();  // used transposed
  const Eigen::Matrix<double, 12, 18> b = Eigen::Matrix<double, 12, 18>::Random();
  const Eigen::Matrix<double, 18, 18> r = Eigen::Matrix<double, 18, 18>::Random();
  const Eigen::Matrix<double, 18, 12> at = a.transpose();
  Eigen::Matrix<double, 18, 18> c = r;
  c(0, 17) = std::numeric_limits<double>::quiet_NaN();  // above every computed packet
  blas::GemmLower<18, 12, false, false, true>(at.data(), 18, b.data(), 12, c.data(), 18);
  const Eigen::Matrix<double, 18, 18> expect = r + a.transpose() * b;
  for (int j = 0; j < 18; ++j)
    for (int i = j; i < 18; ++i) EXPECT_NEAR(c(i, j), expect(i, j), 1e-13) << i << "," << j;
  EXPECT_TRUE(std::isnan(c(0, 17)));  // the upper triangle beyond the packets is not written
  EXPECT_EQ(c(1, 16), r(1, 16));
}

template <int R, int C>
void CheckTranspose() {
  // A block of a larger matrix (leading dimension R + 3), into a block with its own stride.
  const Eigen::Matrix<double, R + 3, C> src = Eigen::Matrix<double, R + 3, C>::Random();
  Eigen::Matrix<double, C + 2, R> dst = Eigen::Matrix<double, C + 2, R>::Constant(std::numeric_limits<double>::quiet_NaN());
  blas::Transpose<R, C>(src.data() + 1, R + 3, dst.data(), C + 2);
  EXPECT_EQ(dst.template topRows<C>(), src.template middleRows<R>(1).transpose()) << R << "x" << C;
  EXPECT_TRUE(dst.template bottomRows<2>().array().isNaN().all());  // nothing written outside
}

TEST(SmallBlas, TransposeMatchesEigenAtEveryShapeClass) {
  CheckTranspose<6, 24>();   // A's dense rows
  CheckTranspose<12, 18>();  // B's top rows
  CheckTranspose<18, 24>();  // S
  CheckTranspose<24, 18>();  // Yᵀ
  CheckTranspose<7, 5>();
  CheckTranspose<1, 3>();
}

TEST(SmallBlas, SymmetrizeAveragesBothTriangles) {
  const Eigen::Matrix<double, 24, 24> m24 = Eigen::Matrix<double, 24, 24>::Random();
  Eigen::Matrix<double, 24, 24> s24 = m24;
  blas::Symmetrize(&s24);
  const Eigen::Matrix<double, 24, 24> e24 = 0.5 * (m24 + m24.transpose());
  EXPECT_EQ(s24, e24);  // the same two operations per element: bit for bit
  const Eigen::Matrix<double, 7, 7> m7 = Eigen::Matrix<double, 7, 7>::Random();
  Eigen::Matrix<double, 7, 7> s7 = m7;
  blas::Symmetrize(&s7);
  const Eigen::Matrix<double, 7, 7> e7 = 0.5 * (m7 + m7.transpose());
  EXPECT_EQ(s7, e7);
}

TEST(SmallBlas, AllZeroTreatsSignedZerosAsZeroAndNanAsNot) {
  Eigen::Matrix<double, 12, 1> v = Eigen::Matrix<double, 12, 1>::Zero();
  v(3) = -0.0;
  EXPECT_TRUE(blas::AllZero<12>(v.data()));
  v(11) = std::numeric_limits<double>::denorm_min();
  EXPECT_FALSE(blas::AllZero<12>(v.data()));
  v(11) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(blas::AllZero<12>(v.data()));
}

TEST(SmallBlas, OperatesOnBlocksWithTheirStrides) {
  const Eigen::Matrix<double, 24, 24> p = Eigen::Matrix<double, 24, 24>::Random();
  const Eigen::Matrix<double, 24, 24> a = Eigen::Matrix<double, 24, 24>::Random();
  Eigen::Matrix<double, 24, 24> c;
  blas::GemmNN(p.middleCols<6>(6), a.middleRows<6>(6), c);
  const Eigen::Matrix<double, 24, 24> expect = p.middleCols<6>(6) * a.middleRows<6>(6);
  EXPECT_LT((c - expect).cwiseAbs().maxCoeff(), 1e-13);
}

TEST(SmallBlas, CholeskyAndTriangularSolvesMatchEigen) {
  const Eigen::Matrix<double, 18, 18> g = Eigen::Matrix<double, 18, 18>::Random();
  const Eigen::Matrix<double, 18, 18> h = g * g.transpose() + 0.5 * Eigen::Matrix<double, 18, 18>::Identity();
  Eigen::Matrix<double, 18, 18> l = h;
  {
    aclm::testing::AllocGuard guard;
    ASSERT_TRUE(blas::CholeskyLower(&l));
    EXPECT_EQ(guard.allocations(), 0);
  }
  const Eigen::Matrix<double, 18, 18> l_eigen = h.llt().matrixL();
  EXPECT_LT((l - l_eigen).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(l.triangularView<Eigen::StrictlyUpper>().toDenseMatrix().cwiseAbs().maxCoeff(), 0.0);
  // Yᵀ = Gᵀ L⁻ᵀ ⇔ Y = L⁻¹G.
  const Eigen::Matrix<double, 18, 24> gm = Eigen::Matrix<double, 18, 24>::Random();
  Eigen::Matrix<double, 24, 18> yt = gm.transpose();
  blas::SolveRightLowerTransposed(l, &yt);
  const Eigen::Matrix<double, 18, 24> y = l_eigen.triangularView<Eigen::Lower>().solve(gm);
  EXPECT_LT((yt.transpose() - y).cwiseAbs().maxCoeff(), 1e-10);
  Eigen::Matrix<double, 18, 1> v = Eigen::Matrix<double, 18, 1>::Random();
  const Eigen::Matrix<double, 18, 1> v_expect = l_eigen.triangularView<Eigen::Lower>().solve(v);
  blas::SolveLower(l, &v);
  EXPECT_LT((v - v_expect).cwiseAbs().maxCoeff(), 1e-10);
  // Not positive definite: refused.
  Eigen::Matrix<double, 18, 18> bad = h;
  bad(5, 5) = -1.0;
  EXPECT_FALSE(blas::CholeskyLower(&bad));
  // The work placed between the steps runs once per column, in order, and changes nothing.
  Eigen::Matrix<double, 18, 18> l2 = h;
  int calls = 0, last = -1;
  bool in_order = true;
  ASSERT_TRUE(blas::CholeskyLower(&l2, [&](int k) {
    in_order = in_order && k == last + 1;
    last = k;
    ++calls;
  }));
  EXPECT_EQ(calls, 18);
  EXPECT_TRUE(in_order);
  EXPECT_EQ(l2, l);
  // An odd size (packets and scalar tails in every column update).
  const Eigen::Matrix<double, 7, 7> g7 = Eigen::Matrix<double, 7, 7>::Random();
  const Eigen::Matrix<double, 7, 7> h7 = g7 * g7.transpose() + 0.5 * Eigen::Matrix<double, 7, 7>::Identity();
  Eigen::Matrix<double, 7, 7> l7 = h7;
  ASSERT_TRUE(blas::CholeskyLower(&l7));
  const Eigen::Matrix<double, 7, 7> l7_eigen = h7.llt().matrixL();
  EXPECT_LT((l7 - l7_eigen).cwiseAbs().maxCoeff(), 1e-12);
}

// Columns from `cols` on that are zero, with L diagonal there (inert inputs), stay +0 and
// the others equal the full solve.
TEST(SmallBlas, TriangularSolveSkipsInertColumns) {
  const Eigen::Matrix<double, 14, 14> g = Eigen::Matrix<double, 14, 14>::Random();
  Eigen::Matrix<double, 18, 18> h = Eigen::Matrix<double, 18, 18>::Identity();
  h.topLeftCorner<14, 14>() = g * g.transpose() + 0.5 * Eigen::Matrix<double, 14, 14>::Identity();
  ASSERT_TRUE(blas::CholeskyLower(&h));
  Eigen::Matrix<double, 24, 18> x = Eigen::Matrix<double, 24, 18>::Random();
  x.rightCols<4>().setZero();
  Eigen::Matrix<double, 24, 18> full = x, part = x;
  blas::SolveRightLowerTransposed(h, &full);
  blas::SolveRightLowerTransposed(h, &part, 14);
  EXPECT_EQ(part, full);
  EXPECT_TRUE((part.rightCols<4>().array() == 0.0).all());
  EXPECT_GT(part.leftCols<14>().cwiseAbs().maxCoeff(), 0.0);
}

TEST(SmallBlas, PivotedLuSolvesLikeEigen) {
  Eigen::Matrix<double, 12, 12> m = Eigen::Matrix<double, 12, 12>::Random();
  m(0, 0) = 0.0;  // forces a row exchange at the first step
  const Eigen::Matrix<double, 12, 13> rhs = Eigen::Matrix<double, 12, 13>::Random();
  Eigen::Matrix<double, 12, 12> lu = m;
  Eigen::Matrix<int, 12, 1> piv;
  ASSERT_TRUE(blas::LuFactor(&lu, &piv));
  EXPECT_NE(piv(0), 0);
  Eigen::Matrix<double, 12, 13> x = rhs;
  blas::LuSolve(lu, piv, &x);
  EXPECT_LT((m * x - rhs).cwiseAbs().maxCoeff(), 1e-10);
  const Eigen::Matrix<double, 12, 13> x_eigen = m.partialPivLu().solve(rhs);
  EXPECT_LT((x - x_eigen).cwiseAbs().maxCoeff(), 1e-9 * (1.0 + x_eigen.cwiseAbs().maxCoeff()));
  Eigen::Matrix<double, 12, 12> singular = Eigen::Matrix<double, 12, 12>::Zero();
  EXPECT_FALSE(blas::LuFactor(&singular, &piv));
}

// MirrorLower copies the strict lower triangle onto the upper one and changes nothing else,
// blocked (24, a multiple of every packet size) and scalar (7).
template <int Nn>
void CheckMirrorLower() {
  const Eigen::Matrix<double, Nn, Nn> m = Eigen::Matrix<double, Nn, Nn>::Random();
  Eigen::Matrix<double, Nn, Nn> c = m;
  blas::MirrorLower(&c);
  for (int j = 0; j < Nn; ++j)
    for (int i = 0; i < Nn; ++i) EXPECT_EQ(c(i, j), i >= j ? m(i, j) : m(j, i)) << Nn << ": " << i << "," << j;
}
TEST(SmallBlas, MirrorLowerCopiesTheLowerTriangle) {
  CheckMirrorLower<24>();
  CheckMirrorLower<7>();
}

}  // namespace
}  // namespace aclm::planning
