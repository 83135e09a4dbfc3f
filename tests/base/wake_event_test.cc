#include "aclm/base/wake_event.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "aclm/base/periodic_timer.h"
#include "aclm/testing/alloc_guard.h"

namespace aclm::base {
namespace {

TEST(WakeEvent, WaitReturnsAfterSignal) {
  WakeEvent ev;
  const std::uint32_t seen = ev.generation();
  std::atomic<bool> woke{false};
  std::thread waiter([&] {
    EXPECT_EQ(ev.WaitForChange(seen), RtStatus::kOk);
    woke.store(true);
  });
  ev.Signal();
  waiter.join();
  EXPECT_TRUE(woke.load());
  EXPECT_NE(ev.generation(), seen);
}

TEST(WakeEvent, TimesOutWithoutSignal) {
  WakeEvent ev;
  const timespec deadline = FromNanos(MonotonicNowNs() + 2'000'000);  // 2 ms
  EXPECT_EQ(ev.WaitForChange(ev.generation(), &deadline), RtStatus::kTimeout);
}

TEST(WakeEvent, AlreadyChangedReturnsImmediately) {
  WakeEvent ev;
  const std::uint32_t seen = ev.generation();
  ev.Signal();
  EXPECT_EQ(ev.WaitForChange(seen), RtStatus::kOk);
}

TEST(CompletionCounter, WaitsForAllWorkers) {
  CompletionCounter done;
  constexpr int kWorkers = 6;
  done.Reset(kWorkers);
  std::atomic<int> finished{0};
  std::vector<std::thread> workers;
  for (int i = 0; i < kWorkers; ++i) {
    workers.emplace_back([&] {
      finished.fetch_add(1);
      done.Arrive();
    });
  }
  EXPECT_EQ(done.Wait(), RtStatus::kOk);
  EXPECT_EQ(finished.load(), kWorkers);
  for (auto& t : workers) t.join();
}

// A pool of sleeping workers driven through many rounds: every round's jobs run exactly
// once, and neither the hand-off nor the wait allocates on the coordinator.
TEST(WakeEvent, StressPoolRoundsAllocationFree) {
  constexpr int kWorkers = 4;  // more workers than this machine's cores
  constexpr int kRounds = 2000;
  WakeEvent start;
  CompletionCounter done;
  std::atomic<bool> quit{false};
  std::atomic<int> work_count[kWorkers];
  for (auto& w : work_count) w.store(0);
  std::vector<std::thread> workers;
  for (int i = 0; i < kWorkers; ++i) {
    workers.emplace_back([&, i] {
      std::uint32_t seen = 0;
      for (;;) {
        (void)start.WaitForChange(seen);
        seen = start.generation();
        if (quit.load()) return;
        work_count[i].fetch_add(1);
        done.Arrive();
      }
    });
  }
  std::int64_t allocations = 0;
  int rounds_done = 0;
  {
    testing::AllocGuard guard;
    for (int r = 0; r < kRounds; ++r) {
      done.Reset(kWorkers);
      start.Signal();
      if (done.Wait() == RtStatus::kOk) ++rounds_done;
    }
    allocations = guard.allocations();
  }
  quit.store(true);
  start.Signal();
  for (auto& t : workers) t.join();
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(rounds_done, kRounds);
  for (auto& w : work_count) EXPECT_EQ(w.load(), kRounds);
}

}  // namespace
}  // namespace aclm::base
