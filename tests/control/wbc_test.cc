// WBC on the robot MJCF: static standing (forces carry the weight, EoM residual), trot stance
// (level-1 tasks exact, lower levels do not degrade them), an infeasible wrench request
// (slacks, not failure), and the allocation guard on a full cycle.
#include "aclm/control/wbc.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "aclm/testing/alloc_guard.h"

namespace aclm::control {
namespace {

std::string ModelPath() {
  const char* src = std::getenv("ACLM_SOURCE_DIR");
  return std::string(src ? src : ".") + "/sim_hal/models/b1_z1.xml";
}

struct Scene {
  std::unique_ptr<Wbc> wbc;
  hal::RobotState joints;
  BaseState base;
  WbcReference ref;
  hal::RobotCommand cmd;
};

// The stand keyframe at rest; the reference holds the current pose.
Scene MakeStanding() {
  std::string error;
  auto model = RobotModel::Load(ModelPath(), &error);
  EXPECT_NE(model, nullptr) << error;
  Scene s;
  const VecQ q = model->stand_qpos();
  s.wbc = std::make_unique<Wbc>(std::move(model), WbcSettings{});
  s.base.p_WB = q.head<3>();
  s.base.quat_WB = {q(3), q(4), q(5), q(6)};
  for (int j = 0; j < hal::kJoints; ++j) {
    s.joints.joints[static_cast<std::size_t>(j)].q = q(7 + j);
    s.joints.joints[static_cast<std::size_t>(j)].dq = 0.0;
  }
  EXPECT_EQ(s.wbc->UpdateModel(s.joints, s.base), ModelStatus::kOk);
  const RobotKinematics& k = s.wbc->kinematics();
  s.ref.r = k.p_com;
  s.ref.ypr = RotationToYawPitchRoll(k.R_trunk);
  for (int f = 0; f < hal::kFeet; ++f) {
    s.ref.p_foot[static_cast<std::size_t>(f)] = k.p_foot[static_cast<std::size_t>(f)];
    s.ref.v_foot[static_cast<std::size_t>(f)].setZero();
    s.ref.a_foot[static_cast<std::size_t>(f)].setZero();
    s.ref.f_foot[static_cast<std::size_t>(f)] = Eigen::Vector3d(0, 0, k.mass * 9.81 / 4);
  }
  s.ref.p_hand = k.p_hand;
  s.ref.R_hand = k.R_hand;
  s.ref.q_gripper = q(7 + hal::kGripperJoint);
  return s;
}

TEST(Wbc, StandingCarriesTheWeightWithExactEquationsOfMotion) {
  Scene s = MakeStanding();
  ASSERT_EQ(s.wbc->Step(s.joints, s.base, s.ref, &s.cmd), WbcStatus::kOk);
  const WbcDiagnostics& d = s.wbc->diagnostics();
  EXPECT_LE(d.eom_residual, 1e-8);
  EXPECT_EQ(d.num_vars, kNv + 12 + 6);
  double fz = 0.0;
  for (const auto& f : s.wbc->foot_forces()) fz += f.z();
  const double weight = s.wbc->kinematics().mass * 9.81;
  // Level 2 asks zero base acceleration and is feasible: the feet carry exactly the weight.
  EXPECT_NEAR(fz, weight, 1e-6 * weight);
  EXPECT_LT(s.wbc->qdd().head<6>().norm(), 1e-6);
  EXPECT_TRUE(hal::IsSendable(s.cmd));
  for (int j = 0; j < hal::kJoints; ++j) {
    EXPECT_LE(std::abs(s.cmd.joints[static_cast<std::size_t>(j)].tau_ff),
              s.wbc->model().limits().tau_max[static_cast<std::size_t>(j)]);
  }
}

TEST(Wbc, TrotStanceMeetsLevelOneExactly) {
  Scene s = MakeStanding();
  s.ref.stance = {true, false, false, true};  // LF + RH stance
  s.ref.p_foot[1].z() += 0.05;
  s.ref.p_foot[2].z() += 0.05;
  s.ref.r.x() += 0.02;  // a base error to track
  for (int f : {0, 3}) s.ref.f_foot[static_cast<std::size_t>(f)].z() *= 2.0;
  ASSERT_EQ(s.wbc->Step(s.joints, s.base, s.ref, &s.cmd), WbcStatus::kOk);
  const RobotKinematics& k = s.wbc->kinematics();
  EXPECT_EQ(s.wbc->diagnostics().num_vars, kNv + 6 + 6);
  EXPECT_LE(s.wbc->diagnostics().eom_residual, 1e-8);
  for (int f : {0, 3}) {
    const std::size_t fi = static_cast<std::size_t>(f);
    const Eigen::Vector3d a = k.J_foot[fi] * s.wbc->qdd() + k.Jdv_foot[fi];
    EXPECT_LT(a.norm(), 1e-8) << "stance foot " << f << " accelerates";
    const Eigen::Vector3d& fc = s.wbc->foot_forces()[fi];
    EXPECT_GE(fc.z(), 5.0 - 1e-9);
    EXPECT_LE(std::abs(fc.x()), 0.5 * fc.z() + 1e-9);
    EXPECT_LE(std::abs(fc.y()), 0.5 * fc.z() + 1e-9);
  }
  for (int f : {1, 2}) EXPECT_EQ(s.wbc->foot_forces()[static_cast<std::size_t>(f)].norm(), 0.0);
  // The hand wrench (level 1) is tracked exactly: zero here.
  EXPECT_LT(s.wbc->hand_wrench().norm(), 1e-8);
  // Level 3 (force tracking) may not degrade level 2: the level-2 residual equals what a
  // solve without level 3 gives.
  const double level2 = s.wbc->solution().level[2].eq_residual;
  EXPECT_GT(s.wbc->solution().level[1].free_dims, 0);
  std::string error;
  auto model2 = RobotModel::Load(ModelPath(), &error);
  ASSERT_NE(model2, nullptr);
  WbcSettings no_level3;
  no_level3.w_force = 0.0;
  no_level3.w_qdd = 0.0;
  Wbc other(std::move(model2), no_level3);
  hal::RobotCommand cmd2;
  ASSERT_EQ(other.Step(s.joints, s.base, s.ref, &cmd2), WbcStatus::kOk);
  EXPECT_NEAR(level2, other.solution().level[2].eq_residual, 1e-7 * (1.0 + level2));
}

TEST(Wbc, InfeasibleWrenchGivesSlacksNotFailure) {
  Scene s = MakeStanding();
  s.ref.f_hand = Eigen::Vector3d(0, 0, -5000.0);  // far beyond the arm's torque limits
  ASSERT_EQ(s.wbc->Step(s.joints, s.base, s.ref, &s.cmd), WbcStatus::kOk);
  EXPECT_LE(s.wbc->diagnostics().eom_residual, 1e-8);
  EXPECT_GT(s.wbc->solution().level[1].eq_residual + s.wbc->solution().level[1].ineq_violation, 1.0);
  EXPECT_TRUE(hal::IsSendable(s.cmd));
  EXPECT_GT(s.wbc->diagnostics().torque_clamped, 0);
}

// A joint moving into its range's end is braked by the joint-limit rows of level 2 so that
// q + q̇ T + ½ q̈ T² stays inside, here the wrist yaw (arm_5) at 0.02 rad from its upper
// bound moving towards it at 0.5 rad/s with no task that asks it to stop (the hand task off:
// level 3 alone would keep q̈ ≈ 0 and the joint would run past the bound in 40 ms).
TEST(Wbc, JointLimitRowsBrakeAJointRunningIntoItsBound) {
  Scene s = MakeStanding();
  constexpr int kJoint = hal::kLegJoints + 4;  // arm_5
  const double q_max = s.wbc->model().limits().q_max[kJoint];
  s.joints.joints[kJoint].q = q_max - 0.02;
  s.joints.joints[kJoint].dq = 0.5;
  s.ref.hand_pose_task = false;
  ASSERT_EQ(s.wbc->Step(s.joints, s.base, s.ref, &s.cmd), WbcStatus::kOk);
  const double T = s.wbc->settings().joint_limit_horizon;
  const double qdd_bound = 2.0 / (T * T) * (0.02 - 0.5 * T);  // < 0: it must brake
  ASSERT_LT(qdd_bound, 0.0);
  EXPECT_LE(s.wbc->qdd()(6 + kJoint), qdd_bound + 1e-6);
  EXPECT_LE(s.wbc->diagnostics().eom_residual, 1e-8);
  // Every other joint at rest inside its range stays unbraked by its rows: the rows are
  // inactive away from the bounds.
  for (int j = 0; j < hal::kLegJoints + hal::kArmJoints; ++j) {
    if (j == kJoint) continue;
    const auto ji = static_cast<std::size_t>(j);
    const double q = s.joints.joints[ji].q;
    EXPECT_LE(s.wbc->qdd()(6 + j), 2.0 / (T * T) * (s.wbc->model().limits().q_max[ji] - q) + 1e-6) << j;
    EXPECT_GE(s.wbc->qdd()(6 + j), 2.0 / (T * T) * (s.wbc->model().limits().q_min[ji] - q) - 1e-6) << j;
  }
}

TEST(Wbc, CycleDoesNotAllocate) {
  Scene s = MakeStanding();
  s.ref.stance = {false, true, true, false};
  s.ref.p_foot[0].z() += 0.05;
  s.ref.p_foot[3].z() += 0.05;
  ASSERT_EQ(s.wbc->Step(s.joints, s.base, s.ref, &s.cmd), WbcStatus::kOk);
  s.joints.joints[2].dq = 0.3;  // a different state: the warm-started solve does real work
  s.base.v_WB.x() = 0.05;
  WbcStatus st;
  {
    aclm::testing::AllocGuard guard;
    st = s.wbc->Step(s.joints, s.base, s.ref, &s.cmd);
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_EQ(st, WbcStatus::kOk);
  EXPECT_GT(s.wbc->diagnostics().hqp_iterations, 0);
  EXPECT_LE(s.wbc->diagnostics().eom_residual, 1e-8);
}

// A stance switch (four feet → trot → four feet) carries the HQP's warm start over to the new
// variables and rows (Wbc::CarryWarmStartOver) instead of dropping it: allocation-free, and the
// answer is the one a WBC solving that cycle cold gives.
TEST(Wbc, StanceSwitchCarriesTheWarmStartOverWithoutAllocating) {
  Scene s = MakeStanding();
  ASSERT_EQ(s.wbc->Step(s.joints, s.base, s.ref, &s.cmd), WbcStatus::kOk);
  s.joints.joints[2].dq = 0.3;
  s.base.v_WB.x() = 0.05;
  WbcReference trot = s.ref;
  trot.stance = {false, true, true, false};
  trot.p_foot[0].z() += 0.05;
  trot.p_foot[3].z() += 0.05;
  for (const WbcReference* ref : {&trot, &s.ref}) {
    WbcStatus st;
    {
      aclm::testing::AllocGuard guard;
      st = s.wbc->Step(s.joints, s.base, *ref, &s.cmd);
      EXPECT_EQ(guard.allocations(), 0);
    }
    ASSERT_EQ(st, WbcStatus::kOk);
    Scene cold = MakeStanding();
    ASSERT_EQ(cold.wbc->Step(s.joints, s.base, *ref, &cold.cmd), WbcStatus::kOk);
    for (int j = 0; j < hal::kJoints; ++j) {
      const double t = cold.wbc->tau()(j);
      EXPECT_NEAR(s.wbc->tau()(j), t, 1e-6 * (1.0 + std::abs(t))) << "joint " << j;
    }
  }
}

TEST(Wbc, NonFiniteStateFallsBackToASendableCommand) {
  Scene s = MakeStanding();
  ASSERT_EQ(s.wbc->Step(s.joints, s.base, s.ref, &s.cmd), WbcStatus::kOk);
  const hal::RobotCommand good = s.cmd;
  s.joints.joints[4].q = std::nan("");
  EXPECT_EQ(s.wbc->Step(s.joints, s.base, s.ref, &s.cmd), WbcStatus::kModelFault);
  EXPECT_TRUE(hal::IsSendable(s.cmd));
  EXPECT_EQ(s.cmd.joints[4].q_des, good.joints[4].q_des);
  EXPECT_EQ(s.wbc->diagnostics().faults, 1);
}

}  // namespace
}  // namespace aclm::control
