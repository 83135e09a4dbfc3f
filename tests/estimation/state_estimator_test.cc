// The estimator pipeline on the robot's MJCF: initialization puts the trunk at the stand
// height, a static robot stays put with all feet in contact, the foot-force estimate inverts
// the leg rows of the equations of motion, bad input is a counted fault that never reaches the
// output, and an update does not allocate.
#include "aclm/control/estimation/state_estimator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "aclm/control/wbc.h"
#include "aclm/testing/alloc_guard.h"

namespace aclm::control::estimation {
namespace {

std::string ModelPath() {
  const char* src = std::getenv("ACLM_SOURCE_DIR");
  return std::string(src ? src : ".") + "/sim_hal/models/b1_z1.xml";
}

std::shared_ptr<const RobotModel> LoadModel() {
  std::string error;
  auto m = RobotModel::Load(ModelPath(), &error);
  EXPECT_NE(m, nullptr) << error;
  return m;
}

// The stand keyframe at rest: IMU level, accelerometer reading +g, joint torques that make
// each foot push `f_foot` (world) into the ground, from an independent model instance.
hal::RobotState Standing(const Eigen::Vector3d& f_foot, std::int64_t stamp_ns = 0) {
  auto model = LoadModel();
  const VecQ q = model->stand_qpos();
  hal::RobotState s;
  s.stamp_ns = stamp_ns;
  for (int j = 0; j < hal::kJoints; ++j) s.joints[static_cast<std::size_t>(j)].q = q(7 + j);
  s.imu.valid = true;
  s.imu.quat_wxyz = {q(3), q(4), q(5), q(6)};
  s.imu.accel = {0.0, 0.0, 9.81};
  RobotKinematics kin;
  RobotModelData data(model);
  EXPECT_EQ(data.Update(q, VecV::Zero(), &kin), ModelStatus::kOk);
  for (int f = 0; f < hal::kFeet; ++f) {
    const int col = 6 + 3 * f;
    const Eigen::Vector3d tau =
        kin.h.segment<3>(col) - kin.J_foot[static_cast<std::size_t>(f)].block<3, 3>(0, col).transpose() * f_foot;
    for (int k = 0; k < 3; ++k) s.joints[static_cast<std::size_t>(col - 6 + k)].tau_est = tau(k);
  }
  return s;
}

TEST(StateEstimator, InitializesAtTheStandHeightAndStaysPut) {
  StateEstimatorParams params;
  StateEstimator est(LoadModel(), params);
  const double mg4 = 60.909 * 9.81 / 4;
  hal::RobotState s = Standing(Eigen::Vector3d(0, 0, mg4));
  ASSERT_EQ(est.Initialize(s, 1.0, -2.0, 0.04), EstimatorStatus::kOk);
  // The keyframe's feet sphere centres are at 0.04 m: the trunk at its keyframe height.
  const VecQ q = LoadModel()->stand_qpos();
  EXPECT_NEAR(est.estimate().p_WB.z(), q(2), 1e-3);
  EXPECT_NEAR(est.estimate().p_WB.x(), 1.0, 1e-12);
  StateEstimate e;
  for (int k = 0; k < 1000; ++k) {
    s.stamp_ns = 2000000LL * (k + 1);
    ASSERT_EQ(est.Update(s, GaitHint{}, &e), EstimatorStatus::kOk) << k;
  }
  EXPECT_LT((e.p_WB - Eigen::Vector3d(1.0, -2.0, q(2))).norm(), 2e-3);
  EXPECT_LT(e.v_WB.norm(), 1e-3);
  for (int f = 0; f < hal::kFeet; ++f) {
    EXPECT_TRUE(e.contact.contact[static_cast<std::size_t>(f)]);
    EXPECT_NEAR(e.f_WF[static_cast<std::size_t>(f)].z(), mg4, 1e-6 * mg4);
  }
  EXPECT_LT(e.ypr.norm(), 1e-9);
  EXPECT_EQ(est.updates(), 1000);
  EXPECT_EQ(est.fault_count(), 0);
  // The WBC input.
  BaseState base;
  ToBaseState(e, &base);
  EXPECT_EQ(base.p_WB, e.p_WB);
}

TEST(StateEstimator, GroundRowsUseTheTerrainHeightUnderTheFeet) {
  // Standing on a 0.2 m platform: with the terrain height in the hint the height holds; without
  // it the flat-ground default (feet at 0.04 m) pulls the estimate down to the floor.
  const double mg4 = 60.909 * 9.81 / 4;
  hal::RobotState s = Standing(Eigen::Vector3d(0, 0, mg4));
  const double z_stand = LoadModel()->stand_qpos()(2);
  for (const bool with_terrain : {true, false}) {
    StateEstimator est(LoadModel(), StateEstimatorParams{});
    s.stamp_ns = 0;
    ASSERT_EQ(est.Initialize(s, 0.0, 0.0, 0.24), EstimatorStatus::kOk);
    GaitHint hint;
    if (with_terrain) hint.terrain_z = {0.2, 0.2, 0.2, 0.2};
    StateEstimate e;
    for (int k = 0; k < 1500; ++k) {
      s.stamp_ns = 2000000LL * (k + 1);
      ASSERT_EQ(est.Update(s, hint, &e), EstimatorStatus::kOk);
    }
    if (with_terrain) {
      EXPECT_NEAR(e.p_WB.z(), z_stand + 0.2, 2e-3);
    } else {
      EXPECT_LT(e.p_WB.z(), z_stand + 0.05);  // pulled most of the way to the floor
    }
  }
}

TEST(StateEstimator, FootForceInvertsTheLegEquationsOfMotion) {
  StateEstimatorParams params;
  params.force_uses_acceleration = false;
  StateEstimator est(LoadModel(), params);
  const Eigen::Vector3d f(12.0, -30.0, 140.0);
  hal::RobotState s = Standing(f);
  ASSERT_EQ(est.Initialize(s, 0.0, 0.0, 0.04), EstimatorStatus::kOk);
  s.stamp_ns = 2000000;
  StateEstimate e;
  ASSERT_EQ(est.Update(s, GaitHint{}, &e), EstimatorStatus::kOk);
  for (int k = 0; k < hal::kFeet; ++k) {
    EXPECT_LT((e.f_WF[static_cast<std::size_t>(k)] - f).norm(), 1e-6) << "foot " << k;
  }
  // A foot whose torques show no load is detected as lifted within a few cycles, even with
  // the foot still at ground height (force alone is decisive without the gait cue).
  for (int k = 0; k < 3; ++k) s.joints[static_cast<std::size_t>(k)].tau_est = 0.0;
  Eigen::Vector3d h_leg;
  {
    auto model = LoadModel();
    RobotKinematics kin;
    RobotModelData data(model);
    ASSERT_EQ(data.Update(model->stand_qpos(), VecV::Zero(), &kin), ModelStatus::kOk);
    h_leg = kin.h.segment<3>(6);
  }
  for (int k = 0; k < 3; ++k) s.joints[static_cast<std::size_t>(k)].tau_est = h_leg(k);
  est.mutable_params().contact.use_height = false;
  for (int k = 0; k < 20; ++k) {
    s.stamp_ns += 2000000;
    ASSERT_EQ(est.Update(s, GaitHint{}, &e), EstimatorStatus::kOk);
  }
  EXPECT_FALSE(e.contact.contact[0]);
  EXPECT_TRUE(e.contact.contact[1]);
}

TEST(StateEstimator, BadInputIsACountedFaultAndNeverAnOutput) {
  StateEstimator est(LoadModel(), StateEstimatorParams{});
  hal::RobotState s = Standing(Eigen::Vector3d(0, 0, 150.0), 1000000);
  StateEstimate e;
  EXPECT_EQ(est.Update(s, GaitHint{}, &e), EstimatorStatus::kNotInitialized);
  ASSERT_EQ(est.Initialize(s, 0.0, 0.0, 0.04), EstimatorStatus::kOk);
  s.stamp_ns += 2000000;
  ASSERT_EQ(est.Update(s, GaitHint{}, &e), EstimatorStatus::kOk);
  const StateEstimate good = e;
  EXPECT_EQ(est.Update(s, GaitHint{}, &e), EstimatorStatus::kStaleInput);  // same stamp
  const std::int64_t faults = est.fault_count();

  struct Case {
    const char* what;
    void (*spoil)(hal::RobotState*);
  };
  const Case cases[] = {
      {"joint q NaN", [](hal::RobotState* r) { r->joints[4].q = std::nan(""); }},
      {"joint dq inf", [](hal::RobotState* r) { r->joints[13].dq = std::numeric_limits<double>::infinity(); }},
      {"tau NaN", [](hal::RobotState* r) { r->joints[8].tau_est = std::nan(""); }},
      {"gyro NaN", [](hal::RobotState* r) { r->imu.gyro[1] = std::nan(""); }},
      {"accel NaN", [](hal::RobotState* r) { r->imu.accel[2] = std::nan(""); }},
      {"quat NaN", [](hal::RobotState* r) { r->imu.quat_wxyz[0] = std::nan(""); }},
      {"quat not unit", [](hal::RobotState* r) { r->imu.quat_wxyz = {0.5, 0.0, 0.0, 0.0}; }},
      {"imu invalid", [](hal::RobotState* r) { r->imu.valid = false; }},
      {"joint q 2^30 rad", [](hal::RobotState* r) { r->joints[2].q = 1073741824.0; }},
      {"joint q past its range", [](hal::RobotState* r) { r->joints[14].q = 1.0; }},  // arm_3: [-2.88, 0]
  };
  int n = 0;
  for (const Case& c : cases) {
    hal::RobotState bad = s;
    bad.stamp_ns += 2000000;
    c.spoil(&bad);
    e.p_WB.setConstant(std::nan(""));
    EXPECT_EQ(est.Update(bad, GaitHint{}, &e), EstimatorStatus::kInvalidInput) << c.what;
    EXPECT_TRUE(e.p_WB.allFinite()) << c.what;
    EXPECT_EQ(e.p_WB, good.p_WB) << c.what;
    EXPECT_EQ(est.last_fault(), EstimatorStatus::kInvalidInput);
    ++n;
  }
  EXPECT_EQ(est.fault_count(), faults + n);
  // And it recovers on the next good reading.
  s.stamp_ns += 2000000;
  EXPECT_EQ(est.Update(s, GaitHint{}, &e), EstimatorStatus::kOk);
}

// Issue 13: a gap longer than max_dt (50 ms) is one counted fault, and the estimator resumes
// on the next reading; it used to lock out for good (the last stamp never advanced).
TEST(StateEstimator, GapLongerThanMaxDtIsOneFaultThenItResumes) {
  StateEstimator est(LoadModel(), StateEstimatorParams{});
  hal::RobotState s = Standing(Eigen::Vector3d(0, 0, 150.0), 1000000);
  ASSERT_EQ(est.Initialize(s, 0.0, 0.0, 0.04), EstimatorStatus::kOk);
  StateEstimate e;
  s.stamp_ns += 2000000;
  ASSERT_EQ(est.Update(s, GaitHint{}, &e), EstimatorStatus::kOk);
  const std::int64_t faults = est.fault_count();
  s.stamp_ns += 200000000;  // 200 ms without a reading
  EXPECT_EQ(est.Update(s, GaitHint{}, &e), EstimatorStatus::kInvalidInput);
  EXPECT_EQ(est.fault_count(), faults + 1);
  for (int k = 0; k < 5; ++k) {
    s.stamp_ns += 2000000;
    EXPECT_EQ(est.Update(s, GaitHint{}, &e), EstimatorStatus::kOk) << "reading " << k << " after the gap";
  }
  EXPECT_EQ(e.stamp_ns, s.stamp_ns);
  EXPECT_TRUE(e.p_WB.allFinite());
  EXPECT_EQ(est.fault_count(), faults + 1);
  // A stamp that goes back is a fault too, and the estimator resumes from it.
  s.stamp_ns -= 10000000;
  EXPECT_EQ(est.Update(s, GaitHint{}, &e), EstimatorStatus::kInvalidInput);
  s.stamp_ns += 2000000;
  EXPECT_EQ(est.Update(s, GaitHint{}, &e), EstimatorStatus::kOk);
}

TEST(StateEstimator, UpdateDoesNotAllocate) {
  StateEstimator est(LoadModel(), StateEstimatorParams{});
  hal::RobotState s = Standing(Eigen::Vector3d(0, 0, 150.0), 1000000);
  ASSERT_EQ(est.Initialize(s, 0.0, 0.0, 0.04), EstimatorStatus::kOk);
  GaitHint gait;
  gait.valid = true;
  gait.planned_contact = {true, false, false, true};
  gait.phase = {0.3, 0.3, 0.3, 0.3};
  s.stamp_ns += 2000000;
  ASSERT_EQ(est.Update(s, gait, nullptr), EstimatorStatus::kOk);
  s.stamp_ns += 2000000;
  s.joints[2].dq = 0.4;
  s.imu.gyro = {0.01, -0.02, 0.03};
  StateEstimate e;
  EstimatorStatus st;
  {
    aclm::testing::AllocGuard guard;
    st = est.Update(s, gait, &e);
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_EQ(st, EstimatorStatus::kOk);
  EXPECT_EQ(est.updates(), 2);
  EXPECT_EQ(e.stamp_ns, s.stamp_ns);
}

TEST(UnwrapYaw, ContinuesAcrossPi) {
  EXPECT_NEAR(UnwrapYaw(-3.1, 3.1), 2 * 3.14159265358979323846 - 3.1, 1e-12);
  EXPECT_NEAR(UnwrapYaw(3.1, -3.1 + 4 * 3.14159265358979323846), 3.1 + 2 * 3.14159265358979323846, 1e-12);
  EXPECT_NEAR(UnwrapYaw(0.2, 0.1), 0.2, 1e-12);
}
}  // namespace
}  // namespace aclm::control::estimation
