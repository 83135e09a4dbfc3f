// The terrain experiment's result and statistics code (terrain_experiment.h) on synthetic
// series and run results: nearest-rank p95 and max over finite samples, the joint-margin
// minimum and where it was, the time to goal, the success rule, the JSON row and the CSV.
#include "aclm/firmware/experiment/terrain_experiment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

namespace aclm::firmware {
namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kDeg = 3.14159265358979323846 / 180.0;

// n periods of 2 ms, the payload still at (x, 0) yaw 0, no tracking error, margin 1 rad.
RunSeries Flat(std::size_t n, double x) {
  RunSeries s;
  for (std::size_t k = 0; k < n; ++k) {
    s.t.push_back(0.002 * static_cast<double>(k));
    s.track_pos.push_back(0.0);
    s.track_ang.push_back(0.0);
    s.payload_x.push_back(x);
    s.payload_y.push_back(0.0);
    s.payload_yaw.push_back(0.0);
    s.joint_margin.push_back(1.0);
    s.margin_robot.push_back(0);
    s.margin_joint.push_back(0);
  }
  return s;
}

// Two robots that both carried from 1 s, the payload at the goal (5, 0), yaw 0.
RunResult CleanRun() {
  RunResult r;
  r.robots = 2;
  r.sim_time = 10.0;
  r.goal = {5.0, 0.0, 0.8};
  r.goal_yaw = 0.0;
  r.goal_pos_err = 0.01;
  r.goal_yaw_err = 0.5 * kDeg;
  r.payload_track_pos_max = 0.02;
  r.payload_track_ang_max = 1.0 * kDeg;
  for (std::int8_t i = 0; i < 2; ++i) {
    r.transitions.push_back(Transition{500'000'000, i, Mode::kPassive, Mode::kDamping, Trigger::kOperatorEnable});
    r.transitions.push_back(Transition{1'000'000'000, i, Mode::kReady, Mode::kCarry, Trigger::kOperatorCarry});
  }
  r.series = Flat(100, 5.0);
  return r;
}

TEST(TerrainExperiment, FiniteStatsSkipNanAndUseNearestRank) {
  std::vector<double> v;
  for (int i = 100; i >= 1; --i) {  // 100 .. 1, NaN between every pair
    v.push_back(static_cast<double>(i));
    v.push_back(kNaN);
  }
  const SeriesStats s = FiniteStats(v);
  EXPECT_EQ(s.summary.n, 100);
  EXPECT_DOUBLE_EQ(s.p95, 95.0);
  EXPECT_DOUBLE_EQ(s.summary.max, 100.0);
  EXPECT_DOUBLE_EQ(s.summary.median, 50.0);
  EXPECT_DOUBLE_EQ(s.summary.p90, 90.0);
  EXPECT_DOUBLE_EQ(s.summary.min, 1.0);
  // The scale is applied to every sample (rad → deg for the yaw).
  const SeriesStats d = FiniteStats(v, 2.0);
  EXPECT_DOUBLE_EQ(d.p95, 190.0);
  EXPECT_DOUBLE_EQ(d.summary.max, 200.0);
  // Only NaN: no samples, zeros.
  const SeriesStats e = FiniteStats({kNaN, kNaN});
  EXPECT_EQ(e.summary.n, 0);
  EXPECT_DOUBLE_EQ(e.p95, 0.0);
}

TEST(TerrainExperiment, MinJointMarginFindsTheSmallestAndWhere) {
  RunSeries s = Flat(10, 0.0);
  s.joint_margin[3] = 0.2;
  s.margin_robot[3] = 1;
  s.margin_joint[3] = 8;  // lh_calf
  s.joint_margin[6] = -0.05;
  s.margin_robot[6] = 0;
  s.margin_joint[6] = 13;  // arm_2
  s.joint_margin[7] = kNaN;  // no robot in ready/carry
  s.margin_joint[7] = -1;
  s.joint_margin[8] = -3.0;  // a margin without a joint is ignored
  s.margin_joint[8] = -1;
  const JointMarginMin m = MinJointMargin(s);
  EXPECT_DOUBLE_EQ(m.margin, -0.05);
  EXPECT_EQ(m.robot, 0);
  EXPECT_EQ(m.joint, 13);
  EXPECT_DOUBLE_EQ(m.t, s.t[6]);
  // Nothing measured: NaN, no joint.
  RunSeries none = Flat(3, 0.0);
  for (std::size_t k = 0; k < 3; ++k) {
    none.joint_margin[k] = kNaN;
    none.margin_joint[k] = -1;
  }
  const JointMarginMin n = MinJointMargin(none);
  EXPECT_TRUE(std::isnan(n.margin));
  EXPECT_EQ(n.joint, -1);
}

TEST(TerrainExperiment, TimeToGoalIsTheLastEntryIntoTheBounds) {
  const ExperimentCriteria c;  // 0.05 m, 2 deg
  RunSeries s = Flat(10, 0.0);
  // x: 0.0 .. far, then within 0.04 at k = 3, out again at k = 5, back in from k = 7 on.
  const double x[10] = {4.0, 4.5, 4.9, 4.96, 4.97, 4.9, 4.92, 4.951, 4.99, 5.0};
  for (std::size_t k = 0; k < 10; ++k) s.payload_x[k] = x[k];
  EXPECT_DOUBLE_EQ(TimeToGoal(s, 5.0, 0.0, 0.0, c), s.t[7]);
  // A yaw error beyond 2 deg at k = 8 moves it to k = 9.
  s.payload_yaw[8] = 2.5 * kDeg;
  EXPECT_DOUBLE_EQ(TimeToGoal(s, 5.0, 0.0, 0.0, c), s.t[9]);
  // Yaw is compared wrapped: 359 deg is 1 deg from 0.
  s.payload_yaw[8] = 359.0 * kDeg;
  EXPECT_DOUBLE_EQ(TimeToGoal(s, 5.0, 0.0, 0.0, c), s.t[7]);
  // Ending outside, or without a payload (NaN), is never.
  s.payload_x[9] = 4.9;
  EXPECT_TRUE(std::isnan(TimeToGoal(s, 5.0, 0.0, 0.0, c)));
  RunSeries nan = Flat(5, kNaN);
  EXPECT_TRUE(std::isnan(TimeToGoal(nan, 5.0, 0.0, 0.0, c)));
}

TEST(TerrainExperiment, CleanRunIsASuccessWithRuntimeNumbers) {
  RunResult r = CleanRun();
  r.series.track_pos[10] = 0.02;  // the runtime's max, also in the series
  r.robot[0].wbc_fallbacks = 2;
  r.robot[1].wbc_fallbacks = 3;
  LoopProfile mpc;
  mpc.name = "mpc";
  mpc.overruns = 4;
  LoopProfile w0;
  w0.name = "wbc-0";
  w0.overruns = 1;
  LoopProfile w1;
  w1.name = "wbc-1";
  w1.overruns = 2;
  r.loops = {w0, w1, mpc};
  const TerrainRun run = EvaluateRun("two-robots-flat-box", "flat", 3, 1.0, r, ExperimentCriteria{});
  EXPECT_TRUE(run.success) << run.failure;
  EXPECT_TRUE(run.failure.empty());
  EXPECT_TRUE(run.payload);
  EXPECT_EQ(run.seed, 3u);
  EXPECT_DOUBLE_EQ(run.goal_err_m, 0.01);
  EXPECT_NEAR(run.goal_err_deg, 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(run.track_pos_max_m, 0.02);
  EXPECT_NEAR(run.track_ang_max_deg, 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(run.time_to_goal, 0.0);  // at the goal from the first sample
  EXPECT_EQ(run.wbc_fallbacks, 5);
  EXPECT_EQ(run.mpc_deadline_misses, 4);
  EXPECT_EQ(run.wbc_deadline_misses, 3);
  EXPECT_EQ(run.damping_entries, 0);  // the damping before carry is the start-up sequence
  EXPECT_TRUE(run.faults.empty());
  EXPECT_EQ(run.margin_joint, "robot 0 lf_hip");
}

TEST(TerrainExperiment, FaultDampingAndGoalErrorEachFailARun) {
  const ExperimentCriteria c;
  {
    RunResult r = CleanRun();
    r.transitions.push_back(Transition{5'900'000'000, 0, Mode::kCarry, Mode::kFault, Trigger::kJointLimit});
    r.transitions.push_back(Transition{5'900'000'000, 1, Mode::kCarry, Mode::kDamping, Trigger::kTeammateFault});
    r.exit_code = kExitRobotFault;
    const TerrainRun run = EvaluateRun("s", "slope", 1, 1.0, r, c);
    EXPECT_FALSE(run.success);
    ASSERT_EQ(run.faults.size(), 1u);
    EXPECT_EQ(run.faults[0], "robot 0 carry -> fault (joint limit) at 5.90 s");
    EXPECT_EQ(run.damping_entries, 1);
    EXPECT_NE(run.failure.find("1 fault(s)"), std::string::npos) << run.failure;
    EXPECT_NE(run.failure.find("damping while carrying"), std::string::npos) << run.failure;
    EXPECT_NE(run.failure.find("exit code 4"), std::string::npos) << run.failure;
    // The payload sat at its goal the whole time (the series), but a failed run has none.
    EXPECT_TRUE(std::isnan(run.time_to_goal));
  }
  {
    RunResult r = CleanRun();
    r.goal_pos_err = 0.06;
    const TerrainRun run = EvaluateRun("s", "flat", 1, 1.0, r, c);
    EXPECT_FALSE(run.success);
    EXPECT_NE(run.failure.find("goal error 0.060 m"), std::string::npos) << run.failure;
  }
  {
    RunResult r = CleanRun();
    r.goal_yaw_err = 2.1 * kDeg;
    EXPECT_FALSE(EvaluateRun("s", "flat", 1, 1.0, r, c).success);
  }
  {
    RunResult r = CleanRun();
    r.transitions.pop_back();  // robot 1 never carried
    const TerrainRun run = EvaluateRun("s", "flat", 1, 1.0, r, c);
    EXPECT_FALSE(run.success);
    EXPECT_NE(run.failure.find("not every robot reached carry"), std::string::npos) << run.failure;
  }
}

TEST(TerrainExperiment, NoPayloadMeansNoGoalOrTrackingNumbers) {
  RunResult r = CleanRun();
  r.goal_pos_err = -1.0;  // RunTeam's value without a payload
  r.goal_yaw_err = -1.0;
  const TerrainRun run = EvaluateRun("one-robot-flat", "flat", 1, 1.0, r, ExperimentCriteria{});
  EXPECT_FALSE(run.payload);
  EXPECT_TRUE(std::isnan(run.goal_err_m));
  EXPECT_TRUE(std::isnan(run.track_pos_max_m));
  EXPECT_TRUE(std::isnan(run.time_to_goal));
  EXPECT_TRUE(run.success) << run.failure;  // judged on faults and damping only
}

TEST(TerrainExperiment, JsonRowHasTheDesignKeysAndTypedFields) {
  RunResult r = CleanRun();
  r.series.track_pos[0] = kNaN;
  TerrainRun ok = EvaluateRun("two-robots-flat-box", "flat", 1, 1.0, r, ExperimentCriteria{});
  r.goal_pos_err = 3.9;
  r.transitions.push_back(Transition{5'900'000'000, 0, Mode::kCarry, Mode::kFault, Trigger::kJointLimit});
  TerrainRun bad = EvaluateRun("two-robots-slope-box", "slope", 2, 1.0, r, ExperimentCriteria{});
  bad.time_to_goal = kNaN;
  BenchMeta meta;
  meta.clock = "sim";
  const nlohmann::json doc = nlohmann::json::parse(TerrainJson(meta, {ok, bad}));
  ASSERT_TRUE(doc.contains("meta"));
  EXPECT_EQ(doc["meta"]["clock"], "sim");
  ASSERT_EQ(doc["results"].size(), 2u);
  const nlohmann::json& j = doc["results"][0];
  for (const char* k : {"name", "unit", "n", "median", "p90", "p99", "p999", "max", "scenario", "terrain", "robots",
                        "seed", "success", "time_to_goal_s", "goal_err_m", "goal_err_deg", "track_pos_max_m",
                        "track_pos_p95_m", "track_ang_max_deg", "track_ang_p95_deg", "min_joint_margin_rad",
                        "min_joint_margin_joint", "wbc_fallbacks", "faults", "mpc_deadline_misses",
                        "wbc_deadline_misses"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_EQ(j["name"], "terrains.payload_track_pos");
  EXPECT_EQ(j["unit"], "m");
  EXPECT_EQ(j["n"], 99);  // one NaN sample skipped
  EXPECT_EQ(j["success"], true);
  EXPECT_EQ(j["scenario"], "two-robots-flat-box");
  EXPECT_TRUE(j["faults"].is_array());
  EXPECT_TRUE(j["faults"].empty());
  const nlohmann::json& b = doc["results"][1];
  EXPECT_EQ(b["success"], false);
  EXPECT_TRUE(b["time_to_goal_s"].is_null());  // NaN is written as null
  EXPECT_DOUBLE_EQ(b["goal_err_m"].get<double>(), 3.9);
  ASSERT_EQ(b["faults"].size(), 1u);
  EXPECT_NE(b["faults"][0].get<std::string>().find("joint limit"), std::string::npos);
  EXPECT_DOUBLE_EQ(b["seed"].get<double>(), 2.0);
}

// --jobs: the parent reads its children's JSON back; every field the table and the JSON use
// survives the round trip (NaN as null included).
TEST(TerrainExperiment, JsonRoundTripKeepsTheRuns) {
  RunResult r = CleanRun();
  const TerrainRun ok = EvaluateRun("two-robots-flat-box", "flat", 7, 1.0, r, ExperimentCriteria{});
  r.goal_pos_err = 3.9;
  r.transitions.push_back(Transition{5'900'000'000, 0, Mode::kCarry, Mode::kFault, Trigger::kJointLimit});
  TerrainRun bad = EvaluateRun("two-robots-slope-box", "slope", 2, 1.0, r, ExperimentCriteria{});
  bad.time_to_goal = kNaN;
  bad.csv = "a.csv";
  const std::vector<TerrainRun> back = TerrainRunsFromJson(TerrainJson(BenchMeta{}, {ok, bad}));
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].scenario, "two-robots-flat-box");
  EXPECT_EQ(back[0].seed, 7u);
  EXPECT_EQ(back[0].robots, 2);
  EXPECT_TRUE(back[0].success);
  EXPECT_TRUE(back[0].payload);
  EXPECT_DOUBLE_EQ(back[0].goal_err_m, ok.goal_err_m);
  EXPECT_DOUBLE_EQ(back[0].track_pos_p95_m, ok.track_pos_p95_m);
  EXPECT_EQ(back[0].track_pos.summary.n, ok.track_pos.summary.n);
  EXPECT_EQ(back[0].margin_joint, ok.margin_joint);
  EXPECT_DOUBLE_EQ(back[0].margin.margin, ok.margin.margin);
  EXPECT_FALSE(back[1].success);
  EXPECT_EQ(back[1].failure, bad.failure);
  EXPECT_EQ(back[1].faults, bad.faults);
  EXPECT_EQ(back[1].terrain, "slope");
  EXPECT_EQ(back[1].csv, "a.csv");
  EXPECT_TRUE(std::isnan(back[1].time_to_goal));
  EXPECT_DOUBLE_EQ(back[1].goal_err_m, 3.9);
  EXPECT_THROW(TerrainRunsFromJson("{\"results\": [{}]}"), std::exception);
}

TEST(TerrainExperiment, SeriesCsvHasOneRowPerPeriodInDegrees) {
  RunSeries s = Flat(4, 1.0);
  s.track_ang[2] = 2.0 * kDeg;
  s.margin_joint[1] = 18;
  const std::string path = (std::filesystem::temp_directory_path() / "aclm_terrain_series_test.csv").string();
  WriteSeriesCsv(path, s);
  std::ifstream in(path);
  std::string line;
  std::vector<std::string> lines;
  while (std::getline(in, line)) lines.push_back(line);
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(lines[0], "t,track_pos_m,track_ang_deg,joint_margin_rad,margin_robot,margin_joint");
  EXPECT_NE(lines[2].find(",gripper"), std::string::npos) << lines[2];
  EXPECT_NE(lines[3].find(",2.0000,"), std::string::npos) << lines[3];
  std::filesystem::remove(path);
  EXPECT_THROW(WriteSeriesCsv("/nonexistent-dir/x.csv", s), std::runtime_error);
}

}  // namespace
}  // namespace aclm::firmware
