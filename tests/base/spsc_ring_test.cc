#include "aclm/base/spsc_ring.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>

#include "aclm/testing/alloc_guard.h"

namespace aclm::base {
namespace {

TEST(SpscRing, FifoOrderAndEmpty) {
  SpscRing<int, 4> ring;
  int out = 0;
  EXPECT_EQ(ring.Pop(&out), RtStatus::kEmpty);
  EXPECT_EQ(ring.Push(1), RtStatus::kOk);
  EXPECT_EQ(ring.Push(2), RtStatus::kOk);
  EXPECT_EQ(ring.Pop(&out), RtStatus::kOk);
  EXPECT_EQ(out, 1);
  EXPECT_EQ(ring.Pop(&out), RtStatus::kOk);
  EXPECT_EQ(out, 2);
  EXPECT_EQ(ring.Pop(&out), RtStatus::kEmpty);
}

TEST(SpscRing, FullDropsAndCounts) {
  SpscRing<int, 4> ring;
  for (int i = 0; i < 4; ++i) EXPECT_EQ(ring.Push(i), RtStatus::kOk);
  EXPECT_EQ(ring.Push(99), RtStatus::kFull);
  EXPECT_EQ(ring.dropped(), 1u);
  int out = -1;
  EXPECT_EQ(ring.Pop(&out), RtStatus::kOk);
  EXPECT_EQ(out, 0);  // the oldest survives; the newest was dropped
  EXPECT_EQ(ring.Push(5), RtStatus::kOk);
  EXPECT_EQ(ring.size(), 4u);
}

TEST(SpscRing, PushPopAllocateNothing) {
  struct Row {
    double v[32];
  };
  SpscRing<Row, 8> ring;
  Row r{};
  r.v[3] = 3.0;
  Row out{};
  testing::AllocGuard guard;
  const RtStatus a = ring.Push(r);
  const RtStatus b = ring.Pop(&out);
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_EQ(a, RtStatus::kOk);
  EXPECT_EQ(b, RtStatus::kOk);
  EXPECT_EQ(out.v[3], 3.0);
}

TEST(SpscRing, StressEveryAcceptedRecordArrivesOnceInOrder) {
  struct Rec {
    std::uint64_t seq;
    std::uint64_t neg;
  };
  SpscRing<Rec, 64> ring;
  constexpr std::uint64_t kPushes = 300000;
  std::atomic<bool> done{false};
  std::uint64_t accepted = 0;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kPushes; ++i) {
      if (ring.Push(Rec{i, ~i}) == RtStatus::kOk) ++accepted;
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t received = 0;
  std::uint64_t last = 0;
  bool first = true;
  std::uint64_t bad = 0;
  Rec r{};
  for (;;) {
    if (ring.Pop(&r) == RtStatus::kOk) {
      bad += (r.neg != ~r.seq) ? 1 : 0;
      bad += (!first && r.seq <= last) ? 1 : 0;
      last = r.seq;
      first = false;
      ++received;
    } else if (done.load(std::memory_order_acquire) && ring.size() == 0) {
      break;
    }
  }
  producer.join();
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(received, accepted);
  EXPECT_EQ(accepted + ring.dropped(), kPushes);
}

}  // namespace
}  // namespace aclm::base
