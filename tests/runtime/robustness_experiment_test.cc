// The robustness experiment's statistics and JSON (robustness_experiment.h): Tukey boxes
// against hand-computed values (numpy's linear quartiles), NaN skipped, the first failing
// error level, and the JSON read back to the same cells.
#include "aclm/firmware/experiment/robustness_experiment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace aclm::firmware {
namespace {

TEST(RobustnessExperiment, BoxStatsAreTukeysWithLinearQuartiles) {
  // 1..9 and an outlier at 100: q1 = 3.25, median = 5.5, q3 = 7.75 (linear, numpy), IQR 4.5,
  // upper fence 14.5: the whisker ends at 9 and 100 is the one outlier.
  std::vector<double> v{100, 1, 2, 3, 4, 5, 6, 7, 8, 9, std::numeric_limits<double>::quiet_NaN()};
  const BoxStats b = CalcBoxStats(v);
  EXPECT_EQ(b.n, 10);
  EXPECT_DOUBLE_EQ(b.q1, 3.25);
  EXPECT_DOUBLE_EQ(b.median, 5.5);
  EXPECT_DOUBLE_EQ(b.q3, 7.75);
  EXPECT_DOUBLE_EQ(b.whisker_lo, 1.0);
  EXPECT_DOUBLE_EQ(b.whisker_hi, 9.0);
  EXPECT_EQ(b.outliers, 1);
  EXPECT_DOUBLE_EQ(b.max, 100.0);
  EXPECT_DOUBLE_EQ(b.min, 1.0);
  EXPECT_DOUBLE_EQ(b.mean, 14.5);
  const BoxStats scaled = CalcBoxStats({1.0, 2.0, 3.0}, 10.0);
  EXPECT_DOUBLE_EQ(scaled.median, 20.0);
  EXPECT_EQ(CalcBoxStats({}).n, 0);
}

TEST(RobustnessExperiment, FirstFailureAndJsonRoundTrip) {
  std::vector<RobustnessCell> cells;
  for (double e : {0.0, 0.2, 0.4, 0.6}) {
    RobustnessCell c;
    c.scenario = "s";
    c.mass_kg = 9.0;
    c.kind = ModelErrorKind::kMass;
    c.error = e;
    c.trials = 3;
    c.successes = e >= 0.4 ? 1 : 3;
    c.seeds = {1, 2, 3};
    if (c.successes < 3) c.failures = {"seed 2: fault", "seed 3: fault"};
    c.track_pos = CalcBoxStats({0.01, 0.02, 0.03 + e});
    c.track_ang = CalcBoxStats({0.1, 0.2, 0.3});
    c.goal_err_max_m = 0.01;
    cells.push_back(c);
  }
  EXPECT_DOUBLE_EQ(FirstFailureError(cells, 9.0, ModelErrorKind::kMass), 0.4);
  EXPECT_TRUE(std::isnan(FirstFailureError(cells, 9.0, ModelErrorKind::kInertia)));
  EXPECT_TRUE(std::isnan(FirstFailureError(cells, 3.0, ModelErrorKind::kMass)));
  const std::string text = RobustnessJson(BenchMeta{}, cells);
  EXPECT_NE(text.find("\"robustness.first_failure\""), std::string::npos);
  const std::vector<RobustnessCell> back = RobustnessCellsFromJson(text);
  ASSERT_EQ(back.size(), cells.size());
  for (std::size_t k = 0; k < cells.size(); ++k) {
    EXPECT_EQ(back[k].error, cells[k].error);
    EXPECT_EQ(back[k].successes, cells[k].successes);
    EXPECT_EQ(back[k].failures, cells[k].failures);
    EXPECT_EQ(back[k].seeds, cells[k].seeds);
    EXPECT_DOUBLE_EQ(back[k].track_pos.q3, cells[k].track_pos.q3);
    EXPECT_DOUBLE_EQ(back[k].track_ang.whisker_hi, cells[k].track_ang.whisker_hi);
    EXPECT_EQ(back[k].kind, ModelErrorKind::kMass);
  }
}

}  // namespace
}  // namespace aclm::firmware
