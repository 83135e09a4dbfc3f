#include "aclm/base/periodic_timer.h"

#include <gtest/gtest.h>

#include "aclm/testing/alloc_guard.h"

namespace aclm::base {
namespace {

TEST(AdvanceDeadline, OnTimeMovesOnePeriod) {
  const DeadlineStep s = AdvanceDeadline(1000, 1500, 2000);
  EXPECT_EQ(s.next_deadline_ns, 3000);
  EXPECT_EQ(s.missed, 0);
}

TEST(AdvanceDeadline, OverrunSkipsMissedDeadlinesWithoutBurst) {
  // Woke for 1000, period 2000, iteration ended at 7500: deadlines 3000, 5000, 7000 passed.
  const DeadlineStep s = AdvanceDeadline(1000, 7500, 2000);
  EXPECT_EQ(s.missed, 3);
  EXPECT_EQ(s.next_deadline_ns, 9000);  // the first future one on the same grid
}

TEST(AdvanceDeadline, ExactlyOnDeadlineCountsAsMissed) {
  const DeadlineStep s = AdvanceDeadline(0, 2000, 2000);
  EXPECT_EQ(s.missed, 1);
  EXPECT_EQ(s.next_deadline_ns, 4000);
}

TEST(PeriodicTimer, CountsOverrunsAndStaysOnGrid) {
  constexpr std::int64_t kPeriod = 1'000'000;  // 1 ms
  PeriodicTimer timer(kPeriod);
  timer.Start();
  const std::int64_t origin = timer.deadline_ns();
  ASSERT_EQ(timer.WaitNext(), RtStatus::kOk);
  // Busy for at least 3.5 periods: at least 3 deadlines pass (more on a loaded machine).
  const std::int64_t busy_until = MonotonicNowNs() + 3 * kPeriod + kPeriod / 2;
  while (MonotonicNowNs() < busy_until) {
  }
  ASSERT_EQ(timer.WaitNext(), RtStatus::kOk);
  EXPECT_GE(timer.overruns(), 3);
  EXPECT_EQ((timer.deadline_ns() - origin) % kPeriod, 0);  // on the original grid
  EXPECT_GE(timer.last_wake_latency_ns(), 0);
  EXPECT_EQ(timer.iterations(), 2);
}

TEST(PeriodicTimer, WaitAllocatesNothing) {
  PeriodicTimer timer(200'000);
  timer.Start();
  testing::AllocGuard guard;
  const RtStatus s = timer.WaitNext();
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_EQ(s, RtStatus::kOk);
  EXPECT_EQ(timer.iterations(), 1);
}

}  // namespace
}  // namespace aclm::base
