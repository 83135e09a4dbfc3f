// The base Kalman filter on synthetic leg odometry: a static robot converges from a wrong
// start, a known accelerated motion with fixed feet is tracked, a swing foot's measurements
// carry no weight, non-finite input is refused with the state untouched, and a step does not
// allocate.
#include "aclm/control/estimation/base_kf.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "aclm/testing/alloc_guard.h"

namespace aclm::control::estimation {
namespace {

const std::array<Eigen::Vector3d, hal::kFeet> kFeetW = {
    Eigen::Vector3d(0.35, 0.2, 0.04), Eigen::Vector3d(0.35, -0.2, 0.04),
    Eigen::Vector3d(-0.35, 0.2, 0.04), Eigen::Vector3d(-0.35, -0.2, 0.04)};

// Leg odometry of a trunk at p with velocity v over feet fixed at kFeetW.
LegOdometry Odometry(const Eigen::Vector3d& p, const Eigen::Vector3d& v) {
  LegOdometry o;
  for (std::size_t f = 0; f < hal::kFeet; ++f) {
    o.r_F[f] = kFeetW[f] - p;
    o.rdot_F[f] = -v;
    o.stance_weight[f] = 1.0;
  }
  return o;
}

TEST(BaseKf, StaticRobotConvergesFromAWrongStart) {
  BaseKfParams params;
  auto kf = std::make_unique<BaseKf>();
  const Eigen::Vector3d p_true(0.1, -0.2, 0.5);
  // Start 3 cm off in every axis and moving at 0.2 m/s; the feet are placed from the wrong p.
  const Eigen::Vector3d p0 = p_true + Eigen::Vector3d(0.03, -0.03, 0.03);
  InitializeBaseKf(params, p0, Eigen::Vector3d(0.2, 0.2, 0.0), Odometry(p_true, Eigen::Vector3d::Zero()), kf.get());
  const Eigen::Vector3d a = Eigen::Vector3d::Zero();
  for (int k = 0; k < 1000; ++k) {
    ASSERT_EQ(StepBaseKf(params, 0.002, a, Odometry(p_true, Eigen::Vector3d::Zero()), kf.get()),
              EstimatorStatus::kOk);
  }
  // Velocity is observed directly; position relative to the feet too, but the absolute offset
  // of base + feet together is unobservable without the ground anchor: it stays.
  EXPECT_LT(kf->x.segment<3>(3).norm(), 1e-3);
  const Eigen::Vector3d offset = kf->x.segment<3>(0) - p_true;
  for (int f = 0; f < hal::kFeet; ++f) {
    const Eigen::Vector3d foot_rel = kf->x.segment<3>(6 + 3 * f) - kf->x.segment<3>(0);
    EXPECT_LT((foot_rel - (kFeetW[static_cast<std::size_t>(f)] - p_true)).norm(), 1e-4);
  }
  EXPECT_LT(offset.norm(), 0.06);
  // With the flat-ground anchor the height converges too.
  params.ground_height_measurement = true;
  for (int k = 0; k < 2000; ++k) {
    ASSERT_EQ(StepBaseKf(params, 0.002, a, Odometry(p_true, Eigen::Vector3d::Zero()), kf.get()),
              EstimatorStatus::kOk);
  }
  EXPECT_NEAR(kf->x(2), p_true.z(), 2e-3);
  // The covariance stays symmetric and positive.
  EXPECT_LT((kf->P - kf->P.transpose()).norm(), 1e-12);
  EXPECT_GT(kf->P.diagonal().minCoeff(), 0.0);
}

TEST(BaseKf, TracksAKnownAcceleratedMotionOverFixedFeet) {
  BaseKfParams params;
  auto kf = std::make_unique<BaseKf>();
  Eigen::Vector3d p(0, 0, 0.48), v(0, 0, 0);
  InitializeBaseKf(params, p, v, Odometry(p, v), kf.get());
  const double dt = 0.002;
  double max_p = 0.0, max_v = 0.0;
  for (int k = 0; k < 2500; ++k) {  // 5 s of a sway: a(t) = −A ω² sin(ω t) per axis
    const double t = k * dt;
    const Eigen::Vector3d a(-0.05 * 9.0 * std::sin(3.0 * t), -0.03 * 16.0 * std::sin(4.0 * t),
                            -0.02 * 25.0 * std::sin(5.0 * t));
    // Exact integration of the same discretization the filter uses (the truth for the check).
    p += v * dt + 0.5 * a * dt * dt;
    v += a * dt;
    ASSERT_EQ(StepBaseKf(params, dt, a, Odometry(p, v), kf.get()), EstimatorStatus::kOk);
    max_p = std::max(max_p, (kf->x.segment<3>(0) - p).norm());
    max_v = std::max(max_v, (kf->x.segment<3>(3) - v).norm());
  }
  EXPECT_LT(max_p, 1e-3);
  EXPECT_LT(max_v, 1e-3);
}

TEST(BaseKf, SwingFootMeasurementsCarryNoWeight) {
  BaseKfParams params;
  auto kf = std::make_unique<BaseKf>();
  const Eigen::Vector3d p(0, 0, 0.48);
  InitializeBaseKf(params, p, Eigen::Vector3d::Zero(), Odometry(p, Eigen::Vector3d::Zero()), kf.get());
  // Foot 1 swings: its kinematics say it moves fast upward and forward; the base must not move.
  for (int k = 0; k < 200; ++k) {
    LegOdometry o = Odometry(p, Eigen::Vector3d::Zero());
    o.stance_weight[1] = 0.0;
    o.r_F[1] += Eigen::Vector3d(0.001 * k, 0.0, 0.0005 * k);
    o.rdot_F[1] = Eigen::Vector3d(0.5, 0.0, 0.25);
    ASSERT_EQ(StepBaseKf(params, 0.002, Eigen::Vector3d::Zero(), o, kf.get()), EstimatorStatus::kOk);
  }
  EXPECT_LT((kf->x.segment<3>(0) - p).norm(), 2e-3);
  EXPECT_LT(kf->x.segment<3>(3).norm(), 0.02);
  // And its foot state followed the swing foot (large process noise, weak but unopposed rows).
  const Eigen::Vector3d foot1 = kf->x.segment<3>(6 + 3);
  EXPECT_GT(foot1.x() - kFeetW[1].x(), 0.1);
}

TEST(BaseKf, NonFiniteInputIsRefusedAndTheStateIsUntouched) {
  BaseKfParams params;
  auto kf = std::make_unique<BaseKf>();
  const Eigen::Vector3d p(0, 0, 0.48);
  LegOdometry o = Odometry(p, Eigen::Vector3d::Zero());
  EXPECT_EQ(StepBaseKf(params, 0.002, Eigen::Vector3d::Zero(), o, kf.get()),
            EstimatorStatus::kNotInitialized);
  InitializeBaseKf(params, p, Eigen::Vector3d::Zero(), o, kf.get());
  ASSERT_EQ(StepBaseKf(params, 0.002, Eigen::Vector3d::Zero(), o, kf.get()), EstimatorStatus::kOk);
  const KfState x = kf->x;
  const KfCov P = kf->P;
  LegOdometry bad = o;
  bad.rdot_F[2].y() = std::nan("");
  EXPECT_EQ(StepBaseKf(params, 0.002, Eigen::Vector3d::Zero(), bad, kf.get()),
            EstimatorStatus::kInvalidInput);
  EXPECT_EQ(StepBaseKf(params, 0.002, Eigen::Vector3d(0, std::numeric_limits<double>::infinity(), 0), o,
                       kf.get()),
            EstimatorStatus::kInvalidInput);
  EXPECT_EQ(StepBaseKf(params, -0.002, Eigen::Vector3d::Zero(), o, kf.get()),
            EstimatorStatus::kInvalidInput);
  EXPECT_EQ(kf->x, x);
  EXPECT_EQ(kf->P, P);
  // A filter whose covariance became NaN (e.g. memory corruption) reports it and restores.
  kf->P(4, 4) = std::nan("");
  const KfCov P_bad = kf->P;
  EXPECT_EQ(StepBaseKf(params, 0.002, Eigen::Vector3d::Zero(), o, kf.get()),
            EstimatorStatus::kNonFinite);
  EXPECT_TRUE(kf->x.allFinite());
  EXPECT_EQ(kf->x, x);
  EXPECT_TRUE(std::isnan(kf->P(4, 4)) && P_bad.hasNaN());
}

TEST(BaseKf, StepDoesNotAllocate) {
  BaseKfParams params;
  params.ground_height_measurement = true;
  auto kf = std::make_unique<BaseKf>();
  const Eigen::Vector3d p(0, 0, 0.48);
  InitializeBaseKf(params, p, Eigen::Vector3d::Zero(), Odometry(p, Eigen::Vector3d::Zero()), kf.get());
  const LegOdometry o = Odometry(p + Eigen::Vector3d(0.01, 0, 0), Eigen::Vector3d(0.1, 0, 0));
  const KfState before = kf->x;
  EstimatorStatus st;
  {
    aclm::testing::AllocGuard guard;
    st = StepBaseKf(params, 0.002, Eigen::Vector3d(0.1, 0, 0), o, kf.get());
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_EQ(st, EstimatorStatus::kOk);
  EXPECT_GT((kf->x - before).norm(), 1e-6);  // the step did its work
}

}  // namespace
}  // namespace aclm::control::estimation
