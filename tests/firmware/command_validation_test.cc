#include "aclm/firmware/core/command_validation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "aclm/testing/alloc_guard.h"

namespace aclm::firmware {
namespace {

GoalCommand Goal(std::int64_t seq, double x) {
  GoalCommand g;
  g.seq = seq;
  g.position[0] = x;
  g.position[2] = 0.8;
  return g;
}

void ExpectRefused(const ValidationResult& r, CommandRefusal code, const char* text) {
  EXPECT_EQ(r.refusal, code);
  EXPECT_NE(std::strstr(r.text, text), nullptr) << "reason: " << r.text;
}

TEST(CommandValidation, AcceptsAValidGoal) {
  CommandValidator v(CommandLimits{});
  const ValidationResult r = v.ValidateGoal(Goal(1, 5.0), 0.0, 0, 0.0);
  EXPECT_TRUE(r.ok()) << r.text;
  EXPECT_STREQ(r.text, "");
}

TEST(CommandValidation, RefusesNonFinite) {
  CommandValidator v(CommandLimits{});
  GoalCommand g = Goal(1, 1.0);
  g.position[1] = std::numeric_limits<double>::quiet_NaN();
  ExpectRefused(v.ValidateGoal(g, 0.0, 0, 0.0), CommandRefusal::kNonFinite, "position.y");
  g = Goal(2, 1.0);
  g.yaw = std::numeric_limits<double>::infinity();
  ExpectRefused(v.ValidateGoal(g, 0.0, 0, 0.0), CommandRefusal::kNonFinite, "yaw");
}

TEST(CommandValidation, RefusesOutOfRange) {
  CommandValidator v(CommandLimits{});
  ExpectRefused(v.ValidateGoal(Goal(1, 80.0), 0.0, 0, 0.0), CommandRefusal::kOutOfWorkspace,
                "position.x = 80.000");
  GoalCommand low = Goal(2, 1.0);
  low.position[2] = 0.05;
  ExpectRefused(v.ValidateGoal(low, 0.0, 0, 0.0), CommandRefusal::kOutOfWorkspace, "position.z");
  GoalCommand spin = Goal(3, 1.0);
  spin.yaw = 10.0;
  ExpectRefused(v.ValidateGoal(spin, 0.0, 0, 0.0), CommandRefusal::kOutOfWorkspace, "yaw change");
  GoalCommand fast = Goal(4, 1.0);
  fast.max_speed = 3.0;
  ExpectRefused(v.ValidateGoal(fast, 0.0, 0, 0.0), CommandRefusal::kSpeedOutOfRange, "max_speed");
}

TEST(CommandValidation, RateLimitAndOrdering) {
  CommandValidator v(CommandLimits{});
  ASSERT_TRUE(v.ValidateGoal(Goal(10, 1.0), 1.00, 0, 0.0).ok());
  ExpectRefused(v.ValidateGoal(Goal(11, 2.0), 1.05, 0, 0.0), CommandRefusal::kRateLimited, "min 0.100");
  ExpectRefused(v.ValidateGoal(Goal(10, 2.0), 1.50, 0, 0.0), CommandRefusal::kDuplicate, "seq 10");
  EXPECT_TRUE(v.ValidateGoal(Goal(12, 2.0), 1.20, 0, 0.0).ok());
}

TEST(CommandValidation, ModeRequests) {
  CommandLimits limits;
  limits.robots = 2;
  CommandValidator v(limits);
  ExpectRefused(v.ValidateMode({0, 1, 5, 2}, 0.0, 0), CommandRefusal::kUnknownRobot, "robot 5");
  ExpectRefused(v.ValidateMode({0, 2, -1, 9}, 0.0, 0), CommandRefusal::kUnknownRequest, "request 9");
  ExpectRefused(v.ValidateMode({0, 3, 1, 3}, 0.0, 0), CommandRefusal::kWrongMode, "whole team");
  EXPECT_TRUE(v.ValidateMode({0, 4, -1, 2}, 0.0, 0).ok());
  ExpectRefused(v.ValidateMode({0, 5, -1, 3}, 0.01, 0), CommandRefusal::kRateLimited, "");
  // Stop: per robot allowed, never rate limited.
  EXPECT_TRUE(v.ValidateMode({0, 6, 1, 5}, 0.02, 0).ok());
}

// Issue 13, sequence poisoning: a seq outside [1, 2^53] or far ahead of the last one is
// refused, so one bad message cannot make every later command "not newer".
TEST(CommandValidation, HugeSeqDoesNotPoisonTheOrder) {
  CommandValidator v(CommandLimits{});
  ASSERT_TRUE(v.ValidateGoal(Goal(1, 1.0), 1.0, 0, 0.0).ok());
  ExpectRefused(v.ValidateGoal(Goal(std::numeric_limits<std::int64_t>::max(), 2.0), 2.0, 0, 0.0),
                CommandRefusal::kBadSequence, "outside [1, 2^53]");
  ExpectRefused(v.ValidateGoal(Goal(5'000'000, 2.0), 3.0, 0, 0.0), CommandRefusal::kBadSequence,
                "jumps more than 1000000");
  EXPECT_TRUE(v.ValidateGoal(Goal(5, 2.0), 4.0, 0, 0.0).ok());  // the sender's next goal still works
  ExpectRefused(v.ValidateGoal(Goal(-3, 2.0), 5.0, 0, 0.0), CommandRefusal::kBadSequence, "seq -3");
}

// A stop is accepted with any seq, and does not move the order: a stop with INT64_MIN must not
// re-open replay of older mode requests.
TEST(CommandValidation, StopWithAnySeqIsAcceptedAndDoesNotReopenReplay) {
  CommandValidator v(CommandLimits{});
  ASSERT_TRUE(v.ValidateMode({0, 10, -1, 2}, 1.0, 0).ok());
  EXPECT_TRUE(v.ValidateMode({0, std::numeric_limits<std::int64_t>::min(), -1, 5}, 2.0, 0).ok());
  ExpectRefused(v.ValidateMode({0, 9, -1, 3}, 3.0, 0), CommandRefusal::kDuplicate, "seq 9 is not newer than 10");
  EXPECT_TRUE(v.ValidateMode({0, 11, -1, 3}, 4.0, 0).ok());
  // A stop ignores the clock too: it is accepted from anyone, always.
  EXPECT_TRUE(v.ValidateMode({-5'000'000'000, 0, -1, 5}, 5.0, 3'600'000'000).ok());
}

// A restarted controller remembers no seq: a message recorded before the restart is refused
// by its utime (farther than max_clock_skew_s from the controller's wall clock).
TEST(CommandValidation, ReplayAfterARestartIsRefusedByItsUtime) {
  CommandValidator fresh(CommandLimits{});  // "restarted": no seq seen
  const std::int64_t now_us = 1'800'000'000'000'000;
  GoalCommand old = Goal(7, 1.0);
  old.utime = now_us - 60'000'000;  // recorded a minute ago
  ExpectRefused(fresh.ValidateGoal(old, 0.0, now_us, 0.0), CommandRefusal::kStale, "s from the controller's clock");
  ModeCommand old_mode{now_us - 60'000'000, 8, -1, 2};
  ExpectRefused(fresh.ValidateMode(old_mode, 0.0, now_us), CommandRefusal::kStale, "max 5.0 s");
  GoalCommand live = Goal(7, 1.0);
  live.utime = now_us - 200'000;
  EXPECT_TRUE(fresh.ValidateGoal(live, 0.0, now_us, 0.0).ok());
}

TEST(CommandValidation, AllocatesNothing) {
  CommandValidator v(CommandLimits{});
  GoalCommand bad = Goal(1, 99.0);
  testing::AllocGuard guard;
  const ValidationResult r = v.ValidateGoal(bad, 0.0, 0, 0.0);
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_EQ(r.refusal, CommandRefusal::kOutOfWorkspace);  // the message was formatted too
  EXPECT_GT(std::strlen(r.text), 10u);
}

}  // namespace
}  // namespace aclm::firmware
