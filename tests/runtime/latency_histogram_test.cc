#include "aclm/firmware/runtime/latency_histogram.h"

#include <gtest/gtest.h>

#include "aclm/testing/alloc_guard.h"

namespace aclm::firmware {
namespace {

TEST(LatencyHistogram, QuantilesOfAKnownDistribution) {
  LatencyHistogram h;
  // 1000 samples: 1, 2, …, 1000 µs (in ns, +500 ns inside each bucket).
  for (int i = 1; i <= 1000; ++i) h.Record(static_cast<std::int64_t>(i) * 1000 + 500);
  const LatencyStats s = h.Stats();
  EXPECT_EQ(s.n, 1000);
  // Bucket resolution 1 µs below 1 ms, 100 µs above: the p-quantile is the bucket's upper edge.
  EXPECT_NEAR(s.p50_us, 501.0, 1.0);
  EXPECT_NEAR(s.p99_us, 991.0, 1.0);
  EXPECT_NEAR(s.max_us, 1000.5, 1e-9);
  EXPECT_NEAR(s.mean_us, 501.0, 1e-9);
}

TEST(LatencyHistogram, CoarseAndOverflowBuckets) {
  LatencyHistogram h;
  h.Record(5'000'000);     // 5 ms
  h.Record(250'000'000);   // 250 ms: overflow, still the max
  h.Record(-10);           // clamped to 0
  EXPECT_EQ(h.count(), 3);
  EXPECT_NEAR(h.QuantileUs(0.5), 5100.0, 1e-9);  // coarse bucket [5.0, 5.1) ms
  EXPECT_NEAR(h.QuantileUs(1.0), 250000.0, 1e-9);
  EXPECT_NEAR(h.QuantileUs(0.99), 250000.0, 1e-9);
}

TEST(LatencyHistogram, RecordDoesNotAllocate) {
  LatencyHistogram h;
  testing::AllocGuard guard;
  for (int i = 0; i < 10000; ++i) h.Record(i * 137);
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_EQ(h.count(), 10000);
}

TEST(LatencyHistogram, MergeAddsCounts) {
  LatencyHistogram a, b;
  a.Record(1000);
  b.Record(3'000'000);
  a.Merge(b);
  EXPECT_EQ(a.count(), 2);
  EXPECT_EQ(a.max_ns(), 3'000'000);
}

}  // namespace
}  // namespace aclm::firmware
