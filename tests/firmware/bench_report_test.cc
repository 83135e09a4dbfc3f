#include "aclm/firmware/core/bench_report.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace aclm::firmware {
namespace {

TEST(Summarize, NearestRankPercentiles) {
  std::vector<double> v;
  for (int i = 1; i <= 1000; ++i) v.push_back(static_cast<double>(1001 - i));  // unsorted
  const Summary s = Summarize(v);
  EXPECT_EQ(s.n, 1000);
  EXPECT_DOUBLE_EQ(s.median, 500.0);
  EXPECT_DOUBLE_EQ(s.p90, 900.0);
  EXPECT_DOUBLE_EQ(s.p99, 990.0);
  EXPECT_DOUBLE_EQ(s.p999, 999.0);
  EXPECT_DOUBLE_EQ(s.max, 1000.0);
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.mean, 500.5);
}

TEST(Summarize, SmallAndEmpty) {
  EXPECT_EQ(Summarize({}).n, 0);
  const Summary one = Summarize({7.0});
  EXPECT_DOUBLE_EQ(one.median, 7.0);
  EXPECT_DOUBLE_EQ(one.p999, 7.0);
}

// Quantile is Summarize's nearest rank at any q (the terrain experiment's p95).
TEST(Summarize, QuantileAtAnyRank) {
  std::vector<double> v;
  for (int i = 20; i >= 1; --i) v.push_back(static_cast<double>(i));  // unsorted
  EXPECT_DOUBLE_EQ(Quantile(v, 0.95), 19.0);
  EXPECT_DOUBLE_EQ(Quantile(v, 0.5), Summarize(v).median);
  EXPECT_DOUBLE_EQ(Quantile(v, 1.0), 20.0);
  EXPECT_DOUBLE_EQ(Quantile(v, 0.01), 1.0);
  EXPECT_DOUBLE_EQ(Quantile({}, 0.95), 0.0);
}

TEST(BenchReport, JsonHasDesignFormat) {
  BenchMeta meta;
  meta.horizon_nodes = 100;
  meta.dt = 0.01;
  meta.robots = 2;
  BenchReport report(meta);
  BenchResult r;
  r.name = "robot_riccati";
  r.unit = "us";
  r.stats = Summarize({1.0, 2.0, 3.0});
  r.allocations = 0;
  r.flops = 1e6;
  r.gflops = 0.5;
  r.tags["solver"] = "distributed";
  r.numbers["residual_within_tol"] = 0.97;
  report.Add(r);
  const auto j = nlohmann::json::parse(report.ToJson());
  for (const char* k : {"git_revision", "build_type", "cpu_model", "cores", "isa", "simd", "N", "dt",
                        "robots", "threads", "clock"}) {
    EXPECT_TRUE(j["meta"].contains(k)) << k;
  }
  // The build's -march reaches the meta (every preset sets ACLM_MARCH).
  EXPECT_NE(j["meta"]["isa"], "unknown");
  EXPECT_NE(j["meta"]["simd"], "none");
  EXPECT_EQ(j["meta"]["N"], 100);
  ASSERT_EQ(j["results"].size(), 1u);
  const auto& row = j["results"][0];
  for (const char* k : {"name", "unit", "n", "median", "p90", "p99", "p999", "max", "allocations",
                        "flops", "gflops", "solver", "residual_within_tol"}) {
    EXPECT_TRUE(row.contains(k)) << k;
  }
  EXPECT_EQ(row["median"], 2.0);
  EXPECT_EQ(row["solver"], "distributed");
}

TEST(BenchReport, UnwritablePathIsAnError) {
  BenchReport report(BenchMeta{});
  EXPECT_THROW(report.WriteJson("/nonexistent-dir/x.json"), std::runtime_error);
}

}  // namespace
}  // namespace aclm::firmware
