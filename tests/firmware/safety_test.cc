#include "aclm/firmware/core/safety.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "aclm/testing/alloc_guard.h"

namespace aclm::firmware {
namespace {

using Inputs = std::array<RobotSafetyInputs, hal::kMaxRobots>;

class SafetyTest : public ::testing::Test {
 protected:
  SafetyTest() : safety_(2, SafetyConfig{}) {
    for (auto& r : robots_) r.hal_active = true;
    team_.plan_valid = true;
  }
  void Step(OperatorRequest req = OperatorRequest::kNone) {
    team_.request = req;
    safety_.Step(t_ += 2'000'000, team_, robots_);
    team_.request = OperatorRequest::kNone;
  }
  // boot → passive → damping → stand-up → ready for both robots.
  void BringToReady() {
    Step();
    Step(OperatorRequest::kEnable);
    Step(OperatorRequest::kStand);
    for (auto& r : robots_) r.stand_up_done = true;
    Step();
    ASSERT_TRUE(safety_.AllIn(Mode::kReady));
  }
  void BringToCarry() {
    BringToReady();
    Step(OperatorRequest::kCarry);
    ASSERT_TRUE(safety_.AllIn(Mode::kCarry));
  }
  std::int64_t t_ = 0;
  TeamSafety safety_;
  TeamSafetyInputs team_;
  Inputs robots_{};
};

TEST_F(SafetyTest, NominalSequenceAndTransitionLog) {
  Step();
  EXPECT_EQ(safety_.mode(0), Mode::kPassive);
  EXPECT_EQ(safety_.last_trigger(0), Trigger::kHalActive);
  Step(OperatorRequest::kEnable);
  EXPECT_EQ(safety_.mode(1), Mode::kDamping);
  Step(OperatorRequest::kStand);
  EXPECT_EQ(safety_.mode(0), Mode::kStandUp);
  Step();
  EXPECT_EQ(safety_.mode(0), Mode::kStandUp);  // not done yet
  robots_[0].stand_up_done = true;
  Step();
  EXPECT_EQ(safety_.mode(0), Mode::kReady);
  Step(OperatorRequest::kCarry);  // robot 1 still standing up: nobody carries
  EXPECT_EQ(safety_.mode(0), Mode::kReady);
  robots_[1].stand_up_done = true;
  Step();
  Step(OperatorRequest::kCarry);
  EXPECT_TRUE(safety_.AllIn(Mode::kCarry));
  EXPECT_EQ(safety_.last_trigger(1), Trigger::kOperatorCarry);
  // 5 transitions per robot, all logged in order.
  EXPECT_EQ(safety_.transition_count(), 10u);
  Transition tr;
  ASSERT_EQ(safety_.transitions().Pop(&tr), base::RtStatus::kOk);
  EXPECT_EQ(tr.from, Mode::kBoot);
  EXPECT_EQ(tr.to, Mode::kPassive);
  EXPECT_EQ(tr.robot, 0);
}

TEST_F(SafetyTest, StalePlanHoldsTheWholeTeam) {
  BringToCarry();
  team_.plan_age = 0.5;
  Step();
  EXPECT_TRUE(safety_.AllIn(Mode::kReady));
  EXPECT_EQ(safety_.last_trigger(0), Trigger::kStalePlan);
  EXPECT_EQ(safety_.last_trigger(1), Trigger::kStalePlan);
  Step(OperatorRequest::kCarry);  // still stale: no carry
  EXPECT_TRUE(safety_.AllIn(Mode::kReady));
  team_.plan_age = 0.01;
  Step(OperatorRequest::kCarry);
  EXPECT_TRUE(safety_.AllIn(Mode::kCarry));
}

TEST_F(SafetyTest, NoPlanNoCarry) {
  team_.plan_valid = false;
  BringToReady();
  Step(OperatorRequest::kCarry);
  EXPECT_TRUE(safety_.AllIn(Mode::kReady));
}

TEST_F(SafetyTest, MpcOverrunsHoldTheTeam) {
  BringToCarry();
  team_.mpc_consecutive_overruns = SafetyConfig{}.mpc_overrun_limit;
  Step();
  EXPECT_TRUE(safety_.AllIn(Mode::kReady));
  EXPECT_EQ(safety_.last_trigger(0), Trigger::kMpcOverruns);
}

TEST_F(SafetyTest, OperatorHoldAndStop) {
  BringToCarry();
  Step(OperatorRequest::kHold);
  EXPECT_TRUE(safety_.AllIn(Mode::kReady));
  EXPECT_EQ(safety_.last_trigger(0), Trigger::kOperatorHold);
  Step(OperatorRequest::kStop);
  EXPECT_TRUE(safety_.AllIn(Mode::kDamping));
  EXPECT_EQ(safety_.last_trigger(1), Trigger::kOperatorStop);
}

struct FaultCase {
  const char* name;
  void (*inject)(RobotSafetyInputs*);
  Trigger expected;
};

class SafetyFaultTest : public SafetyTest, public ::testing::WithParamInterface<FaultCase> {};

TEST_P(SafetyFaultTest, FaultLatchesAndTeammateDamps) {
  BringToCarry();
  GetParam().inject(&robots_[1]);
  Step();
  EXPECT_EQ(safety_.mode(1), Mode::kFault);
  EXPECT_EQ(safety_.last_trigger(1), GetParam().expected);
  EXPECT_EQ(safety_.mode(0), Mode::kDamping);
  EXPECT_EQ(safety_.last_trigger(0), Trigger::kTeammateFault);
  // Latched: reset does nothing while the cause persists.
  Step(OperatorRequest::kReset);
  EXPECT_EQ(safety_.mode(1), Mode::kFault);
  // Stand is refused while a teammate is faulted.
  Step(OperatorRequest::kStand);
  EXPECT_EQ(safety_.mode(0), Mode::kDamping);
  // Cause cleared, reset → damping.
  robots_[1] = RobotSafetyInputs{};
  robots_[1].hal_active = true;
  Step(OperatorRequest::kReset);
  EXPECT_EQ(safety_.mode(1), Mode::kDamping);
  EXPECT_EQ(safety_.last_trigger(1), Trigger::kOperatorReset);
}

INSTANTIATE_TEST_SUITE_P(
    EveryTrigger, SafetyFaultTest,
    ::testing::Values(
        FaultCase{"nan", [](RobotSafetyInputs* r) { r->finite = false; }, Trigger::kNaN},
        FaultCase{"nan_attitude",
                  [](RobotSafetyInputs* r) { r->roll = std::numeric_limits<double>::quiet_NaN(); },
                  Trigger::kNaN},
        FaultCase{"joint_limit", [](RobotSafetyInputs* r) { r->joint_limit_exceeded = true; },
                  Trigger::kJointLimit},
        FaultCase{"tilt_roll", [](RobotSafetyInputs* r) { r->roll = 0.9; }, Trigger::kBaseTilt},
        FaultCase{"tilt_pitch", [](RobotSafetyInputs* r) { r->pitch = -0.81; }, Trigger::kBaseTilt},
        FaultCase{"can_ladder", [](RobotSafetyInputs* r) { r->can_damping = true; },
                  Trigger::kCanFault},
        FaultCase{"hal_fault", [](RobotSafetyInputs* r) { r->hal_fault = true; },
                  Trigger::kHalFault}),
    [](const ::testing::TestParamInfo<FaultCase>& p) { return std::string(p.param.name); });

TEST_F(SafetyTest, TiltIsNoFaultBeforeTheRobotIsCommanded) {
  robots_[0].roll = 1.2;  // lying on its side at boot
  Step();
  Step(OperatorRequest::kEnable);
  EXPECT_EQ(safety_.mode(0), Mode::kDamping);
  Step(OperatorRequest::kStand);
  Step();
  EXPECT_EQ(safety_.mode(0), Mode::kFault);  // now it matters
  EXPECT_EQ(safety_.last_trigger(0), Trigger::kBaseTilt);
}

TEST_F(SafetyTest, StepAllocatesNothing) {
  Step();
  std::uint64_t before = safety_.transition_count();
  testing::AllocGuard guard;
  team_.request = OperatorRequest::kEnable;
  safety_.Step(t_ += 2'000'000, team_, robots_);
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_EQ(safety_.transition_count(), before + 2);  // the step did its work
}

// Issue 11 item 3: a fault's reason names the robot, the joint, the value and the limit, and
// formatting it allocates nothing (the supervisor runs on an RT thread).
TEST_F(SafetyTest, JointLimitReasonNamesRobotJointValueAndLimit) {
  BringToCarry();
  robots_[1].joint_limit_exceeded = true;
  robots_[1].limit_joint = hal::LegJoint(0, 2);  // lf_calf
  robots_[1].limit_q = -2.8125;
  robots_[1].limit_bound = -2.7;
  std::int64_t allocs;
  {
    testing::AllocGuard guard;
    Step();
    allocs = guard.allocations();
  }
  EXPECT_EQ(allocs, 0);
  ASSERT_EQ(safety_.mode(1), Mode::kFault);
  EXPECT_STREQ(safety_.last_reason(1), "joint limit: robot 1 lf_calf q = -2.812 rad, limit -2.700");
  EXPECT_STREQ(safety_.last_reason(0), "teammate fault: robot 0 damps, robot 1 faulted");
  // The same text travels in the transition record (to the log, LCM and the summary).
  Transition tr, last_fault{};
  while (safety_.transitions().Pop(&tr) == base::RtStatus::kOk) {
    if (tr.to == Mode::kFault) last_fault = tr;
  }
  EXPECT_EQ(last_fault.robot, 1);
  EXPECT_STREQ(last_fault.reason.data(), "joint limit: robot 1 lf_calf q = -2.812 rad, limit -2.700");
}

TEST_F(SafetyTest, TiltReasonGivesTheAngleAndTheLimit) {
  BringToCarry();
  robots_[0].pitch = -0.9125;
  Step();
  ASSERT_EQ(safety_.mode(0), Mode::kFault);
  EXPECT_STREQ(safety_.last_reason(0), "base tilt: robot 0 pitch = -0.912 rad, limit 0.800");
}

// The CAN backend in its fault state is its fault ladder latching damping: the reason names
// the ladder and its rung (the HAL's detail), not a generic "HAL fault".
TEST_F(SafetyTest, CanLadderFaultNamesItsRung) {
  BringToCarry();
  robots_[0].hal_fault = true;    // the CAN backend's lifecycle is kFault ...
  robots_[0].can_damping = true;  // ... because its ladder latched damping
  std::snprintf(robots_[0].hal_detail.data(), robots_[0].hal_detail.size(), "%s",
                "rung missing: motor 2 (lf_calf, bus 0, id 0x03) 10 consecutive ticks without a reply, limit 10");
  Step();
  ASSERT_EQ(safety_.mode(0), Mode::kFault);
  EXPECT_EQ(safety_.last_trigger(0), Trigger::kCanFault);
  EXPECT_STREQ(safety_.last_reason(0),
               "CAN fault ladder: robot 0 rung missing: motor 2 (lf_calf, bus 0, id 0x03) 10 consecutive ticks "
               "without a reply, limit 10");
}

TEST_F(SafetyTest, HoldAndNanReasonsSayWhat) {
  BringToCarry();
  team_.plan_age = 0.25;
  Step();
  EXPECT_STREQ(safety_.last_reason(0), "stale plan: plan age 0.250 s, limit 0.100 s");
  team_.plan_age = 0.0;
  Step(OperatorRequest::kCarry);
  ASSERT_TRUE(safety_.AllIn(Mode::kCarry));
  robots_[1].finite = false;
  SetNonfinite(&robots_[1], "command");
  Step();
  EXPECT_STREQ(safety_.last_reason(1), "NaN: robot 1 non-finite command");
}

TEST(SafetyLimits, FirstJointBeyondLimitsReportsTheThresholdCrossed) {
  hal::RobotState s{};
  std::array<double, hal::kJoints> lo{}, hi{};
  lo.fill(-1.0);
  hi.fill(1.0);
  double q = 0.0, bound = 0.0;
  EXPECT_EQ(FirstJointBeyondLimits(s, lo.data(), hi.data(), 0.1, &q, &bound), -1);
  s.joints[5].q = 1.05;  // inside the margin
  EXPECT_EQ(FirstJointBeyondLimits(s, lo.data(), hi.data(), 0.1, &q, &bound), -1);
  s.joints[7].q = -1.25;
  EXPECT_EQ(FirstJointBeyondLimits(s, lo.data(), hi.data(), 0.1, &q, &bound), 7);
  EXPECT_EQ(q, -1.25);
  EXPECT_DOUBLE_EQ(bound, -1.1);
  s.joints[3].q = 1.5;  // the first one wins
  EXPECT_EQ(FirstJointBeyondLimits(s, lo.data(), hi.data(), 0.1, &q, &bound), 3);
  EXPECT_DOUBLE_EQ(bound, 1.1);
}

TEST(SafetyCommand, DampingAndPassiveAreSendable) {
  hal::RobotCommand cmd;
  cmd.joints[0].kp = 50.0;
  ASSERT_TRUE(SafetyCommand(Mode::kFault, 2.0, &cmd));
  EXPECT_EQ(cmd.joints[0].kp, 0.0);
  EXPECT_EQ(cmd.joints[5].kd, 2.0);
  EXPECT_EQ(cmd.joints[5].tau_ff, 0.0);
  EXPECT_TRUE(hal::IsSendable(cmd));
  ASSERT_TRUE(SafetyCommand(Mode::kPassive, 2.0, &cmd));
  EXPECT_EQ(cmd.joints[5].kd, 0.0);
  EXPECT_FALSE(SafetyCommand(Mode::kCarry, 2.0, &cmd));
}

}  // namespace
}  // namespace aclm::firmware
