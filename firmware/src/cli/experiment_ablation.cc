// aclm experiment ablation [--scenario NAME] [--modes full,force,torque_x] [--seeds 1]
//                          [--payload-mass KG] [--noise 1] [--duration S] [--json FILE]
//                          [--plot OUT.png] [--out-dir DIR] [--config-dir DIR]
// Issue 12 part 3, the paper's "force-only vs full wrench": the same task in physics
// (ExperimentRunOptions: the distributed MPC, the WBC and the estimator in the loop, the
// documented sensor noise) once per handle-wrench mode ([wrench] mode, config.h: full, force,
// torque_x) and seed; per run the payload's tilt in MuJoCo (its angular error against the
// level reference: statistics, when it peaked, the mean over the first and last 5 s), its
// rotation and position error against the plan, the time of the first fault, and the series
// CSV; a table, the DESIGN.md JSON (one row per mode and seed) and a plot of the angular
// errors over time per mode (ablation_plot.py).
// Exit 0 when every run ran (faults are results), 1 when one could not start or the JSON
// could not be written, 2 on bad options. docs/results/ablation.md.
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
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

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
constexpr double kWindow = 5.0;  // s: the first / last window of the drift numbers

struct AblationOptions {
  std::string scenario = "two-robots-turn-box";
  std::vector<std::string> modes{"full", "force", "torque_x"};
  std::vector<std::uint64_t> seeds{1};
  double payload_mass = std::numeric_limits<double>::quiet_NaN();  // NaN: the payload file's
  double noise = 1.0;
  double duration = 0.0;  // 0: the scenario's
  std::string json;
  std::string plot;
  std::string out_dir = "experiment-ablation";
  std::vector<std::string> config_dirs;
};

struct AblationRun {
  std::string mode;
  TerrainRun run;             // success, goal, tracking maxima, faults (terrain_experiment.h)
  SeriesStats ang;            // deg, rotation error vs plan over the run
  double ang_first_mean = 0;  // deg, mean over the first kWindow s with a plan
  double ang_last_mean = 0;   // deg, mean over the last kWindow s of the run
  // deg, the payload's tilt sqrt(roll² + pitch²) in the simulator, every logged WBC cycle: its
  // reference is level on flat ground, so this is the angular error against the task (the
  // error against the plan above hides a drift that the re-planned plan follows).
  SeriesStats tilt;
  double tilt_max_t = 0;      // s, when the tilt was largest
  double tilt_first_mean = 0, tilt_last_mean = 0;  // deg, first / last kWindow s
  double fault_t = 0;         // s of the first fault; NaN if none
};

// t and the payload's tilt (deg) from the run's CSV log (columns t, payload_roll,
// payload_pitch); empty if the log cannot be read.
void ReadTilt(const std::string& log, std::vector<double>* t, std::vector<double>* tilt) {
  std::FILE* f = std::fopen(log.c_str(), "r");
  if (f == nullptr) return;
  std::string line;
  auto next_line = [&]() {
    line.clear();
    int c;
    while ((c = std::fgetc(f)) != EOF && c != '\n') line.push_back(static_cast<char>(c));
    return !(line.empty() && c == EOF);
  };
  auto split = [](const std::string& s) {
    std::vector<std::string> out(1);
    for (char ch : s) {
      if (ch == ',') {
        out.emplace_back();
      } else {
        out.back().push_back(ch);
      }
    }
    return out;
  };
  int c_t = -1, c_roll = -1, c_pitch = -1;
  if (next_line()) {
    const std::vector<std::string> h = split(line);
    for (std::size_t k = 0; k < h.size(); ++k) {
      if (h[k] == "t") c_t = static_cast<int>(k);
      if (h[k] == "payload_roll") c_roll = static_cast<int>(k);
      if (h[k] == "payload_pitch") c_pitch = static_cast<int>(k);
    }
  }
  if (c_t >= 0 && c_roll >= 0 && c_pitch >= 0) {
    const auto need = static_cast<std::size_t>(std::max({c_t, c_roll, c_pitch}));
    while (next_line()) {
      const std::vector<std::string> v = split(line);
      if (v.size() <= need) continue;
      t->push_back(std::strtod(v[static_cast<std::size_t>(c_t)].c_str(), nullptr));
      const double r = std::strtod(v[static_cast<std::size_t>(c_roll)].c_str(), nullptr);
      const double p = std::strtod(v[static_cast<std::size_t>(c_pitch)].c_str(), nullptr);
      tilt->push_back(std::hypot(r, p) * kRadToDeg);
    }
  }
  std::fclose(f);
}

double MeanIn(const std::vector<double>& t, const std::vector<double>& v, double t0, double t1) {
  double sum = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    if (t[k] < t0 || t[k] >= t1 || !std::isfinite(v[k])) continue;
    sum += v[k];
    ++n;
  }
  return n > 0 ? sum / n : std::numeric_limits<double>::quiet_NaN();
}

// The mean of the finite samples of `v` whose time lies in [t0, t1).
double WindowMean(const RunSeries& s, const std::vector<double>& v, double t0, double t1) {
  double sum = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < s.size(); ++k) {
    if (s.t[k] < t0 || s.t[k] >= t1 || !std::isfinite(v[k])) continue;
    sum += v[k];
    ++n;
  }
  return n > 0 ? sum / n : std::numeric_limits<double>::quiet_NaN();
}

int RunAblation(const AblationOptions& o) {
  const char* cmd = "aclm experiment ablation";
  if (o.modes.empty() || o.seeds.empty()) {
    std::fprintf(stderr, "%s: --modes and --seeds need at least one value each\n", cmd);
    return 2;
  }
  for (const std::string& m : o.modes) {
    HandleWrenchMode mode{};
    if (!ParseHandleWrenchMode(m, &mode)) {
      std::fprintf(stderr, "%s: --modes: '%s' is not full, force or torque_x\n", cmd, m.c_str());
      return 2;
    }
  }
  if (!std::isnan(o.payload_mass) && !(o.payload_mass > 0.0 && o.payload_mass <= 500.0)) {
    std::fprintf(stderr, "%s: --payload-mass %g kg is out of range (0, 500]\n", cmd, o.payload_mass);
    return 2;
  }
  ResolvedScenario rs;
  if (!ResolveExperimentScenario(cmd, o.config_dirs, o.scenario, &rs)) return 2;
  if (rs.payload.name.empty()) {
    std::fprintf(stderr, "%s: --scenario '%s' carries no payload\n", cmd, o.scenario.c_str());
    return 2;
  }
  if (!MakeOutDir(cmd, o.out_dir)) return 2;
  const double mass = std::isnan(o.payload_mass) ? rs.payload.mass : o.payload_mass;
  std::printf("%s: %s, payload %g kg, modes %zu x %zu seed(s), noise %g, clock sim, outputs in %s\n", cmd,
              o.scenario.c_str(), mass, o.modes.size(), o.seeds.size(), o.noise, o.out_dir.c_str());
  std::fflush(stdout);
  const std::filesystem::path dir(o.out_dir);
  const ExperimentCriteria criteria;
  std::vector<AblationRun> runs;
  std::vector<std::string> plot_args;
  bool started = true;
  for (const std::string& mode : o.modes) {
    for (std::uint64_t seed : o.seeds) {
      const std::string stem = o.scenario + "-" + mode + "-seed" + std::to_string(seed);
      RunOptions ro = ExperimentRunOptions(o.scenario, o.config_dirs, o.duration, seed, o.noise, o.out_dir, stem,
                                           /*run_after_fault=*/false);
      ro.render.clear();
      ro.wrench_mode = mode;
      ro.payload_mass = o.payload_mass;
      const auto w0 = std::chrono::steady_clock::now();
      RunResult result;
      const int rc = RunTeam(ro, &result);
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
      AblationRun a;
      a.mode = mode;
      a.run = EvaluateRun(o.scenario, rs.scenario.terrain, seed, o.noise, result, criteria);
      if (rc == kExitUsage || (rc == kExitFailure && result.loops.empty())) {
        a.run.success = false;
        a.run.failure = "the run did not start (exit " + std::to_string(rc) + ")";
        started = false;
      }
      const RunSeries& s = result.series;
      std::vector<double> ang_deg(s.track_ang.size());
      for (std::size_t k = 0; k < ang_deg.size(); ++k) ang_deg[k] = s.track_ang[k] * kRadToDeg;
      a.ang = FiniteStats(ang_deg);
      double t_first = std::numeric_limits<double>::quiet_NaN();
      for (std::size_t k = 0; k < s.size(); ++k) {
        if (std::isfinite(ang_deg[k])) {
          t_first = s.t[k];
          break;
        }
      }
      const double t_end = s.size() > 0 ? s.t.back() : 0.0;
      a.ang_first_mean = WindowMean(s, ang_deg, t_first, t_first + kWindow);
      a.ang_last_mean = WindowMean(s, ang_deg, t_end - kWindow, t_end + 1.0);
      std::vector<double> tt, tilt;
      ReadTilt(ro.log, &tt, &tilt);
      a.tilt = FiniteStats(tilt);
      a.tilt_max_t = std::numeric_limits<double>::quiet_NaN();
      for (std::size_t k = 0; k < tilt.size(); ++k) {
        if (tilt[k] == a.tilt.summary.max && a.tilt.summary.n > 0) {
          a.tilt_max_t = tt[k];
          break;
        }
      }
      const double tt_end = tt.empty() ? 0.0 : tt.back();
      a.tilt_first_mean = MeanIn(tt, tilt, t_first, t_first + kWindow);
      a.tilt_last_mean = MeanIn(tt, tilt, tt_end - kWindow, tt_end + 1.0);
      a.fault_t = std::numeric_limits<double>::quiet_NaN();
      for (const Transition& t : result.transitions) {
        if (t.to == Mode::kFault) {
          a.fault_t = static_cast<double>(t.t_ns) * 1e-9;
          break;
        }
      }
      const std::string series = (dir / (stem + "-series.csv")).string();
      try {
        WriteSeriesCsv(series, s);
        a.run.series_csv = series;
        plot_args.push_back(mode + " seed " + std::to_string(seed) + "=" + series + "=" + ro.log);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "%s: %s\n", cmd, e.what());
      }
      std::printf("  [%zu/%zu] %s seed %llu: %s after %.1f s simulated (%.0f s wall)%s%s\n", runs.size() + 1,
                  o.modes.size() * o.seeds.size(), mode.c_str(), static_cast<unsigned long long>(seed),
                  a.run.success ? "ok" : "FAIL", a.run.duration, wall, a.run.failure.empty() ? "" : ": ",
                  a.run.failure.c_str());
      std::fflush(stdout);
      runs.push_back(std::move(a));
    }
  }

  std::printf("\n%-9s %4s %-7s %-30s %-15s %-24s %-10s %s\n", "mode", "seed", "result",
              "tilt deg: median p95 max (t)", "first/last 5 s", "vs plan deg: median max", "pos max m", "fault");
  for (const AblationRun& a : runs) {
    char tilt[64], drift[64], ang[64], fault[32];
    std::snprintf(tilt, sizeof(tilt), "%.3f %.3f %.3f (%.1f s)", a.tilt.summary.median, a.tilt.p95,
                  a.tilt.summary.max, a.tilt_max_t);
    std::snprintf(drift, sizeof(drift), "%.3f / %.3f", a.tilt_first_mean, a.tilt_last_mean);
    std::snprintf(ang, sizeof(ang), "%.3f %.3f", a.ang.summary.median, a.ang.summary.max);
    std::snprintf(fault, sizeof(fault), std::isnan(a.fault_t) ? "-" : "%.2f s", a.fault_t);
    std::printf("%-9s %4llu %-7s %-30s %-15s %-24s %-10.4f %s%s%s\n", a.mode.c_str(),
                static_cast<unsigned long long>(a.run.seed), a.run.success ? "ok" : "FAIL", tilt, drift, ang,
                a.run.track_pos_max_m, fault, a.run.faults.empty() ? "" : "  ",
                a.run.faults.empty() ? "" : a.run.faults.front().c_str());
  }
  std::printf("\ntilt: the payload's sqrt(roll^2 + pitch^2) in MuJoCo (its reference is level). vs plan: the rotation "
              "between the payload's planned and simulated orientation. Paper: force-only drifts in angle and becomes "
              "unstable, full wrench stays bounded.\n");
  if (!o.json.empty()) {
    BenchMeta meta = ExperimentMeta("ablation", o.noise, o.duration, o.seeds);
    meta.robots = rs.scenario.robots;
    meta.horizon_nodes = static_cast<int>(std::lround(rs.scenario.mpc.horizon / rs.scenario.mpc.dt));
    meta.dt = rs.scenario.mpc.dt;
    meta.extra["scenario"] = o.scenario;
    meta.extra["payload"] = rs.payload.name;
    meta.extra["payload_mass_kg"] = std::to_string(mass);
    BenchReport report(meta);
    for (const AblationRun& a : runs) {
      BenchResult b;
      b.name = "ablation.payload_tilt";
      b.unit = "deg";
      b.stats = a.tilt.summary;
      b.tags["scenario"] = o.scenario;
      b.tags["robots"] = std::to_string(rs.scenario.robots);
      b.tags["solver"] = "distributed";
      b.tags["metric"] = "payload_tracking";
      b.tags["wrench_mode"] = a.mode;
      b.numbers["seed"] = static_cast<double>(a.run.seed);
      b.numbers["p95"] = a.tilt.p95;
      b.numbers["max_t_s"] = a.tilt_max_t;
      b.numbers["first_5s_mean_deg"] = a.tilt_first_mean;
      b.numbers["last_5s_mean_deg"] = a.tilt_last_mean;
      b.numbers["track_ang_median_deg"] = a.ang.summary.median;
      b.numbers["track_ang_p95_deg"] = a.ang.p95;
      b.numbers["track_ang_max_deg"] = a.ang.summary.max;
      b.numbers["track_ang_first_5s_mean_deg"] = a.ang_first_mean;
      b.numbers["track_ang_last_5s_mean_deg"] = a.ang_last_mean;
      b.numbers["fault_t_s"] = a.fault_t;
      b.numbers["duration_s"] = a.run.duration;
      b.numbers["goal_err_m"] = a.run.goal_err_m;
      b.numbers["goal_err_deg"] = a.run.goal_err_deg;
      b.numbers["track_pos_max_m"] = a.run.track_pos_max_m;
      b.numbers["track_pos_p95_m"] = a.run.track_pos_p95_m;
      b.numbers["wbc_fallbacks"] = static_cast<double>(a.run.wbc_fallbacks);
      report.Add(std::move(b));
    }
    nlohmann::ordered_json doc = nlohmann::ordered_json::parse(report.ToJson());
    for (std::size_t k = 0; k < runs.size(); ++k) {
      doc["results"][k]["success"] = runs[k].run.success;
      doc["results"][k]["failure"] = runs[k].run.failure;
      doc["results"][k]["faults"] = runs[k].run.faults;
    }
    if (!WriteExperimentJson(cmd, o.json, doc.dump(2) + "\n")) return 1;
  }
  if (!o.plot.empty() && !plot_args.empty()) {
    std::vector<std::string> args{o.plot, o.scenario + ", payload " + std::to_string(mass).substr(0, 4) + " kg"};
    args.insert(args.end(), plot_args.begin(), plot_args.end());
    std::string error;
    if (!RunToolScript("ablation_plot.py", args, &error)) {
      std::fprintf(stderr, "%s: plot: %s (plot skipped)\n", cmd, error.c_str());
    } else {
      std::printf("%s: wrote %s\n", cmd, o.plot.c_str());
    }
  }
  return started ? 0 : 1;
}

aclm::firmware::RunFn SetupAblation(CLI::App& cmd) {
  auto o = std::make_shared<AblationOptions>();
  cmd.add_option("--scenario", o->scenario, "the task (a scenario with a payload)")->capture_default_str();
  cmd.add_option("--modes", o->modes, "handle wrench modes: full, force, torque_x ([wrench] mode)")
      ->delimiter(',')
      ->capture_default_str();
  cmd.add_option("--seeds", o->seeds, "sensor-noise seeds, 1,2,3 (one run per mode and seed)")
      ->delimiter(',')
      ->capture_default_str();
  cmd.add_option("--payload-mass", o->payload_mass, "true payload mass in kg (default: the payload file's)");
  cmd.add_option("--noise", o->noise, "sensor-noise scale (0: none, 1: the documented levels)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--duration", o->duration, "seconds per run (default: the scenario's duration)")
      ->check(CLI::NonNegativeNumber);
  cmd.add_option("--json", o->json, "write the DESIGN.md JSON, one result per mode and seed, to FILE");
  cmd.add_option("--plot", o->plot, "angular tracking error over time per mode to OUT.png");
  cmd.add_option("--out-dir", o->out_dir, "directory for the CSV logs and series")->capture_default_str();
  cmd.add_option("--config-dir", o->config_dirs, "extra configuration directory (searched first)");
  return [o] { return RunAblation(*o); };
}

ACLM_REGISTER_COMMAND("experiment", "ablation",
                      "Handle wrench ablation in physics (full wrench, force only, torque about x only): the payload's "
                      "angular tracking error over time per mode; table, JSON, plot",
                      SetupAblation);

}  // namespace
