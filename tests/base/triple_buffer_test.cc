#include "aclm/base/triple_buffer.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>

#include "aclm/testing/alloc_guard.h"

namespace aclm::base {
namespace {

TEST(TripleBuffer, ReaderSeesNothingUntilPublished) {
  TripleBuffer<int> tb(-1);
  EXPECT_FALSE(tb.Update());
  EXPECT_EQ(tb.Read(), -1);
}

TEST(TripleBuffer, LatestValueWins) {
  TripleBuffer<int> tb(0);
  tb.Write(1);
  tb.Write(2);
  tb.Write(3);
  EXPECT_TRUE(tb.Update());
  EXPECT_EQ(tb.Read(), 3);
  EXPECT_FALSE(tb.Update());  // nothing new
  EXPECT_EQ(tb.Read(), 3);
  tb.Write(4);
  EXPECT_TRUE(tb.Update());
  EXPECT_EQ(tb.Read(), 4);
}

TEST(TripleBuffer, WriteAndReadAllocateNothing) {
  TripleBuffer<std::array<double, 64>> tb;
  std::array<double, 64> v{};
  v[5] = 5.0;
  testing::AllocGuard guard;
  tb.Write(v);
  const bool fresh = tb.Update();
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_TRUE(fresh);
  EXPECT_EQ(tb.Read()[5], 5.0);
}

// A record whose fields must always agree: a torn read would show a mismatch.
struct Record {
  std::uint64_t seq;
  std::uint64_t check[15];
};

TEST(TripleBuffer, StressNoTearingAndMonotonic) {
  TripleBuffer<Record> tb(Record{});
  constexpr std::uint64_t kWrites = 200000;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= kWrites; ++i) {
      Record& r = tb.WriteSlot();
      r.seq = i;
      for (auto& c : r.check) c = i * 2654435761u;
      tb.Publish();
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t last = 0;
  std::uint64_t reads = 0;
  std::uint64_t torn = 0;
  std::uint64_t backwards = 0;
  for (;;) {
    const bool writer_done = done.load(std::memory_order_acquire);
    if (tb.Update()) {
      const Record& r = tb.Read();
      for (auto c : r.check) torn += (c != r.seq * 2654435761u) ? 1 : 0;
      backwards += r.seq < last ? 1 : 0;
      last = r.seq;
      ++reads;
    } else if (writer_done) {
      break;  // nothing new after the writer finished: the last value has been taken
    }
  }
  writer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  EXPECT_GT(reads, 0u);
  EXPECT_EQ(tb.Read().seq, kWrites);  // the final value is always delivered
}

}  // namespace
}  // namespace aclm::base
