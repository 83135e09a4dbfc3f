// aclm experiment terrains [--scenarios a,b,...] [--seeds 1,2,3] [--noise 1] [--duration S]
//                          [--json FILE] [--out-dir DIR] [--config-dir DIR] [--no-plot]
//                          [--run-after-fault] [--jobs N]
// Issue 11 item 4: every scenario × seed run in physics exactly as `aclm run --hal sim
// --clock sim` (the distributed MPC, the WBC and the estimator in the loop, the documented
// sensor noise), one result per run (terrain_experiment.h), a table, the DESIGN.md JSON, and
// per run the CSV log, the per-period series and the rendered final state; per scenario a
// plot of tracking error and joint margin (tools/terrains_plot.py). Exit 1 if any run is not
// a success, 2 on bad options. docs/results/terrains.md.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/config/config.h"
#include "aclm/firmware/runtime/team_runtime.h"
#include "aclm/firmware/experiment/terrain_experiment.h"
#include "aclm/firmware/experiment/tool_script.h"

namespace {

using namespace aclm::firmware;

struct ExperimentOptions {
  std::vector<std::string> scenarios;  // empty: every scenario on the search path
  std::vector<std::uint64_t> seeds{1};
  double noise = 1.0;
  double duration = 0.0;  // 0: each scenario's
  std::string json;
  std::string out_dir = "experiment-terrains";
  std::vector<std::string> config_dirs;
  bool plot = true;
  bool run_after_fault = false;  // default: a run ends 0.2 s after its first fault
  int jobs = 1;                  // scenarios run as this many child processes at once
};

// Every seed of one scenario in this process, then its plot.
void RunScenario(const ExperimentOptions& o, const std::string& name, const ResolvedScenario& rs,
                 const ExperimentCriteria& criteria, std::size_t total, std::vector<TerrainRun>* runs) {
  const std::filesystem::path dir(o.out_dir);
  std::vector<std::string> series_files;
  for (std::uint64_t seed : o.seeds) {
    const std::string stem = name + "-seed" + std::to_string(seed);
    const RunOptions ro =
        ExperimentRunOptions(name, o.config_dirs, o.duration, seed, o.noise, o.out_dir, stem, o.run_after_fault);
    const auto w0 = std::chrono::steady_clock::now();
    RunResult result;
    const int rc = RunTeam(ro, &result);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    TerrainRun run = EvaluateRun(name, rs.scenario.terrain, seed, o.noise, result, criteria);
    if (rc == kExitUsage || (rc == kExitFailure && result.loops.empty())) {
      run.success = false;
      run.failure = "the run did not start (exit " + std::to_string(rc) + ")";
    }
    run.csv = ro.log;
    run.render = std::filesystem::exists(ro.render) ? ro.render : "";
    const std::string series = (dir / (stem + "-series.csv")).string();
    try {
      WriteSeriesCsv(series, result.series);
      run.series_csv = series;
      series_files.push_back(series);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "aclm experiment terrains: %s\n", e.what());
    }
    std::printf("  [%zu/%zu] %s seed %llu: %s after %.1f s simulated (%.0f s wall)%s%s\n", runs->size() + 1, total,
                name.c_str(), static_cast<unsigned long long>(seed), run.success ? "ok" : "FAIL", run.duration, wall,
                run.failure.empty() ? "" : ": ", run.failure.c_str());
    std::fflush(stdout);
    runs->push_back(std::move(run));
  }
  if (o.plot && !series_files.empty()) {
    const std::string png = (dir / (name + "-plot.png")).string();
    std::vector<std::string> args{png, name};
    args.insert(args.end(), series_files.begin(), series_files.end());
    std::string error;
    if (!RunToolScript("terrains_plot.py", args, &error)) {
      std::fprintf(stderr, "aclm experiment terrains: plot: %s (plot skipped)\n", error.c_str());
    }
  }
}

// --jobs N: one child process per scenario (RunTeam is one run per process at a time), at
// most N at once, each `aclm experiment terrains --scenarios NAME ...` writing
// <out-dir>/<name>.json and its output to <out-dir>/<name>.log; the parent merges the rows.
// A child that ends without its JSON is a failed run of every seed.
bool RunChildren(const ExperimentOptions& o, const std::vector<std::string>& names, std::vector<TerrainRun>* runs) {
  const std::filesystem::path dir(o.out_dir);
  std::vector<std::vector<TerrainRun>> per(names.size());
  std::size_t finished = 0;
  auto log_of = [&](std::size_t i) { return (dir / (names[i] + ".log")).string(); };
  auto args_of = [&](std::size_t i) {
    std::vector<std::string> args{"experiment", "terrains", "--scenarios", names[i], "--seeds", JoinSeeds(o.seeds),
                                  "--noise", std::to_string(o.noise), "--duration", std::to_string(o.duration),
                                  "--out-dir", o.out_dir, "--json", (dir / (names[i] + ".json")).string()};
    for (const std::string& c : o.config_dirs) {
      args.push_back("--config-dir");
      args.push_back(c);
    }
    if (!o.plot) args.push_back("--no-plot");
    if (o.run_after_fault) args.push_back("--run-after-fault");
    std::filesystem::remove(dir / (names[i] + ".json"));
    return args;
  };
  auto collect = [&](std::size_t i, int status) {
    const std::string json = (dir / (names[i] + ".json")).string();
    const std::string log = log_of(i);
    std::ifstream in(json);
    std::stringstream text;
    text << in.rdbuf();
    try {
      if (!in) throw std::runtime_error("no " + json);
      per[i] = TerrainRunsFromJson(text.str());
    } catch (const std::exception& e) {
      for (std::uint64_t seed : o.seeds) {
        TerrainRun r;
        r.scenario = names[i];
        r.seed = seed;
        r.noise = o.noise;
        r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        r.failure = "the child process ended without a result (" + std::string(e.what()) + "; see " + log + ")";
        r.time_to_goal = r.goal_err_m = r.goal_err_deg = std::nan("");
        per[i].push_back(std::move(r));
      }
    }
    ++finished;
    int ok = 0;
    for (const TerrainRun& r : per[i]) ok += r.success ? 1 : 0;
    std::printf("  [%zu/%zu] %s: %d of %zu run(s) ok (%s)\n", finished, names.size(), names[i].c_str(), ok,
                per[i].size(), log.c_str());
    std::fflush(stdout);
  };
  if (!RunChildJobs("aclm experiment terrains", names.size(), o.jobs, args_of, log_of, collect)) return false;
  for (std::vector<TerrainRun>& v : per) {
    for (TerrainRun& r : v) runs->push_back(std::move(r));
  }
  return true;
}

int RunTerrains(const ExperimentOptions& o) {
  if (o.seeds.empty()) {
    std::fprintf(stderr, "aclm experiment terrains: --seeds needs at least one seed\n");
    return 2;
  }
  // Every scenario is resolved before the first run, so a bad name fails at once.
  const ConfigSearchPath search = ConfigSearchPath::ForThisProcess(o.config_dirs);
  const std::vector<std::string> names = o.scenarios.empty() ? search.List("scenarios") : o.scenarios;
  std::vector<ResolvedScenario> resolved;
  for (const std::string& n : names) {
    try {
      resolved.push_back(ResolveScenario(search, n));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "aclm experiment terrains: --scenarios '%s': %s\n", n.c_str(), e.what());
      return 2;
    }
  }
  if (resolved.empty()) {
    std::fprintf(stderr, "aclm experiment terrains: no scenarios found\n");
    return 2;
  }
  if (!MakeOutDir("aclm experiment terrains", o.out_dir)) return 2;
  const ExperimentCriteria criteria;

  std::vector<TerrainRun> runs;
  const std::size_t total = resolved.size() * o.seeds.size();
  std::printf("aclm experiment terrains: %zu scenario(s) x %zu seed(s), noise %g, clock sim, %d job(s), outputs in %s\n",
              resolved.size(), o.seeds.size(), o.noise, o.jobs, o.out_dir.c_str());
  std::fflush(stdout);
  if (o.jobs > 1 && resolved.size() > 1) {
    if (!RunChildren(o, names, &runs)) return 1;
  } else {
    for (std::size_t i = 0; i < resolved.size(); ++i) RunScenario(o, names[i], resolved[i], criteria, total, &runs);
  }

  std::printf("\n");
  PrintTerrainTable(stdout, runs);
  int failed = 0;
  for (const TerrainRun& r : runs) failed += r.success ? 0 : 1;
  std::printf("\n%zu run(s), %d failed (success: no fault, no damping while carrying, payload within %.2f m and "
              "%.1f deg of the goal)\n",
              runs.size(), failed, criteria.goal_pos_tol, criteria.goal_yaw_tol * 180.0 / 3.14159265358979323846);
  if (!o.json.empty()) {
    BenchMeta meta = ExperimentMeta("terrains", o.noise, o.duration, o.seeds);  // robots: per row (tag)
    meta.extra["jobs"] = std::to_string(o.jobs);
    if (!WriteExperimentJson("aclm experiment terrains", o.json, TerrainJson(meta, runs) + "\n")) return 1;
  }
  return failed == 0 ? 0 : 1;
}

aclm::firmware::RunFn SetupTerrains(CLI::App& cmd) {
  auto o = std::make_shared<ExperimentOptions>();
  cmd.add_option("--scenarios", o->scenarios, "scenario names, a,b,... (default: every scenario found)")
      ->delimiter(',');
  cmd.add_option("--seeds", o->seeds, "sensor-noise seeds, 1,2,3 (one run per scenario and seed)")
      ->delimiter(',')
      ->capture_default_str();
  cmd.add_option("--noise", o->noise, "sensor-noise scale (0: none, 1: the documented levels)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--duration", o->duration, "seconds per run (default: each scenario's duration)")
      ->check(CLI::NonNegativeNumber);
  cmd.add_option("--json", o->json, "write the DESIGN.md JSON, one result per scenario and seed, to FILE");
  cmd.add_option("--out-dir", o->out_dir, "directory for the CSV logs, series, renders and plots")
      ->capture_default_str();
  cmd.add_option("--config-dir", o->config_dirs, "extra configuration directory (searched first)");
  cmd.add_flag("!--no-plot", o->plot, "do not draw the per-scenario plots");
  cmd.add_option("--jobs", o->jobs, "scenarios at once, each in a child process (output in <out-dir>/<scenario>.log)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd.add_flag("--run-after-fault", o->run_after_fault,
               "run the whole duration after a fault (default: the run ends 0.2 s after it)");
  return [o] { return RunTerrains(*o); };
}

ACLM_REGISTER_COMMAND("experiment", "terrains",
                      "Every scenario x seed in physics (MPC + WBC + estimator, sensor noise): success, goal, "
                      "tracking, joint margins, faults; table, JSON, plots, renders",
                      SetupTerrains);

}  // namespace
