#pragma once
// Preallocated latency histogram for the RT loops (docs/firmware.md "Latency profiler").
// Fixed buckets, no allocation: 1 µs wide below 1 ms, 100 µs wide from 1 ms to 100 ms, one
// overflow bucket above (its samples still count in max). Record() is an RT call (a few adds);
// the owning thread records, and the statistics are read after the thread has joined.

#include <array>
#include <cstdint>
#include <cstdio>

namespace aclm::firmware {

struct LatencyStats {
  std::int64_t n = 0;
  double p50_us = 0, p90_us = 0, p99_us = 0, p999_us = 0, max_us = 0, mean_us = 0;
};

class LatencyHistogram {
 public:
  static constexpr int kFineBuckets = 1000;   // [0, 1 ms) at 1 µs
  static constexpr int kCoarseBuckets = 990;  // [1 ms, 100 ms) at 100 µs
  static constexpr int kBuckets = kFineBuckets + kCoarseBuckets + 1;  // + overflow

  void Record(std::int64_t ns) noexcept {
    if (ns < 0) ns = 0;
    const std::int64_t us = ns / 1000;
    int b;
    if (us < kFineBuckets) {
      b = static_cast<int>(us);
    } else if (us < 100'000) {
      b = kFineBuckets + static_cast<int>((us - kFineBuckets) / 100);
    } else {
      b = kBuckets - 1;
    }
    ++counts_[static_cast<std::size_t>(b)];
    ++n_;
    sum_ns_ += ns;
    if (ns > max_ns_) max_ns_ = ns;
  }
  void Reset() noexcept;

  std::int64_t count() const noexcept { return n_; }
  std::int64_t max_ns() const noexcept { return max_ns_; }
  // The upper edge (µs) of the bucket holding the nearest-rank p-quantile (p in [0, 1]);
  // the exact maximum for the overflow bucket and for p = 1.
  double QuantileUs(double p) const noexcept;
  LatencyStats Stats() const noexcept;
  // A text histogram on log-spaced display bins, one line each with a bar of '#'.
  void Print(std::FILE* out, const char* title) const noexcept;
  // Adds another histogram's counts (for team-wide summaries).
  void Merge(const LatencyHistogram& other) noexcept;

 private:
  std::array<std::int64_t, kBuckets> counts_{};
  std::int64_t n_ = 0;
  std::int64_t sum_ns_ = 0;
  std::int64_t max_ns_ = 0;
};

}  // namespace aclm::firmware
