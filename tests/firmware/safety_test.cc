#include "aclm/firmware/safety.h"

#include <gtest/gtest.h>

#include <cmath>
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
