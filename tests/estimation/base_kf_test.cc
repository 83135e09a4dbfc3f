// The base Kalman filter on synthetic leg odometry: a static robot converges from a wrong
// start, a known accelerated motion with fixed feet is tracked, a swing foot's measurements
// carry no weight, non-finite input is refused with the state untouched, and a step does not
// allocate.
#include "aclm/control/estimation/base_kf.h"

#include <Eigen/LU>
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

// The filter's sparse, in-place update against the textbook dense Kalman equations
// (K = P Cᵀ (C P Cᵀ + R)⁻¹, x += K (y − C x), P ← (I − K C) P) on one step from a correlated P.
TEST(BaseKf, MatchesTheDenseKalmanEquations) {
  BaseKfParams params;
  params.slip_gate = 0.0;
  auto kf = std::make_unique<BaseKf>();
  const Eigen::Vector3d p(0.05, -0.02, 0.47), v(0.3, -0.1, 0.05);
  LegOdometry o = Odometry(p, v);
  o.stance_weight = {1.0, 0.0, 0.6, 1.0};
  o.ground_z = {0.04, 0.05, 0.04, std::nan("")};
  for (std::size_t f = 0; f < hal::kFeet; ++f) {
    o.u_F[f] = Eigen::Vector3d(0.01 * static_cast<double>(f), -0.005, 0.0);
    o.r_F[f] += Eigen::Vector3d(0.002, -0.001, 0.003) * static_cast<double>(f);
  }
  InitializeBaseKf(params, p, v, o, kf.get());
  // A few steps to build correlations, then the compared step.
  for (int k = 0; k < 5; ++k) {
    ASSERT_EQ(StepBaseKf(params, 0.002, Eigen::Vector3d(0.2, 0.1, -0.1), o, kf.get()), EstimatorStatus::kOk);
  }
  const double dt = 0.002;
  const Eigen::Vector3d a(0.4, -0.3, 0.2);
  // Dense reference: predict.
  KfState x = kf->x;
  KfCov P = kf->P;
  KfCov A = KfCov::Identity();
  A.block<3, 3>(0, 3) = dt * Eigen::Matrix3d::Identity();
  x.segment<3>(0) += dt * x.segment<3>(3) + 0.5 * dt * dt * a;
  x.segment<3>(3) += dt * a;
  for (int f = 0; f < hal::kFeet; ++f) {
    if (o.stance_weight[static_cast<std::size_t>(f)] > 0) x.segment<3>(6 + 3 * f) += dt * o.u_F[static_cast<std::size_t>(f)];
  }
  KfCov Q = KfCov::Zero();
  const double qa = params.accel_noise * params.accel_noise, qp = params.position_noise * params.position_noise;
  for (int i = 0; i < 3; ++i) {
    Q(i, i) = qp * dt + qa * dt * dt * dt / 3;
    Q(i, 3 + i) = Q(3 + i, i) = qa * dt * dt / 2;
    Q(3 + i, 3 + i) = qa * dt;
  }
  for (int f = 0; f < hal::kFeet; ++f) {
    const double w = o.stance_weight[static_cast<std::size_t>(f)];
    for (int i = 0; i < 3; ++i) {
      Q(6 + 3 * f + i, 6 + 3 * f + i) = (params.foot_stance_noise * params.foot_stance_noise +
                                         (1 - w) * params.foot_swing_noise * params.foot_swing_noise) * dt;
    }
  }
  P = A * P * A.transpose() + Q;
  // Dense reference: correct.
  Eigen::Matrix<double, kKfMeasurements, kKfStates> C = Eigen::Matrix<double, kKfMeasurements, kKfStates>::Zero();
  Eigen::Matrix<double, kKfMeasurements, 1> y = Eigen::Matrix<double, kKfMeasurements, 1>::Zero(), r;
  for (int f = 0; f < hal::kFeet; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    const double infl = 1 + (1 - o.stance_weight[fi]) * params.swing_inflation;
    C.block<3, 3>(3 * f, 0) = -Eigen::Matrix3d::Identity();
    C.block<3, 3>(3 * f, 6 + 3 * f) = Eigen::Matrix3d::Identity();
    C.block<3, 3>(12 + 3 * f, 3) = -Eigen::Matrix3d::Identity();
    y.segment<3>(3 * f) = o.r_F[fi];
    y.segment<3>(12 + 3 * f) = o.rdot_F[fi] - o.u_F[fi];
    r.segment<3>(3 * f).setConstant(params.foot_position_noise * params.foot_position_noise * infl);
    r.segment<3>(12 + 3 * f).setConstant(params.foot_velocity_noise * params.foot_velocity_noise * infl);
    const bool h = o.stance_weight[fi] > 0 && !std::isnan(o.ground_z[fi]);
    if (h) {
      C(24 + f, 6 + 3 * f + 2) = 1.0;
      y(24 + f) = o.ground_z[fi];
    }
    r(24 + f) = h ? params.ground_height_noise * params.ground_height_noise * infl : 1.0;
  }
  const Eigen::Matrix<double, kKfMeasurements, kKfMeasurements> S =
      C * P * C.transpose() + Eigen::Matrix<double, kKfMeasurements, kKfMeasurements>(r.asDiagonal());
  const Eigen::Matrix<double, kKfStates, kKfMeasurements> K = P * C.transpose() * S.inverse();
  x += K * (y - C * x);
  P = (KfCov::Identity() - K * C) * P;

  ASSERT_EQ(StepBaseKf(params, dt, a, o, kf.get()), EstimatorStatus::kOk);
  EXPECT_LT((kf->x - x).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT((kf->P - P).cwiseAbs().maxCoeff(), 1e-9 * P.cwiseAbs().maxCoeff());
}

TEST(BaseKf, SlipGateDropsADraggedFoot) {
  BaseKfParams params;
  auto kf = std::make_unique<BaseKf>();
  const Eigen::Vector3d p(0, 0, 0.48);
  InitializeBaseKf(params, p, Eigen::Vector3d::Zero(), Odometry(p, Eigen::Vector3d::Zero()), kf.get());
  // Foot 2 is flagged standing but is dragged backward at 0.6 m/s (lift-off): gated.
  LegOdometry o = Odometry(p, Eigen::Vector3d::Zero());
  o.rdot_F[2] = Eigen::Vector3d(-0.6, 0.0, 0.1);
  for (int k = 0; k < 20; ++k) {
    ASSERT_EQ(StepBaseKf(params, 0.002, Eigen::Vector3d::Zero(), o, kf.get()), EstimatorStatus::kOk);
    EXPECT_TRUE(kf->gated[2]);
    EXPECT_FALSE(kf->gated[0]);
  }
  EXPECT_LT(kf->x.segment<3>(3).norm(), 1e-3);  // the base did not pick up the drag
  EXPECT_EQ(kf->gated_count, 20);
  // With the gate off, the same foot pulls the velocity estimate.
  params.slip_gate = 0.0;
  for (int k = 0; k < 20; ++k) {
    ASSERT_EQ(StepBaseKf(params, 0.002, Eigen::Vector3d::Zero(), o, kf.get()), EstimatorStatus::kOk);
  }
  EXPECT_GT(kf->x(3), 0.05);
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
