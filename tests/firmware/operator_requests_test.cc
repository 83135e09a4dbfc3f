// The supervisor's request arbiter (firmware/include/aclm/firmware/core/operator_requests.h) driving
// the real state machine: the operator stop latches until a local release, and re-arming after
// a fault is opt-in (issue 13).
#include "aclm/firmware/core/operator_requests.h"

#include <gtest/gtest.h>

#include "aclm/testing/alloc_guard.h"

namespace aclm::firmware {
namespace {

class ArbiterTest : public ::testing::Test {
 protected:
  explicit ArbiterTest(RequestArbiterSettings s = {}) : arbiter_(s), safety_(2, SafetyConfig{}) {
    for (auto& r : robots_) r.hal_active = true;
    team_.plan_valid = true;
  }
  // One supervisor period: the arbiter's request, then the state machine's step.
  OperatorRequest Period(OperatorRequest popped = OperatorRequest::kNone, bool stop_flag = false,
                         bool release = false) {
    team_.request = arbiter_.Decide(popped, stop_flag, release, safety_);
    safety_.Step(t_ += 2'000'000, team_, robots_);
    return team_.request;
  }
  void RunPeriods(int n) {
    for (int k = 0; k < n; ++k) {
      (void)Period();
      if (safety_.AllIn(Mode::kStandUp)) for (auto& r : robots_) r.stand_up_done = true;
    }
  }
  RequestArbiter arbiter_;
  TeamSafety safety_;
  TeamSafetyInputs team_;
  std::array<RobotSafetyInputs, hal::kMaxRobots> robots_{};
  std::int64_t t_ = 0;
};

TEST_F(ArbiterTest, SequencesTheTeamToCarry) {
  RunPeriods(8);
  EXPECT_TRUE(safety_.AllIn(Mode::kCarry));
}

TEST_F(ArbiterTest, OperatorStopLatchesUntilTheLocalRelease) {
  RunPeriods(8);
  ASSERT_TRUE(safety_.AllIn(Mode::kCarry));
  EXPECT_EQ(Period(OperatorRequest::kStop), OperatorRequest::kStop);
  EXPECT_TRUE(safety_.AllIn(Mode::kDamping));
  // A remote stand or carry does not re-arm the team (it used to clear the stop).
  EXPECT_EQ(Period(OperatorRequest::kStand), OperatorRequest::kStop);
  EXPECT_EQ(Period(OperatorRequest::kCarry), OperatorRequest::kStop);
  RunPeriods(20);
  EXPECT_TRUE(safety_.AllIn(Mode::kDamping));
  EXPECT_TRUE(arbiter_.stop_latched());
  // The local release: the sequencer resumes (no fault was seen).
  (void)Period(OperatorRequest::kNone, false, true);
  EXPECT_FALSE(arbiter_.stop_latched());
  RunPeriods(8);
  EXPECT_TRUE(safety_.AllIn(Mode::kCarry));
}

TEST_F(ArbiterTest, LatchedStopFlagFromAFullQueueStillStops) {
  RunPeriods(8);
  EXPECT_EQ(Period(OperatorRequest::kNone, true), OperatorRequest::kStop);
  EXPECT_TRUE(safety_.AllIn(Mode::kDamping));
}

TEST_F(ArbiterTest, NoAutomaticReArmAfterAFaultAndReset) {
  RunPeriods(8);
  ASSERT_TRUE(safety_.AllIn(Mode::kCarry));
  robots_[1].joint_limit_exceeded = true;
  (void)Period();
  ASSERT_EQ(safety_.mode(1), Mode::kFault);
  robots_[1] = RobotSafetyInputs{};
  robots_[1].hal_active = true;
  EXPECT_EQ(Period(OperatorRequest::kReset), OperatorRequest::kReset);
  EXPECT_EQ(safety_.mode(1), Mode::kDamping);
  RunPeriods(20);  // the sequencer used to stand the team up again here
  EXPECT_TRUE(safety_.AllIn(Mode::kDamping));
  EXPECT_FALSE(arbiter_.sequencer_armed());
  // An explicit operator stand still works.
  (void)Period(OperatorRequest::kStand);
  EXPECT_TRUE(safety_.AllIn(Mode::kStandUp));
}

class RearmTest : public ArbiterTest {
 protected:
  RearmTest() : ArbiterTest(RequestArbiterSettings{true, true}) {}
};

TEST_F(RearmTest, OptedInReArmSequencesBackToCarry) {
  RunPeriods(8);
  robots_[0].finite = false;
  (void)Period();
  ASSERT_EQ(safety_.mode(0), Mode::kFault);
  robots_[0] = RobotSafetyInputs{};
  robots_[0].hal_active = true;
  (void)Period(OperatorRequest::kReset);
  for (auto& r : robots_) r.stand_up_done = false;
  RunPeriods(12);
  EXPECT_TRUE(safety_.AllIn(Mode::kCarry));
}

// Issue 13: a reset used to be acked and change nothing for a HAL fault (ResetFault was never
// called). The HAL is reset by its wbc thread a few periods later; the reset request stays in
// force until then, so one operator reset is enough.
TEST_F(ArbiterTest, OneResetClearsAHalFaultOnceTheHalHasReset) {
  RunPeriods(8);
  robots_[0].hal_fault = true;
  robots_[0].can_damping = true;
  (void)Period();
  ASSERT_EQ(safety_.mode(0), Mode::kFault);
  EXPECT_TRUE(NeedsHalReset(safety_.mode(0), robots_[0]));
  EXPECT_FALSE(NeedsHalReset(safety_.mode(1), robots_[1]));
  EXPECT_EQ(Period(OperatorRequest::kReset), OperatorRequest::kReset);
  EXPECT_EQ(safety_.mode(0), Mode::kFault);  // the HAL has not reset yet
  for (int k = 0; k < 3; ++k) EXPECT_EQ(Period(), OperatorRequest::kReset);
  robots_[0].hal_fault = false;  // the wbc thread's ResetFault + Activate went through
  robots_[0].can_damping = false;
  (void)Period();
  EXPECT_EQ(safety_.mode(0), Mode::kDamping);
  EXPECT_EQ(safety_.last_trigger(0), Trigger::kOperatorReset);
  EXPECT_EQ(Period(), OperatorRequest::kNone);  // no fault left: the reset is over
}

TEST_F(ArbiterTest, DecideAllocatesNothing) {
  RunPeriods(3);
  OperatorRequest r;
  std::int64_t allocs;
  {
    testing::AllocGuard guard;
    r = arbiter_.Decide(OperatorRequest::kStop, false, false, safety_);
    allocs = guard.allocations();
  }
  EXPECT_EQ(allocs, 0);
  EXPECT_EQ(r, OperatorRequest::kStop);
  EXPECT_TRUE(arbiter_.stop_latched());
}

// A team that keeps being held (here: its plan goes stale) is resumed at most resume_limit
// times within the window; then it stays in ready until the operator's carry, which resumes
// it and starts a fresh count. After the window has passed the sequencer resumes again.
TEST_F(ArbiterTest, TheSequencerStopsResumingATeamThatKeepsBeingHeld) {
  RunPeriods(8);
  ASSERT_TRUE(safety_.AllIn(Mode::kCarry));
  const auto hold_and_release = [&] {
    team_.plan_valid = false;
    RunPeriods(2);
    EXPECT_TRUE(safety_.AllIn(Mode::kReady));
    team_.plan_valid = true;
    RunPeriods(3);
  };
  for (int k = 0; k < 3; ++k) {
    hold_and_release();
    EXPECT_TRUE(safety_.AllIn(Mode::kCarry)) << "resume " << k + 1;
  }
  EXPECT_EQ(arbiter_.resumes(), 3);
  EXPECT_EQ(arbiter_.resumes_refused(), 0);
  hold_and_release();  // the fourth within 10 s: not resumed
  EXPECT_TRUE(safety_.AllIn(Mode::kReady));
  RunPeriods(100);
  EXPECT_TRUE(safety_.AllIn(Mode::kReady));
  EXPECT_EQ(arbiter_.resumes_refused(), 1);
  // The operator's carry resumes, and is not counted as the sequencer's.
  EXPECT_EQ(Period(OperatorRequest::kCarry), OperatorRequest::kCarry);
  RunPeriods(2);
  EXPECT_TRUE(safety_.AllIn(Mode::kCarry));
  EXPECT_EQ(arbiter_.resumes(), 3);
  for (int k = 0; k < 3; ++k) hold_and_release();  // a fresh count: three more
  EXPECT_TRUE(safety_.AllIn(Mode::kCarry));
  EXPECT_EQ(arbiter_.resumes(), 6);
  // Once the window has passed since the oldest of the last three, it resumes again.
  RunPeriods(5000);
  hold_and_release();
  EXPECT_TRUE(safety_.AllIn(Mode::kCarry));
  EXPECT_EQ(arbiter_.resumes(), 7);
  EXPECT_EQ(arbiter_.resumes_refused(), 1);
  // Decide stays an RT entry point.
  testing::AllocGuard guard;
  hold_and_release();
  EXPECT_EQ(guard.allocations(), 0);
}

}  // namespace
}  // namespace aclm::firmware
