// The team supervisor (firmware/src/runtime/team_supervisor.cc) on its hand-offs alone, without
// threads or a simulator: the automatic sequence to carry, the stop sequence on a signal, a
// fault ending the run with stop_on_fault — each Step under the allocation guard.
#include "aclm/firmware/runtime/team_supervisor.h"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <memory>

#include "aclm/testing/alloc_guard.h"

namespace aclm::firmware {
namespace {

constexpr std::int64_t kPeriodNs = 2'000'000;

class TeamSupervisorTest : public ::testing::Test {
 protected:
  static constexpr int kRobots = 2;
  void Make(bool stop_on_fault = false) {
    TeamSupervisorConfig c;
    c.robots = kRobots;
    c.stop_on_fault = stop_on_fault;
    c.shutdown_damping_s = 0.2;
    SupervisorLinks l;
    for (int i = 0; i < kRobots; ++i) {
      const auto k = static_cast<std::size_t>(i);
      l.robot[k] = SupervisorRobotLink{&safety_in_[k], &mode_[k], &hal_reset_[k]};
    }
    l.plan_stamp_ns = &plan_stamp_;
    l.mpc_consecutive_overruns = &overruns_;
    l.slots = slots_.get();
    l.stop_signal = &stop_signal_;
    l.release_signal = &release_;
    l.log_transitions = &log_;
    sup_ = std::make_unique<TeamSupervisor>(c, l);
  }
  // One period: every robot publishes healthy inputs (stand-up done once it stands up), a
  // fresh plan, then the supervisor steps.
  void Period() {
    t_ += kPeriodNs;
    for (int i = 0; i < kRobots; ++i) {
      const auto k = static_cast<std::size_t>(i);
      RobotSafetyInputs& in = safety_in_[k].WriteSlot();
      in = RobotSafetyInputs{};
      in.hal_active = true;
      in.finite = !(i == 0 && nan_robot0_);
      SetNonfinite(&in, in.finite ? nullptr : "command");
      in.stand_up_done = static_cast<Mode>(mode_[k].load()) == Mode::kStandUp;
      safety_in_[k].Publish();
    }
    plan_stamp_.store(t_);
    sup_->Step(t_);
  }
  Mode ModeOf(int i) const { return static_cast<Mode>(mode_[static_cast<std::size_t>(i)].load()); }

  std::array<base::TripleBuffer<RobotSafetyInputs>, kRobots> safety_in_{};
  std::array<std::atomic<std::uint8_t>, kRobots> mode_{};
  std::array<std::atomic<bool>, kRobots> hal_reset_{};
  std::atomic<std::int64_t> plan_stamp_{-1};
  std::atomic<int> overruns_{0};
  std::unique_ptr<TelemetrySlots> slots_ = std::make_unique<TelemetrySlots>();
  std::atomic<int> stop_signal_{0};
  std::atomic<int> release_{0};
  TransitionLogRing log_;
  std::unique_ptr<TeamSupervisor> sup_;
  std::int64_t t_ = 0;
  bool nan_robot0_ = false;
};

TEST_F(TeamSupervisorTest, SequencesTheTeamToCarryWithoutAllocating) {
  Make();
  testing::AllocGuard guard;
  for (int k = 0; k < 400; ++k) Period();
  EXPECT_EQ(guard.allocations(), 0);
  for (int i = 0; i < kRobots; ++i) EXPECT_EQ(ModeOf(i), Mode::kCarry) << "robot " << i;
  // Both rings saw the same transitions, the first leaving boot.
  Transition first, tel;
  ASSERT_EQ(log_.Pop(&first), base::RtStatus::kOk);
  ASSERT_EQ(sup_->telemetry_transitions()->Pop(&tel), base::RtStatus::kOk);
  EXPECT_EQ(first.from, Mode::kBoot);
  EXPECT_EQ(tel.t_ns, first.t_ns);
  EXPECT_EQ(tel.to, first.to);
  EXPECT_FALSE(sup_->stop_requested());
  EXPECT_LT(sup_->stop_at_ns(), 0);
}

TEST_F(TeamSupervisorTest, SignalDampsThenEndsTheLoopsAfterTheShutdownDamping) {
  Make();
  for (int k = 0; k < 400; ++k) Period();
  ASSERT_EQ(ModeOf(0), Mode::kCarry);
  stop_signal_.store(15);
  const std::int64_t t_stop = t_ + kPeriodNs;
  testing::AllocGuard guard;
  Period();
  EXPECT_TRUE(sup_->stopping());
  EXPECT_TRUE(sup_->stop_requested());
  for (int i = 0; i < kRobots; ++i) EXPECT_EQ(ModeOf(i), Mode::kDamping) << "robot " << i;
  while (sup_->stop_at_ns() < 0 && t_ < t_stop + 1'000'000'000) Period();
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_EQ(sup_->stop_at_ns(), t_stop + 200'000'000);  // 0.2 s of damping
  EXPECT_FALSE(sup_->stopped_on_fault());
}

TEST_F(TeamSupervisorTest, FaultEndsTheRunWithStopOnFault) {
  Make(/*stop_on_fault=*/true);
  for (int k = 0; k < 400; ++k) Period();
  ASSERT_EQ(ModeOf(1), Mode::kCarry);
  nan_robot0_ = true;
  testing::AllocGuard guard;
  Period();
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_EQ(ModeOf(0), Mode::kFault);
  EXPECT_EQ(ModeOf(1), Mode::kDamping);  // the teammate never carries alone
  EXPECT_TRUE(sup_->stop_requested());
  EXPECT_TRUE(sup_->stopped_on_fault());
  EXPECT_EQ(sup_->safety().mode(0), Mode::kFault);
}

TEST_F(TeamSupervisorTest, DurationEndIsIgnoredDuringAStopSequence) {
  Make();
  Period();
  sup_->EndByDuration(t_);
  EXPECT_EQ(sup_->stop_at_ns(), t_);
  Make();
  stop_signal_.store(2);
  Period();
  sup_->EndByDuration(t_);
  EXPECT_LT(sup_->stop_at_ns(), 0);  // the stop sequence ends the loops itself
}

}  // namespace
}  // namespace aclm::firmware
