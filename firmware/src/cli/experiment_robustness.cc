// aclm experiment robustness [--scenario NAME] [--masses 3,6] [--kinds mass,inertia]
//                            [--errors 0,0.2,...,1.0] [--trials N] [--noise 1] [--duration S]
//                            [--json FILE] [--plot OUT.png] [--out-dir DIR] [--config-dir DIR]
//                            [--jobs N] [--identify-payload]
// Issue 12 part 2, the paper's "robustness analysis": the task (two-robots-turn-box: 6.5 m
// with a sharp 90° turn) run in physics exactly as `aclm experiment terrains` runs a scenario
// (ExperimentRunOptions: the distributed MPC, the WBC and the estimator in the loop, the
// documented sensor noise) with the simulator's payload at each true mass (--masses; the
// payload file's inertia scaled alike) and the planner's and WBC's payload model wrong by
// each relative error (--errors; modelled = true × (1 + error)) in its mass or its inertia
// (--kinds). One cell per (mass, kind, error) with seeds 1..trials; per cell the box
// statistics of the payload's position and rotation tracking error over every control period
// of every trial, the success rate, and per (mass, kind) the first error level with a failed
// trial. Error 0 is one cell per mass, shared by both kinds. Table, DESIGN.md JSON, box plots
// (robustness_plot.py). Exit 0 when it ran (failures are results), 1 when a run could not
// start or the JSON could not be written, 2 on bad options. docs/results/robustness.md.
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
#include "aclm/firmware/experiment/robustness_experiment.h"
#include "aclm/firmware/runtime/team_runtime.h"
#include "aclm/firmware/experiment/terrain_experiment.h"
#include "aclm/firmware/experiment/tool_script.h"

namespace {

using namespace aclm::firmware;

struct RobustnessOptions {
  std::string scenario = "two-robots-turn-box";
  std::vector<double> masses{3.0, 6.0};
  std::vector<std::string> kinds{"mass", "inertia"};
  std::vector<double> errors{0.0, 0.2, 0.4, 0.6, 0.8, 1.0};
  int trials = 1;
  double noise = 1.0;
  double duration = 0.0;  // 0: the scenario's
  std::string json;
  std::string plot;
  std::string out_dir = "experiment-robustness";
  std::vector<std::string> config_dirs;
  int jobs = 1;
  bool identify_payload = false;  // --identify-payload
};

struct CellSpec {
  double mass = 0;
  ModelErrorKind kind = ModelErrorKind::kMass;
  double error = 0;
};

std::string Num(double v) {
  char b[32];
  std::snprintf(b, sizeof(b), "%g", v);
  return b;
}

std::string CellStem(const std::string& scenario, const CellSpec& c) {
  return scenario + "-m" + Num(c.mass) + "-" + ToString(c.kind) + Num(c.error);
}

// Every trial of one cell in this process. false when a run could not start.
bool RunCell(const RobustnessOptions& o, const ResolvedScenario& rs, const CellSpec& spec, std::size_t index,
             std::size_t total, RobustnessCell* cell) {
  const ExperimentCriteria criteria;
  cell->scenario = o.scenario;
  cell->mass_kg = spec.mass;
  cell->kind = spec.kind;
  cell->error = spec.error;
  cell->trials = o.trials;
  cell->identify_payload = o.identify_payload;
  std::vector<double> pos, ang;
  bool started = true;
  for (int t = 1; t <= o.trials; ++t) {
    const auto seed = static_cast<std::uint64_t>(t);
    const std::string stem = CellStem(o.scenario, spec) + "-seed" + std::to_string(seed);
    RunOptions ro = ExperimentRunOptions(o.scenario, o.config_dirs, o.duration, seed, o.noise, o.out_dir, stem,
                                         /*run_after_fault=*/false);
    ro.render.clear();
    ro.payload_mass = spec.mass;
    ro.model_error_mass = spec.kind == ModelErrorKind::kMass ? spec.error : 0.0;
    ro.model_error_inertia = spec.kind == ModelErrorKind::kInertia ? spec.error : 0.0;
    ro.identify_payload = o.identify_payload;
    const auto w0 = std::chrono::steady_clock::now();
    RunResult result;
    const int rc = RunTeam(ro, &result);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    TerrainRun run = EvaluateRun(o.scenario, rs.scenario.terrain, seed, o.noise, result, criteria);
    if (rc == kExitUsage || (rc == kExitFailure && result.loops.empty())) {
      run.success = false;
      run.failure = "the run did not start (exit " + std::to_string(rc) + ")";
      started = false;
    }
    cell->seeds.push_back(seed);
    cell->successes += run.success ? 1 : 0;
    if (!run.success) {
      // The first fault says what failed (a joint limit, the tilt, ...), the failure text why
      // the run is not a success.
      cell->failures.push_back("seed " + std::to_string(seed) + ": " + run.failure +
                               (run.faults.empty() ? std::string() : " (" + run.faults.front() + ")"));
    }
    pos.insert(pos.end(), result.series.track_pos.begin(), result.series.track_pos.end());
    ang.insert(ang.end(), result.series.track_ang.begin(), result.series.track_ang.end());
    const double g = std::isfinite(run.goal_err_m) ? run.goal_err_m : std::nan("");
    cell->goal_err_max_m = t == 1 ? g : std::max(cell->goal_err_max_m, g);
    if (std::isnan(g)) cell->goal_err_max_m = std::nan("");
    cell->track_pos_max_m = std::max(cell->track_pos_max_m, run.track_pos_max_m);
    cell->track_ang_max_deg = std::max(cell->track_ang_max_deg, run.track_ang_max_deg);
    if (o.identify_payload) {
      const PayloadIdReport& q = result.identification;
      const double err = q.have_report ? std::abs(q.mass_at_report - q.true_mass) / q.true_mass : std::nan("");
      cell->id_mass_err_max = t == 1 ? err : std::max(cell->id_mass_err_max, err);
      if (std::isnan(err)) cell->id_mass_err_max = std::nan("");
    }
    std::printf("  [%zu/%zu] mass %g kg, %s error %+g, seed %llu: %s after %.1f s simulated (%.0f s wall)%s%s\n",
                index, total, spec.mass, ToString(spec.kind), spec.error, static_cast<unsigned long long>(seed),
                run.success ? "ok" : "FAIL", run.duration, wall, run.failure.empty() ? "" : ": ",
                run.failure.c_str());
    std::fflush(stdout);
  }
  cell->track_pos = CalcBoxStats(pos);
  cell->track_ang = CalcBoxStats(ang, 180.0 / 3.14159265358979323846);
  return started;
}

// --jobs N: one child process per cell (RunTeam is one run per process at a time), at most N
// at once, each `aclm experiment robustness --masses M --kinds K --errors E ...` writing
// <out-dir>/<cell>.json and its output to <out-dir>/<cell>.log; the parent merges the cells.
// A child that ends without its JSON is a cell whose every trial failed.
bool RunChildren(const RobustnessOptions& o, const std::vector<CellSpec>& specs, std::vector<RobustnessCell>* cells) {
  const std::filesystem::path dir(o.out_dir);
  std::vector<RobustnessCell> per(specs.size());
  std::size_t finished = 0;
  bool all_started = true;
  auto log_of = [&](std::size_t i) { return (dir / (CellStem(o.scenario, specs[i]) + ".log")).string(); };
  auto args_of = [&](std::size_t i) {
    const std::string stem = CellStem(o.scenario, specs[i]);
    std::vector<std::string> args{"experiment", "robustness", "--scenario", o.scenario,
                                  "--masses", Num(specs[i].mass), "--kinds", ToString(specs[i].kind),
                                  "--errors", Num(specs[i].error), "--trials", std::to_string(o.trials),
                                  "--noise", Num(o.noise), "--duration", Num(o.duration),
                                  "--out-dir", o.out_dir, "--json", (dir / (stem + ".json")).string()};
    for (const std::string& c : o.config_dirs) {
      args.push_back("--config-dir");
      args.push_back(c);
    }
    if (o.identify_payload) args.push_back("--identify-payload");
    std::filesystem::remove(dir / (stem + ".json"));
    return args;
  };
  auto collect = [&](std::size_t i, int /*status*/) {
    const std::string json = (dir / (CellStem(o.scenario, specs[i]) + ".json")).string();
    const std::string log = log_of(i);
    std::ifstream in(json);
    std::stringstream text;
    text << in.rdbuf();
    try {
      if (!in) throw std::runtime_error("no " + json);
      std::vector<RobustnessCell> got = RobustnessCellsFromJson(text.str());
      if (got.size() != 1) throw std::runtime_error(json + " holds " + std::to_string(got.size()) + " cells");
      per[i] = std::move(got.front());
    } catch (const std::exception& e) {
      RobustnessCell& c = per[i];
      c.scenario = o.scenario;
      c.mass_kg = specs[i].mass;
      c.kind = specs[i].kind;
      c.error = specs[i].error;
      c.trials = o.trials;
      c.goal_err_max_m = std::nan("");
      c.failures.push_back("the child process ended without a result (" + std::string(e.what()) + "; see " + log + ")");
      all_started = false;
    }
    ++finished;
    std::printf("  [%zu/%zu] mass %g kg, %s error %+g: %d of %d trial(s) ok (%s)\n", finished, specs.size(),
                specs[i].mass, ToString(specs[i].kind), specs[i].error, per[i].successes, per[i].trials, log.c_str());
    std::fflush(stdout);
  };
  if (!RunChildJobs("aclm experiment robustness", specs.size(), o.jobs, args_of, log_of, collect)) return false;
  for (RobustnessCell& c : per) cells->push_back(std::move(c));
  return all_started;
}

int RunRobustness(const RobustnessOptions& o) {
  const char* cmd = "aclm experiment robustness";
  if (o.masses.empty() || o.errors.empty() || o.kinds.empty()) {
    std::fprintf(stderr, "%s: --masses, --kinds and --errors need at least one value each\n", cmd);
    return 2;
  }
  std::vector<ModelErrorKind> kinds;
  for (const std::string& k : o.kinds) {
    ModelErrorKind kind{};
    if (!ParseModelErrorKind(k, &kind)) {
      std::fprintf(stderr, "%s: --kinds: '%s' is not mass or inertia\n", cmd, k.c_str());
      return 2;
    }
    kinds.push_back(kind);
  }
  for (double m : o.masses) {
    if (!(m > 0.0 && m <= 500.0)) {
      std::fprintf(stderr, "%s: --masses: %g kg is out of range (0, 500]\n", cmd, m);
      return 2;
    }
  }
  for (double e : o.errors) {
    if (!(e >= -0.9 && e <= 4.0)) {
      std::fprintf(stderr, "%s: --errors: %g is out of range [-0.9, 4] (modelled = true x (1 + error))\n", cmd, e);
      return 2;
    }
  }
  ResolvedScenario rs;
  if (!ResolveExperimentScenario(cmd, o.config_dirs, o.scenario, &rs)) return 2;
  if (rs.payload.name.empty()) {
    std::fprintf(stderr, "%s: --scenario '%s' carries no payload\n", cmd, o.scenario.c_str());
    return 2;
  }
  if (!MakeOutDir(cmd, o.out_dir)) return 2;
  // The cells, mass-major; error 0 once per mass (it is the same run for every kind).
  std::vector<CellSpec> specs;
  for (double m : o.masses) {
    for (std::size_t k = 0; k < kinds.size(); ++k) {
      for (double e : o.errors) {
        if (e == 0.0 && k > 0) continue;
        specs.push_back({m, kinds[k], e});
      }
    }
  }
  std::printf("%s: %s, %zu cell(s) x %d trial(s), noise %g, clock sim, %d job(s), outputs in %s\n", cmd,
              o.scenario.c_str(), specs.size(), o.trials, o.noise, o.jobs, o.out_dir.c_str());
  std::fflush(stdout);
  std::vector<RobustnessCell> cells;
  bool started = true;
  if (o.jobs > 1 && specs.size() > 1) {
    started = RunChildren(o, specs, &cells);
  } else {
    for (std::size_t i = 0; i < specs.size(); ++i) {
      RobustnessCell c;
      started = RunCell(o, rs, specs[i], i + 1, specs.size(), &c) && started;
      cells.push_back(std::move(c));
    }
  }
  // The shared error-0 cell, copied to every other kind of its mass (table, JSON, plot).
  std::vector<RobustnessCell> all;
  for (const RobustnessCell& c : cells) {
    all.push_back(c);
    if (c.error != 0.0) continue;
    for (std::size_t k = 1; k < kinds.size(); ++k) {
      RobustnessCell copy = c;
      copy.kind = kinds[k];
      all.push_back(std::move(copy));
    }
  }
  std::printf("\n");
  PrintRobustnessTable(stdout, all);
  std::printf("\nsuccess: no fault, no damping while carrying, payload within 0.05 m and 2.0 deg of the goal at the "
              "end. Box statistics over every control period of every trial (whiskers 1.5 IQR). Paper: failure at "
              "about 67 %% model error.\n");
  int rc = started ? 0 : 1;
  if (!o.json.empty()) {
    std::vector<std::uint64_t> seeds;
    for (int t = 1; t <= o.trials; ++t) seeds.push_back(static_cast<std::uint64_t>(t));
    BenchMeta meta = ExperimentMeta("robustness", o.noise, o.duration, seeds);
    meta.robots = rs.scenario.robots;
    meta.horizon_nodes = static_cast<int>(std::lround(rs.scenario.mpc.horizon / rs.scenario.mpc.dt));
    meta.dt = rs.scenario.mpc.dt;
    meta.extra["scenario"] = o.scenario;
    meta.extra["payload"] = rs.payload.name;
    meta.extra["error_convention"] = "modelled = true x (1 + error)";
    meta.extra["jobs"] = std::to_string(o.jobs);
    if (!WriteExperimentJson(cmd, o.json, RobustnessJson(meta, all) + "\n")) return 1;
    if (!o.plot.empty()) {
      std::string error;
      if (!RunToolScript("robustness_plot.py", {o.plot, o.json}, &error)) {
        std::fprintf(stderr, "%s: plot: %s (plot skipped)\n", cmd, error.c_str());
      } else {
        std::printf("%s: wrote %s\n", cmd, o.plot.c_str());
      }
    }
  } else if (!o.plot.empty()) {
    std::fprintf(stderr, "%s: --plot needs --json (the plot is drawn from it); plot skipped\n", cmd);
  }
  return rc;
}

aclm::firmware::RunFn SetupRobustness(CLI::App& cmd) {
  auto o = std::make_shared<RobustnessOptions>();
  cmd.add_option("--scenario", o->scenario, "the task (a scenario with a payload)")->capture_default_str();
  cmd.add_option("--masses", o->masses, "true payload masses in kg, a,b,... (the payload's inertia scaled alike)")
      ->delimiter(',')
      ->capture_default_str();
  cmd.add_option("--kinds", o->kinds, "which model is wrong: mass, inertia (one series each)")
      ->delimiter(',')
      ->capture_default_str();
  cmd.add_option("--errors", o->errors, "relative model errors, modelled = true x (1 + e), e in [-0.9, 4]")
      ->delimiter(',')
      ->capture_default_str();
  cmd.add_option("--trials", o->trials, "runs per cell (sensor-noise seeds 1..N)")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  cmd.add_option("--noise", o->noise, "sensor-noise scale (0: none, 1: the documented levels)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--duration", o->duration, "seconds per run (default: the scenario's duration)")
      ->check(CLI::NonNegativeNumber);
  cmd.add_option("--json", o->json, "write the DESIGN.md JSON (two rows per cell, one first-failure row per mass and kind)");
  cmd.add_option("--plot", o->plot, "box plots of the tracking errors to OUT.png (needs --json)");
  cmd.add_option("--out-dir", o->out_dir, "directory for the CSV logs (and the children's JSON and logs)")
      ->capture_default_str();
  cmd.add_option("--config-dir", o->config_dirs, "extra configuration directory (searched first)");
  cmd.add_flag("--identify-payload", o->identify_payload,
               "every run identifies the payload online and plans with the estimate (docs/estimation.md)");
  cmd.add_option("--jobs", o->jobs, "cells at once, each in a child process (output in <out-dir>/<cell>.log)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  return [o] { return RunRobustness(*o); };
}

ACLM_REGISTER_COMMAND("experiment", "robustness",
                      "Payload model error in physics (MPC + WBC + estimator, sensor noise): tracking box statistics, "
                      "success rate and first failing error per true mass; table, JSON, box plots",
                      SetupRobustness);

}  // namespace
