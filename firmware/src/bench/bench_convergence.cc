// `aclm bench convergence [--trials 60] [--duration S] [--seed N] --json FILE`: the paper's
// convergence study (FACTS.md, paper sec. "Scalability and Convergence Analysis") on the
// kinematic simulator — the gap terrain, each trial's waypoint sent across the gap (the
// scenario's goal) with random offsets of ±1 m in x-y and ±90° in yaw, the reference leaving
// for it at t = 0 at the scenario's speeds, trials of the scenario's duration (or --duration),
// ADMM × SQP settings 1×1, 2×1, 5×1, 1×2, 2×2. Per setting: the consensus residual over time
// (the stopping rule's value; distribution over the trials per 0.1 s bin), the per-solve
// compute time (critical path) of the first 0.5 s and after, and the fraction of solves
// within tolerance after 0.5 s under both residual metrics (docs/distributed-mpc.md,
// docs/benchmarks.md).
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/plan/plan_run.h"

namespace {

using namespace aclm::firmware;

struct Options {
  int trials = 60;
  double duration = 0.0;  // 0: the scenario's
  std::uint64_t seed = 1;
  std::string scenario = "two-robots-gap-box";
  std::string json;
  std::vector<std::string> config_dirs;
};

struct Setting {
  int admm, sqp;
};
constexpr Setting kSettings[] = {{1, 1}, {2, 1}, {5, 1}, {1, 2}, {2, 2}};
constexpr double kBin = 0.1;  // s

int BenchConvergence(const Options& o) {
  if (!RequireReleaseBuild("convergence")) return 2;
  BenchMeta meta;
  meta.clock = "sim (kinematic simulator; compute = critical-path thread CPU time)";
  meta.extra["scenario"] = o.scenario;
  meta.extra["trials"] = std::to_string(o.trials);
  BenchReport report(meta);
  try {
    const ConfigSearchPath search = ConfigSearchPath::ForThisProcess(o.config_dirs);
    const ResolvedScenario base = ResolveScenario(search, o.scenario);
    // The same goals for every setting.
    std::mt19937_64 rng(o.seed);
    std::uniform_real_distribution<double> uxy(-1.0, 1.0), uyaw(-0.5 * M_PI, 0.5 * M_PI);
    std::vector<std::array<double, 3>> goals(static_cast<std::size_t>(o.trials));
    for (auto& g : goals) g = {uxy(rng), uxy(rng), uyaw(rng)};
    if (base.scenario.waypoints.empty()) throw ConfigError("scenario '" + o.scenario + "' has no waypoint to send");
    const double duration = o.duration > 0.0 ? o.duration : base.scenario.duration;
    std::printf("%-6s %10s %12s %12s %14s %14s %16s\n", "ADMMxSQP", "trials", "tol (paper)", "tol (rss)",
                "first 0.5 s ms", "after ms", "track err m");
    for (const Setting& set : kSettings) {
      ResolvedScenario s = base;
      s.scenario.mpc.admm.max_iterations = set.admm;
      s.scenario.mpc.admm.sqp.max_iterations = set.sqp;
      PlannerScene scene = MakePlannerScene(s, aclm::planning::SolverKind::kDistributed);
      const int bins = static_cast<int>(std::ceil(duration / kBin - 1e-9));
      std::vector<std::vector<double>> curve(static_cast<std::size_t>(bins));
      std::vector<double> first, after, within, within_rss, goal_err;
      for (int trial = 0; trial < o.trials; ++trial) {
        const auto& g = goals[static_cast<std::size_t>(trial)];
        // From the start to the goal at the scenario's speeds, leaving at t = 0.
        aclm::planning::PayloadPose wps[2];
        wps[0].position = aclm::planning::Vec3(s.scenario.start_position[0], s.scenario.start_position[1],
                                               s.scenario.start_position[2]);
        wps[0].yaw = s.scenario.start_yaw;
        const WaypointConfig& across = s.scenario.waypoints.back();
        wps[1].position = aclm::planning::Vec3(across.position[0] + g[0], across.position[1] + g[1], across.position[2]);
        wps[1].yaw = across.yaw + g[2];
        aclm::planning::ReferenceParams rp;
        rp.linear_speed = s.scenario.speed;
        rp.angular_speed = s.scenario.yaw_rate;
        (void)scene.setup.reference.Set(wps, 2, 0.0, rp);
        const aclm::planning::PayloadPose& wp = wps[1];
        scene.goal = wp;
        scene.goal.position.z() =
            scene.terrain->Height(wp.position.x(), wp.position.y()) + scene.setup.team.payload.com_height;
        PlanRunOptions ro;
        ro.duration = duration;
        const PlanRunResult r = RunPlan(scene, ro);
        std::vector<double> bin_max(static_cast<std::size_t>(bins), 0.0);
        for (std::size_t k = 0; k < r.residual.size(); ++k) {
          const int b = std::min(bins - 1, static_cast<int>(r.solve_t[k] / kBin));
          bin_max[static_cast<std::size_t>(b)] = std::max(bin_max[static_cast<std::size_t>(b)], r.residual[k]);
          (r.solve_t[k] < 0.5 ? first : after).push_back(r.critical_path_ms[k]);
        }
        for (int b = 0; b < bins; ++b) curve[static_cast<std::size_t>(b)].push_back(bin_max[static_cast<std::size_t>(b)]);
        within.push_back(ResidualWithinTolerance(r, r.residual_paper, 0.5));
        within_rss.push_back(ResidualWithinTolerance(r, r.residual_rss, 0.5));
        goal_err.push_back(r.max_tracking_error);
      }
      const std::string tag = std::to_string(set.admm) + "x" + std::to_string(set.sqp);
      for (int b = 0; b < bins; ++b) {
        BenchResult br;
        br.name = "convergence_residual";
        br.unit = "1";
        br.stats = Summarize(curve[static_cast<std::size_t>(b)]);
        br.tags["setting"] = tag;
        br.tags["solver"] = "distributed";
        br.numbers["t"] = (b + 0.5) * kBin;  // bin centre; value = the largest residual in the bin, per trial
        report.Add(br);
      }
      BenchResult bf;
      bf.name = "convergence_compute_first_0.5s";
      bf.unit = "ms";
      bf.stats = Summarize(first);
      bf.tags["setting"] = tag;
      bf.tags["metric"] = "critical_path";
      const Summary w = Summarize(within);
      bf.numbers["residual_within_tol"] = w.mean;  // the paper's dt·Σ‖s‖
      bf.numbers["residual_within_tol_rss"] = Summarize(within_rss).mean;  // √(dt·Σ‖s‖²)
      report.Add(bf);
      BenchResult ba = bf;
      ba.name = "convergence_compute_after_0.5s";
      ba.stats = Summarize(after);
      report.Add(ba);
      std::printf("%-8s %8d %11.1f%% %11.1f%% %14.2f %14.2f %16.3f\n", tag.c_str(), o.trials, 100.0 * w.mean,
                  100.0 * Summarize(within_rss).mean, Summarize(first).median, Summarize(after).median,
                  Summarize(goal_err).median);
      std::fflush(stdout);
    }
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "aclm bench convergence: %s\n", e.what());
    return 1;
  }
  if (!o.json.empty()) {
    try {
      report.WriteJson(o.json);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "aclm bench convergence: %s\n", e.what());
      return 1;
    }
    std::printf("wrote %s\n", o.json.c_str());
  }
  return 0;
}

RunFn SetupBenchConvergence(CLI::App& cmd) {
  auto o = std::make_shared<Options>();
  cmd.add_option("--trials", o->trials, "random goals per setting")->check(CLI::Range(1, 1000))->capture_default_str();
  cmd.add_option("--duration", o->duration, "seconds per trial (default: the scenario's duration)")
      ->check(CLI::PositiveNumber);
  cmd.add_option("--seed", o->seed, "goal sampling seed")->capture_default_str();
  cmd.add_option("--scenario", o->scenario, "the terrain and team (default: the gap)")->capture_default_str();
  cmd.add_option("--json", o->json, "write the results (DESIGN.md benchmark format)");
  cmd.add_option("--config-dir", o->config_dirs, "extra configuration directory (searched first)");
  return [o] { return BenchConvergence(*o); };
}

ACLM_REGISTER_COMMAND("bench", "convergence",
                      "The convergence study: consensus residual over time for ADMM x SQP settings", SetupBenchConvergence);

}  // namespace
