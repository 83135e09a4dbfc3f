// aclm plan --scenario NAME [--solver distributed|centralized] [--admm-iters K] [--sqp-iters J]
//           [--duration S] [--seed N] [--clock sim|wall] [--log FILE.csv] | --list-scenarios
// The team MPC against the kinematic simulator (docs/distributed-mpc.md): progress, a
// summary (goal error, residual statistics, timing) and the per-step CSV.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/plan/plan_run.h"

namespace {

using namespace aclm::firmware;

struct Options {
  std::string scenario = "two-robots-flat-box";
  std::string config_file;
  std::vector<std::string> config_dirs;
  std::string solver = "distributed";
  int admm_iters = -1;
  int sqp_iters = -1;
  double duration = -1.0;
  std::uint64_t seed = 0;
  std::string clock = "sim";
  std::string log;
  bool list = false;
};

int ListScenarios(const Options& o) {
  const ConfigSearchPath search = ConfigSearchPath::ForThisProcess(o.config_dirs);
  std::printf("%-34s %6s  %-12s %-16s %9s  %s\n", "scenario", "robots", "payload", "terrain", "duration", "goal (x, y, yaw)");
  for (const std::string& name : search.List("scenarios")) {
    try {
      const ResolvedScenario s = ResolveScenario(search, name);
      const ScenarioConfig& sc = s.scenario;
      const WaypointConfig goal = sc.waypoints.empty() ? WaypointConfig{sc.start_position, sc.start_yaw}
                                                       : sc.waypoints.back();
      std::printf("%-34s %6d  %-12s %-16s %7.1f s  (%.2f, %.2f, %.0f deg)  %s\n", name.c_str(), sc.robots,
                  sc.payload.empty() ? "-" : sc.payload.c_str(), sc.terrain.c_str(), sc.duration, goal.position[0],
                  goal.position[1], goal.yaw * 180.0 / 3.14159265358979323846, sc.description.c_str());
    } catch (const ConfigError& e) {
      std::printf("%-34s (invalid: %s)\n", name.c_str(), e.what());
    }
  }
  return 0;
}

int Plan(const Options& o) {
  if (o.list) return ListScenarios(o);
  const aclm::planning::SolverKind solver =
      o.solver == "centralized" ? aclm::planning::SolverKind::kCentralized : aclm::planning::SolverKind::kDistributed;
  try {
    const ConfigSearchPath search = ConfigSearchPath::ForThisProcess(o.config_dirs);
    ResolvedScenario s = o.config_file.empty() ? ResolveScenario(search, o.scenario) : ResolveScenarioFile(search, o.config_file);
    if (o.admm_iters > 0) s.scenario.mpc.admm.max_iterations = o.admm_iters;
    if (o.sqp_iters > 0) s.scenario.mpc.admm.sqp.max_iterations = o.sqp_iters;
    const PlannerScene scene = MakePlannerScene(s, solver);
    PlanRunOptions ro;
    ro.duration = o.duration;
    ro.seed = o.seed;
    ro.wall_clock = o.clock == "wall";
    ro.progress = true;
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> log(nullptr, &std::fclose);
    if (!o.log.empty()) {
      log.reset(std::fopen(o.log.c_str(), "w"));
      if (!log) {
        std::fprintf(stderr, "aclm plan: --log %s: cannot open for writing\n", o.log.c_str());
        return 1;
      }
      ro.log = log.get();
    }
    std::printf("aclm plan: %s, %d robots, %s solver, N = %d, dt = %.3f s, MPC %.0f Hz, %d ADMM x %d SQP, "
                "clock %s (latency %s)\n",
                s.scenario.name.c_str(), s.scenario.robots, aclm::planning::ToString(solver), scene.setup.nodes,
                scene.setup.dt, 1.0 / scene.mpc_period, scene.setup.admm.max_iterations,
                scene.setup.admm.sqp.max_iterations, o.clock.c_str(),
                ro.wall_clock ? "measured" : (std::to_string(scene.latency * 1e3) + " ms modelled").c_str());
    const PlanRunResult r = RunPlan(scene, ro);
    const Summary wall = Summarize(r.wall_ms), crit = Summarize(r.critical_path_ms), res = Summarize(r.residual);
    std::printf("summary: goal error %.3f m, %.2f deg; max payload tracking error %.3f m\n", r.goal_position_error,
                r.goal_yaw_error * 180.0 / 3.14159265358979323846, r.max_tracking_error);
    std::printf("  residual: median %.2e, p99 %.2e, max %.2e; within eps = %.0e in %.1f %% of solves after 0.5 s\n",
                res.median, res.p99, res.max, r.tolerance, 100.0 * ResidualWithinTolerance(r, 0.5));
    const Summary rss = Summarize(r.residual_rss);
    std::printf("  residual by metric, within eps after 0.5 s: paper dt*sum|s| %.1f %%, "
                "sqrt(dt*sum|s|^2) %.1f %% (median %.2e)\n",
                100.0 * ResidualWithinTolerance(r, r.residual_paper, 0.5),
                100.0 * ResidualWithinTolerance(r, r.residual_rss, 0.5), rss.median);
    std::printf("  solve (wall): median %.2f ms, p99 %.2f ms, max %.2f ms; critical path: median %.2f ms, p99 %.2f ms "
                "(both include the node-context refill: median %.2f ms)\n",
                wall.median, wall.p99, wall.max, crit.median, crit.p99, Summarize(r.contexts_ms).median);
    std::printf("  %d solves, %d subproblem failures, %d over the MPC period\n", r.solves, r.failures, r.overruns);
    if (!o.log.empty()) std::printf("  log: %s\n", o.log.c_str());
    return r.failures > 0 ? 3 : 0;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "aclm plan: %s\n", e.what());
    return 1;
  }
}

RunFn SetupPlan(CLI::App& cmd) {
  auto o = std::make_shared<Options>();
  cmd.add_option("--scenario", o->scenario, "scenario name (firmware/config/scenarios)")->capture_default_str();
  cmd.add_option("--config", o->config_file, "scenario file instead of --scenario");
  cmd.add_option("--config-dir", o->config_dirs, "extra configuration directory (searched first)");
  cmd.add_option("--solver", o->solver, "distributed (ADMM) | centralized (the baseline)")
      ->check(CLI::IsMember({"distributed", "centralized"}))
      ->capture_default_str();
  cmd.add_option("--admm-iters", o->admm_iters, "ADMM iterations per solve (default: the scenario's)")
      ->check(CLI::Range(1, 100));
  cmd.add_option("--sqp-iters", o->sqp_iters, "SQP iterations per subproblem (default: the scenario's)")
      ->check(CLI::Range(1, 100));
  cmd.add_option("--duration", o->duration, "simulated seconds (default: the scenario's)")
      ->check(CLI::PositiveNumber);
  cmd.add_option("--seed", o->seed, "perturb the start states (0: exactly at the references)")->capture_default_str();
  cmd.add_option("--clock", o->clock, "sim (modelled latency, deterministic) | wall (measured latency)")
      ->check(CLI::IsMember({"sim", "wall"}))
      ->capture_default_str();
  cmd.add_option("--log", o->log, "CSV, one row per simulation step");
  cmd.add_flag("--list-scenarios", o->list, "print the scenarios and exit");
  return [o] { return Plan(*o); };
}

ACLM_REGISTER_COMMAND("", "plan", "Run the team MPC on the kinematic simulator (no physics engine)", SetupPlan);

}  // namespace
