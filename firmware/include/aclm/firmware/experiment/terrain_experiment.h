#pragma once
// The result of one `aclm experiment terrains` run (one scenario, one seed) computed from
// the team runtime's RunResult and its per-period series (run_series.h), the table it
// prints and the JSON row it writes (DESIGN.md "Benchmark output"; field names in
// docs/benchmarks.md, results in docs/results/terrains.md). Non-RT: allocates freely.

#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/config/config.h"
#include "aclm/firmware/runtime/run_series.h"
#include "aclm/firmware/runtime/team_runtime.h"

namespace aclm::firmware {

// The success bounds of issue 11: the payload within these of its goal at the end.
struct ExperimentCriteria {
  double goal_pos_tol = 0.05;                        // m, horizontal
  double goal_yaw_tol = 2.0 * 3.14159265358979323846 / 180.0;  // rad
};

// Order statistics of the finite samples of a series (NaN samples are skipped; n counts
// the finite ones). Nearest rank, as bench_report.h's Summarize; all zero when none.
struct SeriesStats {
  Summary summary;   // n, median, p90, p99, p999, max, mean, min
  double p95 = 0.0;
};
SeriesStats FiniteStats(const std::vector<double>& samples, double scale = 1.0);

// The smallest joint-limit margin of a run and where it was (rad; NaN and −1 when the
// series has no robot in ready/carry).
struct JointMarginMin {
  double margin = 0.0;
  int robot = -1;
  int joint = -1;
  double t = 0.0;
};
JointMarginMin MinJointMargin(const RunSeries& s);

// The first time from which the payload stays within the criteria of the goal until the
// end of the series (s); NaN when the last sample is outside (or the series has no payload).
double TimeToGoal(const RunSeries& s, double goal_x, double goal_y, double goal_yaw, const ExperimentCriteria& c);

struct TerrainRun {
  std::string scenario, terrain;
  int robots = 0;
  std::uint64_t seed = 0;
  double noise = 0.0;
  double duration = 0.0;        // s simulated
  int exit_code = 0;            // RunTeam's
  bool payload = false;         // false: no goal or tracking numbers (NaN)
  bool success = false;
  std::string failure;          // why not a success ("" when it is)
  double time_to_goal = 0.0;    // s, TimeToGoal of a success; NaN otherwise
  double goal_err_m = 0.0, goal_err_deg = 0.0;
  double track_pos_max_m = 0.0, track_pos_p95_m = 0.0;
  double track_pos_est_frame_max_m = 0.0;  // RunResult::payload_track_pos_est_frame_max
  double track_ang_max_deg = 0.0, track_ang_p95_deg = 0.0;
  SeriesStats track_pos;        // m
  JointMarginMin margin;
  std::string margin_joint;     // "robot 0 rh_calf" or ""
  std::int64_t wbc_fallbacks = 0, estimator_faults = 0, nan_commands = 0;
  std::vector<std::string> faults;  // "robot 0 carry -> fault (joint limit) at 5.90 s"
  int damping_entries = 0;      // transitions to damping after the team began to carry
  std::int64_t wbc_deadline_misses = 0, mpc_deadline_misses = 0;
  double mpc_solve_max_ms = 0.0, wbc_compute_max_us = 0.0;
  std::string csv, series_csv, render;  // output files ("" when not written)
};

// The RunOptions of one experiment run (shared by `aclm experiment terrains` and `aclm
// experiment obstacles`): sim HAL, sim clock, the estimator in the loop, sensor noise, no LCM,
// quiet, the CSV log <out_dir>/<stem>.csv, the final render <stem>.png, the per-period series,
// and (unless run_after_fault) the run ends 0.2 s after its first fault.
RunOptions ExperimentRunOptions(const std::string& scenario, const std::vector<std::string>& config_dirs,
                                double duration, std::uint64_t seed, double noise, const std::string& out_dir,
                                const std::string& stem, bool run_after_fault);

// "1,2,3": the seeds as `--seeds` takes them.
std::string JoinSeeds(const std::vector<std::uint64_t>& seeds);

// The JSON meta every experiment writes: clock sim, the experiment's name, the sim HAL with
// the estimator in the loop, the noise, the `--duration` override and the seeds.
BenchMeta ExperimentMeta(const std::string& experiment, double noise, double duration,
                         const std::vector<std::uint64_t>& seeds);

// Writes `text` to `path`; false (and a message naming `command` and the file) on failure.
bool WriteExperimentJson(const char* command, const std::string& path, const std::string& text);

// `--scenario` on the search path of `config_dirs`; false (and a message naming `command`, the
// scenario and the loader's error) when it does not resolve.
bool ResolveExperimentScenario(const char* command, const std::vector<std::string>& config_dirs,
                               const std::string& scenario, ResolvedScenario* out);

// Creates `--out-dir` (and its parents); false (and a message naming `command`) when it cannot.
bool MakeOutDir(const char* command, const std::string& dir);

// `--jobs`: runs `count` children of this very binary, at most `jobs` at a time. Child i gets
// the arguments `args_of(i)` (without the program) and its stdout and stderr in `log_of(i)`;
// `on_done(i, status)` runs (in this thread) as each ends, with waitpid's status. False (and a
// message naming `command`) when a child cannot be started or waited for.
bool RunChildJobs(const char* command, std::size_t count, int jobs,
                  const std::function<std::vector<std::string>(std::size_t)>& args_of,
                  const std::function<std::string(std::size_t)>& log_of,
                  const std::function<void(std::size_t, int)>& on_done);

// Everything above from one run. `noise`/`seed` as the run used them.
TerrainRun EvaluateRun(const std::string& scenario, const std::string& terrain, std::uint64_t seed, double noise,
                       const RunResult& r, const ExperimentCriteria& c);

// The JSON row: the DESIGN.md keys (statistics of the payload position tracking error, m)
// plus the experiment's fields, named in docs/benchmarks.md.
BenchResult ToBenchResult(const TerrainRun& run);
// The whole file: BenchReport's document with each row's experiment fields typed (booleans,
// null for NaN, the list of faults).
std::string TerrainJson(const BenchMeta& meta, const std::vector<TerrainRun>& runs);

// The runs back from TerrainJson's text (`--jobs`: the parent reads its children's files).
// Throws (nlohmann::json's exceptions) on malformed JSON or a missing field. The margin's
// robot and joint indices are not in the JSON (its text `margin_joint` is).
std::vector<TerrainRun> TerrainRunsFromJson(const std::string& text);

// One row per run.
void PrintTerrainTable(std::FILE* out, const std::vector<TerrainRun>& runs);

// t, track_pos_m, track_ang_deg, joint_margin_rad, margin_robot, margin_joint (the plot
// script's input). Throws std::runtime_error naming the file on failure.
void WriteSeriesCsv(const std::string& path, const RunSeries& s);

}  // namespace aclm::firmware
