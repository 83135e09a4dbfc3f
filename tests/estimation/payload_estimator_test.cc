// Payload from the grasp: exact pose/twist from consistent hands (nominal grasps from the
// handle offsets), averaging with noisy hands, the quaternion sign and yaw unwrap at ±π, a
// robot that lets go, non-finite input refused, no allocation.
#include "aclm/control/estimation/payload_estimator.h"

#include <gtest/gtest.h>

#include <cmath>

#include "aclm/control/robot_model.h"
#include "aclm/testing/alloc_guard.h"

namespace aclm::control::estimation {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Truth {
  Eigen::Vector3d p_W0, v_W0, w_W0;
  Eigen::Matrix3d R_W0;
};

// The hands of robots holding handles (p_PH, yaw) of a payload in motion `t`: the hand frame is
// the handle frame turned by π about z (the scene builder's grasp).
HandObservation Hand(const Truth& t, const Eigen::Vector3d& p_PH, double yaw) {
  const Eigen::Matrix3d R_PHand = Eigen::AngleAxisd(yaw + kPi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  HandObservation h;
  h.holding = true;
  h.R_WH = t.R_W0 * R_PHand;
  const Eigen::Vector3d r = t.R_W0 * p_PH;
  h.p_WH = t.p_W0 + r;
  h.w_WH = t.w_W0;
  h.v_WH = t.v_W0 + t.w_W0.cross(r);
  return h;
}

Truth Moving(double yaw) {
  Truth t;
  t.p_W0 = Eigen::Vector3d(1.0, -0.5, 0.8);
  t.v_W0 = Eigen::Vector3d(0.3, 0.1, -0.02);
  t.w_W0 = Eigen::Vector3d(0.05, -0.02, 0.4);
  t.R_W0 = YawPitchRollToRotation(Eigen::Vector3d(yaw, 0.05, -0.03));
  return t;
}

TEST(PayloadEstimator, ExactFromConsistentHands) {
  const Eigen::Vector3d h0(0.6, 0, 0.35), h1(-0.6, 0, 0.35);
  PayloadEstimator pe;
  pe.SetGrasp(0, NominalGraspOffset(h0, 0.0));
  pe.SetGrasp(1, NominalGraspOffset(h1, kPi));
  const Truth t = Moving(0.7);
  const std::array<HandObservation, 2> hands = {Hand(t, h0, 0.0), Hand(t, h1, kPi)};
  PayloadEstimate e;
  ASSERT_EQ(pe.Update(hands.data(), 2, &e), PayloadEstimateStatus::kOk);
  EXPECT_LT((e.p_W0 - t.p_W0).norm(), 1e-12);
  EXPECT_LT((e.R_W0 - t.R_W0).norm(), 1e-12);
  EXPECT_LT((e.v_W0 - t.v_W0).norm(), 1e-12);
  EXPECT_LT((e.w_W0 - t.w_W0).norm(), 1e-12);
  EXPECT_NEAR(e.ypr(0), 0.7, 1e-12);
  EXPECT_EQ(e.robots_used, 2);
  EXPECT_LT(e.position_spread, 1e-12);
  // The measured grasp equals the nominal one for an exact hand.
  const GraspOffset g = MeasuredGraspOffset(hands[1].p_WH, hands[1].R_WH, t.p_W0, t.R_W0);
  EXPECT_LT((g.p_H0 - pe.grasp(1).p_H0).norm(), 1e-12);
  EXPECT_LT((g.R_H0 - pe.grasp(1).R_H0).norm(), 1e-12);
}

TEST(PayloadEstimator, AveragesDisagreeingHandsAndReportsTheSpread) {
  const Eigen::Vector3d h0(0.6, 0, 0.35), h1(-0.6, 0, 0.35);
  PayloadEstimator pe;
  pe.SetGrasp(0, NominalGraspOffset(h0, 0.0));
  pe.SetGrasp(1, NominalGraspOffset(h1, kPi));
  const Truth t = Moving(0.0);
  std::array<HandObservation, 2> hands = {Hand(t, h0, 0.0), Hand(t, h1, kPi)};
  // Robot 0's base estimate is 2 cm high and 0.02 rad off in yaw, robot 1's 2 cm low.
  hands[0].p_WH.z() += 0.02;
  hands[1].p_WH.z() -= 0.02;
  hands[0].R_WH = Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitZ()).toRotationMatrix() * hands[0].R_WH;
  PayloadEstimate e;
  ASSERT_EQ(pe.Update(hands.data(), 2, &e), PayloadEstimateStatus::kOk);
  EXPECT_NEAR(e.p_W0.z(), t.p_W0.z(), 2e-3);  // heights cancel (the yaw error moves x, y only)
  EXPECT_NEAR(e.ypr(0), 0.01, 1e-4);          // half the yaw error
  EXPECT_GT(e.position_spread, 0.02);
  EXPECT_NEAR(e.angle_spread, 0.01, 1e-4);
}

TEST(PayloadEstimator, YawNearPiAveragesAndUnwraps) {
  const Eigen::Vector3d h0(0.6, 0, 0.35), h1(-0.6, 0, 0.35);
  PayloadEstimator pe;
  pe.SetGrasp(0, NominalGraspOffset(h0, 0.0));
  pe.SetGrasp(1, NominalGraspOffset(h1, kPi));
  // Robots see the yaw as π − 0.01 and −π + 0.01 (a naive mean of angles would say 0).
  Truth a = Moving(kPi - 0.01), b = Moving(-kPi + 0.01);
  std::array<HandObservation, 2> hands = {Hand(a, h0, 0.0), Hand(b, h1, kPi)};
  hands[1].p_WH = hands[0].p_WH + (Hand(a, h1, kPi).p_WH - Hand(a, h0, 0.0).p_WH);
  PayloadEstimate e;
  ASSERT_EQ(pe.Update(hands.data(), 2, &e), PayloadEstimateStatus::kOk);
  EXPECT_NEAR(std::abs(e.ypr(0)), kPi, 1e-3);
  EXPECT_NEAR(e.angle_spread, 0.01, 1e-4);
  // The payload keeps turning through +π for a full turn: the yaw is continuous.
  const double start = e.ypr(0);
  double prev = start;
  for (int k = 1; k <= 400; ++k) {
    const Truth t = Moving(kPi + 0.02 * k);
    const std::array<HandObservation, 2> h = {Hand(t, h0, 0.0), Hand(t, h1, kPi)};
    ASSERT_EQ(pe.Update(h.data(), 2, &e), PayloadEstimateStatus::kOk);
    EXPECT_LT(std::abs(e.ypr(0) - prev), 0.03) << k;
    prev = e.ypr(0);
  }
  // 8 rad further than the first estimate's branch of the yaw π.
  EXPECT_NEAR(e.ypr(0), start + std::remainder(kPi - start, 2 * kPi) + 8.0, 1e-6);
}

TEST(PayloadEstimator, HoldersOnlyAndNonFiniteRefused) {
  const Eigen::Vector3d h0(0.6, 0, 0.35), h1(-0.6, 0, 0.35);
  PayloadEstimator pe;
  pe.SetGrasp(0, NominalGraspOffset(h0, 0.0));
  pe.SetGrasp(1, NominalGraspOffset(h1, kPi));
  const Truth t = Moving(0.3);
  std::array<HandObservation, 2> hands = {Hand(t, h0, 0.0), Hand(t, h1, kPi)};
  hands[1].p_WH.x() += 1.0;  // robot 1 let go and walked off: not holding
  hands[1].holding = false;
  PayloadEstimate e;
  ASSERT_EQ(pe.Update(hands.data(), 2, &e), PayloadEstimateStatus::kOk);
  EXPECT_EQ(e.robots_used, 1);
  EXPECT_LT((e.p_W0 - t.p_W0).norm(), 1e-12);
  hands[0].holding = false;
  EXPECT_EQ(pe.Update(hands.data(), 2, &e), PayloadEstimateStatus::kNoHolder);
  EXPECT_LT((e.p_W0 - t.p_W0).norm(), 1e-12);  // the last good estimate
  hands[0].holding = true;
  hands[0].v_WH.y() = std::nan("");
  EXPECT_EQ(pe.Update(hands.data(), 2, &e), PayloadEstimateStatus::kNonFinite);
  EXPECT_TRUE(e.v_W0.allFinite());
  EXPECT_EQ(pe.Update(hands.data(), 0, &e), PayloadEstimateStatus::kInvalidCount);
}

TEST(PayloadEstimator, UpdateDoesNotAllocate) {
  const Eigen::Vector3d h0(0.6, 0, 0.35), h1(-0.6, 0, 0.35);
  PayloadEstimator pe;
  pe.SetGrasp(0, NominalGraspOffset(h0, 0.0));
  pe.SetGrasp(1, NominalGraspOffset(h1, kPi));
  const Truth t = Moving(0.3);
  const std::array<HandObservation, 2> hands = {Hand(t, h0, 0.0), Hand(t, h1, kPi)};
  PayloadEstimate e;
  PayloadEstimateStatus st;
  {
    aclm::testing::AllocGuard guard;
    st = pe.Update(hands.data(), 2, &e);
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_EQ(st, PayloadEstimateStatus::kOk);
  EXPECT_EQ(e.robots_used, 2);
}

}  // namespace
}  // namespace aclm::control::estimation
