// aclm experiment obstacles [--scenario NAME] [--seeds 1,2,3] [--noise 1] [--duration S]
//                           [--json FILE] [--out-dir DIR] [--config-dir DIR] [--no-plot]
//                           [--run-after-fault]
// Issue 12 part 1: the obstacle course in physics, run exactly as `aclm experiment terrains`
// runs a scenario (ExperimentRunOptions: the distributed MPC, the WBC and the estimator in the
// loop, the documented sensor noise), with the obstacle monitor on: per run the smallest
// clearance of every robot and of the payload to every obstacle from MuJoCo's geometry,
// obstacle contacts, the share of MPC solves with an active CBF constraint, goal error, and
// the payload's tracking error over the run and its 10-s windows; a table, the DESIGN.md
// JSON, the CSV log, series and clearance per run, and a plot (obstacles_plot.py). Exit 1 if
// any run is not a success (terrain success, no obstacle contact, positive clearance), 2 on
// bad options. docs/results/obstacles.md.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/config/config.h"
#include "aclm/firmware/experiment/obstacle_experiment.h"
#include "aclm/firmware/runtime/team_runtime.h"
#include "aclm/firmware/experiment/terrain_experiment.h"
#include "aclm/firmware/experiment/tool_script.h"

namespace {

using namespace aclm::firmware;

struct ObstacleOptions {
  std::string scenario = "two-robots-obstacle-course-box";
  std::vector<std::uint64_t> seeds{1};
  double noise = 1.0;
  double duration = 0.0;  // 0: the scenario's
  std::string json;
  std::string out_dir = "experiment-obstacles";
  std::vector<std::string> config_dirs;
  bool plot = true;
  bool run_after_fault = false;
};

std::string ObstacleList(const ObstacleReport& q) {
  std::string s;
  for (const auto& o : q.obstacles) {
    char b[64];
    std::snprintf(b, sizeof(b), "%s%.3f,%.3f,%.3f", s.empty() ? "" : ";", o[0], o[1], o[2]);
    s += b;
  }
  return s;
}

// "x,y;x,y;...": the payload's start and waypoints (the reference's corners).
std::string Reference(const ScenarioConfig& sc) {
  char b[64];
  std::snprintf(b, sizeof(b), "%.3f,%.3f", sc.start_position[0], sc.start_position[1]);
  std::string s = b;
  for (const WaypointConfig& w : sc.waypoints) {
    std::snprintf(b, sizeof(b), ";%.3f,%.3f", w.position[0], w.position[1]);
    s += b;
  }
  return s;
}

int RunObstacles(const ObstacleOptions& options) {
  // The shipped course, and courses under development in the configuration's experimental
  // tier (docs/configuration.md); every child run gets the same path.
  ObstacleOptions o = options;
  o.config_dirs = ConfigSearchPath::WithExperimental(o.config_dirs);
  if (o.seeds.empty()) {
    std::fprintf(stderr, "aclm experiment obstacles: --seeds needs at least one seed\n");
    return 2;
  }
  ResolvedScenario rs;
  if (!ResolveExperimentScenario("aclm experiment obstacles", o.config_dirs, o.scenario, &rs)) return 2;
  if (rs.terrain.obstacles.empty()) {
    std::fprintf(stderr, "aclm experiment obstacles: --scenario '%s': its terrain '%s' has no obstacles\n",
                 o.scenario.c_str(), rs.terrain.name.c_str());
    return 2;
  }
  if (!MakeOutDir("aclm experiment obstacles", o.out_dir)) return 2;
  std::printf("aclm experiment obstacles: %s, %zu seed(s), noise %g, clock sim, outputs in %s\n", o.scenario.c_str(),
              o.seeds.size(), o.noise, o.out_dir.c_str());
  std::fflush(stdout);
  const std::filesystem::path dir(o.out_dir);
  const ExperimentCriteria criteria;
  std::vector<ObstacleRun> runs;
  for (std::uint64_t seed : o.seeds) {
    const std::string stem = o.scenario + "-seed" + std::to_string(seed);
    RunOptions ro =
        ExperimentRunOptions(o.scenario, o.config_dirs, o.duration, seed, o.noise, o.out_dir, stem, o.run_after_fault);
    ro.monitor_obstacles = true;
    const auto w0 = std::chrono::steady_clock::now();
    RunResult result;
    const int rc = RunTeam(ro, &result);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    TerrainRun tr = EvaluateRun(o.scenario, rs.scenario.terrain, seed, o.noise, result, criteria);
    if (rc == kExitUsage || (rc == kExitFailure && result.loops.empty())) {
      tr.success = false;
      tr.failure = "the run did not start (exit " + std::to_string(rc) + ")";
    }
    tr.csv = ro.log;
    tr.render = std::filesystem::exists(ro.render) ? ro.render : "";
    ObstacleRun run = EvaluateObstacleRun(std::move(tr), result);
    const std::string series = (dir / (stem + "-series.csv")).string();
    const std::string clearance = (dir / (stem + "-clearance.csv")).string();
    const std::string plan_cbf = (dir / (stem + "-plan-cbf.csv")).string();
    try {
      WriteSeriesCsv(series, result.series);
      run.run.series_csv = series;
      WriteClearanceCsv(clearance, result.obstacles);
      run.clearance_csv = clearance;
      WritePlanCbfCsv(plan_cbf, result.obstacles);
      run.plan_cbf_csv = plan_cbf;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "aclm experiment obstacles: %s\n", e.what());
    }
    std::printf("  [%zu/%zu] seed %llu: %s after %.1f s simulated (%.0f s wall)%s%s\n", runs.size() + 1,
                o.seeds.size(), static_cast<unsigned long long>(seed), run.success ? "ok" : "FAIL", run.run.duration,
                wall, run.failure.empty() ? "" : ": ", run.failure.c_str());
    std::fflush(stdout);
    if (o.plot && !run.clearance_csv.empty() && !run.run.series_csv.empty()) {
      const std::string png = (dir / (stem + "-plot.png")).string();
      std::string error;
      if (!RunToolScript("obstacles_plot.py",
                         {png, o.scenario + " seed " + std::to_string(seed), ro.log, run.run.series_csv,
                          run.clearance_csv, ObstacleList(result.obstacles), Reference(rs.scenario)},
                         &error)) {
        std::fprintf(stderr, "aclm experiment obstacles: plot: %s (plot skipped)\n", error.c_str());
      }
    }
    runs.push_back(std::move(run));
  }

  std::printf("\n");
  PrintObstacleTable(stdout, runs);
  int failed = 0;
  for (const ObstacleRun& r : runs) failed += r.success ? 0 : 1;
  std::printf("\n%zu run(s), %d failed (success: no fault, no damping while carrying, payload within %.2f m and %.1f "
              "deg of the goal, no obstacle contact, positive clearance). CBF active: barrier argument < %.1f m^2/s "
              "at a node of the solve. Paper: max %.3f m / %.2f deg.\n",
              runs.size(), failed, criteria.goal_pos_tol, criteria.goal_yaw_tol * 180.0 / 3.14159265358979323846,
              runs.front().cbf_active_argument, kPaperObstacleTrackPosMax, kPaperObstacleTrackAngMax);
  if (!o.json.empty()) {
    BenchMeta meta = ExperimentMeta("obstacles", o.noise, o.duration, o.seeds);
    meta.robots = rs.scenario.robots;
    meta.horizon_nodes = static_cast<int>(std::lround(rs.scenario.mpc.horizon / rs.scenario.mpc.dt));
    meta.dt = rs.scenario.mpc.dt;
    meta.extra["scenario"] = o.scenario;
    meta.extra["clearance"] = "MuJoCo geoms: horizontal distance to each obstacle cylinder (obstacle_monitor.h)";
    if (!WriteExperimentJson("aclm experiment obstacles", o.json, ObstacleJson(meta, runs) + "\n")) return 1;
  }
  return failed == 0 ? 0 : 1;
}

aclm::firmware::RunFn SetupObstacles(CLI::App& cmd) {
  auto o = std::make_shared<ObstacleOptions>();
  cmd.add_option("--scenario", o->scenario, "scenario with obstacles")->capture_default_str();
  cmd.add_option("--seeds", o->seeds, "sensor-noise seeds, 1,2,3 (one run per seed)")
      ->delimiter(',')
      ->capture_default_str();
  cmd.add_option("--noise", o->noise, "sensor-noise scale (0: none, 1: the documented levels)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--duration", o->duration, "seconds per run (default: the scenario's duration)")
      ->check(CLI::NonNegativeNumber);
  cmd.add_option("--json", o->json, "write the DESIGN.md JSON, one result per seed, to FILE");
  cmd.add_option("--out-dir", o->out_dir, "directory for the CSV logs, series, clearances, renders and plots")
      ->capture_default_str();
  cmd.add_option("--config-dir", o->config_dirs, "extra configuration directory (searched first)");
  cmd.add_flag("!--no-plot", o->plot, "do not draw the per-run plots");
  cmd.add_flag("--run-after-fault", o->run_after_fault,
               "run the whole duration after a fault (default: the run ends 0.2 s after it)");
  return [o] { return RunObstacles(*o); };
}

ACLM_REGISTER_COMMAND("experiment", "obstacles",
                      "The obstacle course in physics (MPC + WBC + estimator, sensor noise): clearance and contacts "
                      "from MuJoCo geometry, CBF activity, goal, tracking; table, JSON, plots",
                      SetupObstacles);

}  // namespace
