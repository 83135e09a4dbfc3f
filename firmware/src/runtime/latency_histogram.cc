#include "aclm/firmware/runtime/latency_histogram.h"

#include <cmath>

namespace aclm::firmware {

namespace {
// Upper edge of bucket b in µs.
double BucketUpperUs(int b) {
  if (b < LatencyHistogram::kFineBuckets) return static_cast<double>(b + 1);
  return static_cast<double>(LatencyHistogram::kFineBuckets +
                             100 * (b - LatencyHistogram::kFineBuckets + 1));
}
}  // namespace

void LatencyHistogram::Reset() noexcept {
  counts_.fill(0);
  n_ = 0;
  sum_ns_ = 0;
  max_ns_ = 0;
}

void LatencyHistogram::Merge(const LatencyHistogram& o) noexcept {
  for (int b = 0; b < kBuckets; ++b) counts_[static_cast<std::size_t>(b)] += o.counts_[static_cast<std::size_t>(b)];
  n_ += o.n_;
  sum_ns_ += o.sum_ns_;
  if (o.max_ns_ > max_ns_) max_ns_ = o.max_ns_;
}

double LatencyHistogram::QuantileUs(double p) const noexcept {
  if (n_ == 0) return 0.0;
  const double max_us = static_cast<double>(max_ns_) * 1e-3;
  if (p >= 1.0) return max_us;
  // Nearest rank: the smallest value with at least ceil(p·n) samples at or below it.
  std::int64_t rank = static_cast<std::int64_t>(std::ceil(p * static_cast<double>(n_)));
  if (rank < 1) rank = 1;
  std::int64_t seen = 0;
  for (int b = 0; b < kBuckets; ++b) {
    seen += counts_[static_cast<std::size_t>(b)];
    if (seen >= rank) {
      if (b == kBuckets - 1) return max_us;
      const double edge = BucketUpperUs(b);
      return edge < max_us ? edge : max_us;
    }
  }
  return max_us;
}

LatencyStats LatencyHistogram::Stats() const noexcept {
  LatencyStats s;
  s.n = n_;
  if (n_ == 0) return s;
  s.p50_us = QuantileUs(0.5);
  s.p90_us = QuantileUs(0.9);
  s.p99_us = QuantileUs(0.99);
  s.p999_us = QuantileUs(0.999);
  s.max_us = static_cast<double>(max_ns_) * 1e-3;
  s.mean_us = static_cast<double>(sum_ns_) * 1e-3 / static_cast<double>(n_);
  return s;
}

void LatencyHistogram::Print(std::FILE* out, const char* title) const noexcept {
  static constexpr double kEdgesUs[] = {10, 20, 50, 100, 200, 500, 1000, 2000, 5000,
                                        10000, 20000, 50000, 100000};
  constexpr int kBins = static_cast<int>(sizeof(kEdgesUs) / sizeof(kEdgesUs[0])) + 1;
  std::int64_t bins[kBins] = {};
  for (int b = 0; b < kBuckets; ++b) {
    const std::int64_t c = counts_[static_cast<std::size_t>(b)];
    if (c == 0) continue;
    // Lower edge of the bucket decides the display bin.
    const double lo = b < kFineBuckets ? static_cast<double>(b)
                                       : static_cast<double>(kFineBuckets + 100 * (b - kFineBuckets));
    int d = 0;
    while (d < kBins - 1 && lo >= kEdgesUs[d]) ++d;
    bins[d] += c;
  }
  std::int64_t peak = 1;
  for (std::int64_t c : bins) peak = c > peak ? c : peak;
  const LatencyStats s = Stats();
  std::fprintf(out, "  %s: n %lld  p50 %.0f us  p99 %.0f us  p99.9 %.0f us  max %.0f us\n", title,
               static_cast<long long>(s.n), s.p50_us, s.p99_us, s.p999_us, s.max_us);
  double lo = 0.0;
  for (int d = 0; d < kBins; ++d) {
    char range[32];
    if (d < kBins - 1) {
      std::snprintf(range, sizeof(range), "%7.0f-%-7.0f us", lo, kEdgesUs[d]);
      lo = kEdgesUs[d];
    } else {
      std::snprintf(range, sizeof(range), "  >= %-10.0f us", lo);
    }
    if (bins[d] == 0) continue;
    const int width = static_cast<int>(40.0 * static_cast<double>(bins[d]) / static_cast<double>(peak) + 0.5);
    char bar[48];
    int k = 0;
    for (; k < width && k < 47; ++k) bar[k] = '#';
    bar[k] = '\0';
    std::fprintf(out, "    %s %9lld %s\n", range, static_cast<long long>(bins[d]), bar);
  }
}

}  // namespace aclm::firmware
