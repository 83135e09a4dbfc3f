#include "aclm/planning/math.h"

#include <gtest/gtest.h>

namespace aclm::planning {
namespace {

TEST(Barrier, ValueAndDerivativesAtBelowAndAboveDelta) {
  const BarrierParams p{0.1, 5.0};
  for (const double h : {-3.0, 0.0, 2.5, 4.999, 5.0, 5.001, 7.0, 50.0}) {
    const BarrierValue b = RelaxedBarrier(h, p);
    const double e = 1e-5;
    const double fd1 = (RelaxedBarrierValue(h + e, p) - RelaxedBarrierValue(h - e, p)) / (2 * e);
    const double fd2 = (RelaxedBarrier(h + e, p).d1 - RelaxedBarrier(h - e, p).d1) / (2 * e);
    EXPECT_NEAR(b.value, RelaxedBarrierValue(h, p), 1e-14);
    EXPECT_NEAR(b.d1, fd1, 1e-7) << "h = " << h;
    EXPECT_NEAR(b.d2, fd2, 1e-5) << "h = " << h;
  }
  // Above δ: exactly −μ ln h; at and below: the quadratic (C², convex).
  EXPECT_NEAR(RelaxedBarrier(7.0, p).value, -0.1 * std::log(7.0), 1e-14);
  EXPECT_NEAR(RelaxedBarrier(5.0, p).value, -0.1 * std::log(5.0), 1e-14);
  EXPECT_NEAR(RelaxedBarrier(5.0, p).d2, 0.1 / 25.0, 1e-14);
  EXPECT_NEAR(RelaxedBarrier(0.0, p).value, 0.5 * 0.1 * (4.0 - 1.0) - 0.1 * std::log(5.0), 1e-14);
  EXPECT_NEAR(RelaxedBarrier(-3.0, p).d2, 0.1 / 25.0, 1e-14);
  EXPECT_LT(RelaxedBarrier(-3.0, p).d1, RelaxedBarrier(0.0, p).d1);
}

TEST(Rotation, DerivativesMatchFiniteDifferences) {
  const Vec3 th(0.7, -0.3, 0.2);
  RotationZyx rot;
  CalcRotationZyx(th, &rot);
  EXPECT_LT((rot.R - RotationFromZyx(th)).norm(), 1e-14);
  EXPECT_LT((rot.R * rot.R.transpose() - Mat3::Identity()).norm(), 1e-14);
  for (int a = 0; a < 3; ++a) {
    Vec3 tp = th, tm = th;
    tp(a) += 1e-6;
    tm(a) -= 1e-6;
    const Mat3 fd = (RotationFromZyx(tp) - RotationFromZyx(tm)) / 2e-6;
    EXPECT_LT((fd - rot.dR[a]).norm(), 1e-8) << a;
  }
  // ZYX: yaw about world z.
  EXPECT_LT((RotationFromZyx(Vec3(0.4, 0, 0)) - RotZ(0.4)).norm(), 1e-14);
}

TEST(Rotation, EulerRatesFromMomentumJacobians) {
  Mat3 inertia;
  inertia << 1.813, -0.002, -0.545, -0.002, 5.885, -0.001, -0.545, -0.001, 5.702;
  const Mat3 ii = inertia.inverse();
  const Vec3 th(2.9, 0.25, -0.15), l(0.4, -1.2, 0.7);
  Mat3 tt, tl;
  const Vec3 rates = CalcEulerRatesFromMomentum(th, l, ii, &tt, &tl);
  // ω = E θ̇ reproduces R I⁻¹ Rᵀ l.
  const Mat3 rm = RotationFromZyx(th);
  const Vec3 w = rm * ii * rm.transpose() * l;
  const double cy = std::cos(th(0)), sy = std::sin(th(0)), cp = std::cos(th(1)), sp = std::sin(th(1));
  Mat3 e;
  e << 0, -sy, cy * cp, 0, cy, sy * cp, 1, 0, -sp;
  EXPECT_LT((e * rates - w).norm(), 1e-12);
  for (int a = 0; a < 3; ++a) {
    Vec3 tp = th, tm = th, lp = l, lm = l;
    tp(a) += 1e-6;
    tm(a) -= 1e-6;
    lp(a) += 1e-6;
    lm(a) -= 1e-6;
    const Vec3 fdt = (CalcEulerRatesFromMomentum(tp, l, ii, nullptr, nullptr) -
                      CalcEulerRatesFromMomentum(tm, l, ii, nullptr, nullptr)) / 2e-6;
    const Vec3 fdl = (CalcEulerRatesFromMomentum(th, lp, ii, nullptr, nullptr) -
                      CalcEulerRatesFromMomentum(th, lm, ii, nullptr, nullptr)) / 2e-6;
    EXPECT_LT((fdt - tt.col(a)).norm(), 1e-7) << a;
    EXPECT_LT((fdl - tl.col(a)).norm(), 1e-7) << a;
  }
}

}  // namespace
}  // namespace aclm::planning
