#include "aclm/planning/payload_ocp.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cstdlib>

#include "aclm/planning/robot_model.h"

namespace aclm::planning {
namespace {

constexpr int kR = 2;

PayloadState SamplePayload() {
  PayloadState x;
  x << 0.1, 0.2, 0.8, 0.2, -0.1, 0.05, 0.4, 0.05, -0.03, 0.02, 0.1, -0.05;
  return x;
}
PayloadInput<kR> SampleWrench() {
  PayloadInput<kR> u;
  u << 1.0, -0.5, 15.2, 0.1, -0.2, 0.003, -0.7, 0.4, 14.1, 0.05, 0.1, -0.002;
  return u;
}

TEST(PayloadModel, LinearizationMatchesFiniteDifferences) {
  PayloadParams p;
  const double dt = 0.01;
  const PayloadState x0 = SamplePayload();
  PayloadState x1 = x0;
  x1(6) += 0.01;
  x1(10) -= 0.02;
  const PayloadInput<kR> u = SampleWrench();
  LqStage<12, 6 * kR> lq;
  LinearizePayloadStep<kR>(p, dt, x0, u, x1, &lq);
  auto G = [&](const PayloadState& a, const PayloadInput<kR>& v, const PayloadState& b) {
    return PayloadState(b - a - dt * PayloadFlow<kR>(p, b, v));
  };
  Eigen::Matrix<double, 12, 12> g1;
  Eigen::Matrix<double, 12, 6 * kR> gu;
  const double e = 1e-6;
  for (int i = 0; i < 12; ++i) {
    PayloadState a = x1, b = x1;
    a(i) += e;
    b(i) -= e;
    g1.col(i) = (G(x0, u, a) - G(x0, u, b)) / (2 * e);
  }
  for (int i = 0; i < 6 * kR; ++i) {
    PayloadInput<kR> a = u, b = u;
    a(i) += e;
    b(i) -= e;
    gu.col(i) = (G(x0, a, x1) - G(x0, b, x1)) / (2 * e);
  }
  const Eigen::Matrix<double, 12, 12> inv = g1.inverse();  // G_x0 = −I
  EXPECT_LT((lq.A - inv).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_LT((lq.B - (-inv * gu)).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((lq.b - (-inv * G(x0, u, x1))).cwiseAbs().maxCoeff(), 1e-9);
}

// The Schur-complement inverse of the attitude block against Eigen's pivoted LU inverse of
// the assembled 6×6 block: equal to rounding (relative 1e-14 of the largest entry; the two
// differ by a few ulps), and M·M⁻¹ = I to 1e-14, over blocks of the real linearization's
// magnitudes (T_θ, T_l ~ 1, L_θ ~ 10: forces of tens of newtons on arms of ~1 m) and dt.
TEST(PayloadModel, AttitudeBlockSchurInverseEqualsTheLuInverseToRounding) {
  std::srand(14);
  double worst = 0.0;
  for (const double dt : {0.005, 0.01, 0.02, 0.05}) {
    for (int trial = 0; trial < 200; ++trial) {
      const Mat3 t_theta = Mat3::Random();
      const Mat3 t_l = 2.0 * Mat3::Random();
      const Mat3 l_theta = 20.0 * Mat3::Random();
      Eigen::Matrix<double, 6, 6> m6;
      m6 << Mat3::Identity() - dt * t_theta, -dt * t_l, -dt * l_theta, Mat3::Identity();
      const Eigen::Matrix<double, 6, 6> lu = m6.inverse();
      const Eigen::Matrix<double, 6, 6> w = InvertPayloadAttitudeBlock(dt, t_theta, t_l, l_theta);
      const double rel = (w - lu).cwiseAbs().maxCoeff() / lu.cwiseAbs().maxCoeff();
      worst = std::max(worst, rel);
      ASSERT_LT(rel, 1e-14) << "dt " << dt << " trial " << trial;
      ASSERT_LT((m6 * w - Eigen::Matrix<double, 6, 6>::Identity()).cwiseAbs().maxCoeff(), 1e-14);
    }
  }
  EXPECT_GT(worst, 0.0);  // the two do round differently (the test compares two computations)
}

// LinearizePayloadStep writes only A's and B's entries that can be nonzero (the rest stay
// LqStage's initial zeros): a stage linearized at one point and then at another holds exactly
// what a fresh stage linearized at the second point holds.
TEST(PayloadModel, RelinearizationLeavesNothingOfThePreviousPoint) {
  PayloadParams p;
  const double dt = 0.01;
  const PayloadState xa = SamplePayload();
  PayloadState xb = xa;
  xb.segment<3>(6) += Vec3(0.3, -0.1, 0.08);
  xb.segment<3>(9) += Vec3(-0.2, 0.15, 0.05);
  const PayloadInput<kR> ua = SampleWrench();
  const PayloadInput<kR> ub = -0.7 * ua;
  LqStage<12, 6 * kR> reused, fresh;
  LinearizePayloadStep<kR>(p, dt, xa, ua, xa, &reused);
  LinearizePayloadStep<kR>(p, dt, xb, ub, xb, &reused);
  LinearizePayloadStep<kR>(p, dt, xb, ub, xb, &fresh);
  EXPECT_TRUE(reused.A == fresh.A);
  EXPECT_TRUE(reused.B == fresh.B);
  EXPECT_TRUE(reused.b == fresh.b);
  EXPECT_TRUE(fresh.S.isZero(0.0));
  EXPECT_TRUE((fresh.A.topRightCorner<6, 6>().isZero(0.0)) && (fresh.A.bottomLeftCorner<6, 6>().isZero(0.0)));
}

// Coupled team dynamics written independently of the split models: payload driven by −f_ih,
// −τ_ih of the robots (paper eq. raw_payload_dynamics with τ inside the sum).
TEST(PayloadModel, SplitDynamicsWithCopiesReproduceTheCoupledDynamics) {
  PayloadParams pp;
  RobotParams rp;
  const PayloadState x0 = SamplePayload();
  RobotOcpState xr[kR];
  RobotOcpInput ur[kR];
  for (int i = 0; i < kR; ++i) {
    xr[i].setZero();
    xr[i].segment<3>(0) = Vec3(1.5 - 3.0 * i, 0.1, 0.49);
    xr[i].segment<3>(6) = Vec3(3.14159265358979323846 * (1 - i), 0.02, -0.01);
    xr[i].segment<3>(9) = Vec3(0.1, 0.2, -0.1);
    for (int j = 0; j < 4; ++j) xr[i].segment<3>(12 + 3 * j) = xr[i].segment<3>(0) + Vec3(0.3 * (j < 2 ? 1 : -1), 0.2 * (j % 2 ? -1 : 1), -0.49);
    ur[i].setRandom();
    ur[i].segment<3>(24) = Vec3(0.5 * i, -0.3, -14.0 - i);
    ur[i].segment<3>(27) = Vec3(0.2, -0.1 * i, 0.003);
  }
  // Copies with f̄ = −f, τ̄ = −τ.
  PayloadInput<kR> u0;
  for (int i = 0; i < kR; ++i) u0.segment<6>(6 * i) = -ur[i].segment<6>(24);
  const PayloadState split = PayloadFlow<kR>(pp, x0, u0);
  // Coupled, by hand.
  const Mat3 R0 = RotationFromZyx(x0.segment<3>(6));
  Vec3 f = Vec3::Zero(), t = Vec3::Zero();
  for (int i = 0; i < kR; ++i) {
    const Vec3 ph = x0.segment<3>(0) + R0 * pp.handle_B[static_cast<std::size_t>(i)];
    f += -ur[i].segment<3>(24);
    t += (ph - x0.segment<3>(0)).cross(Vec3(-ur[i].segment<3>(24))) - ur[i].segment<3>(27);
  }
  EXPECT_LT((split.segment<3>(3) - (f / pp.mass + Vec3(0, 0, -kGravity))).norm(), 1e-12);
  EXPECT_LT((split.segment<3>(9) - t).norm(), 1e-12);
  // Robot side at the handle position of the coupled state: the total linear momentum
  // rate of robots + payload with g = 0 and no foot forces is zero, and the angular momentum
  // about the world origin is conserved.
  Vec3 pdot = pp.mass * (split.segment<3>(3) - Vec3(0, 0, -kGravity));
  Vec3 hdot = split.segment<3>(9) + x0.segment<3>(0).cross(pdot);
  for (int i = 0; i < kR; ++i) {
    RobotOcpInput u = ur[i];
    u.segment<12>(0).setZero();
    const Vec3 ph = HandlePosition(pp, x0, i);
    const RobotOcpState dx = RobotFlow(rp, xr[i], u, ph);
    const Vec3 fi = rp.mass * (dx.segment<3>(3) - Vec3(0, 0, -kGravity));
    pdot += fi;
    hdot += dx.segment<3>(9) + xr[i].segment<3>(0).cross(fi);
  }
  EXPECT_LT(pdot.norm(), 1e-10);
  EXPECT_LT(hdot.norm(), 1e-10);
}

}  // namespace
}  // namespace aclm::planning
