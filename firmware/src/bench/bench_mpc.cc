// `aclm bench mpc --robots 2,3,4 --terrain flat,gap-slope [--solvers distributed,centralized]
// [--duration S] --json FILE`: the paper's scalability study on the kinematic simulator
// (docs/distributed-mpc.md, docs/benchmarks.md). Per (robots, terrain, solver): the solve's
// wall time (coordinator, median over the run) and critical-path time (the node-context
// refill, then payload + slowest robot + consensus per ADMM iteration, thread CPU time: what
// a team with one computer per robot would see; for the centralized solver its thread CPU
// time), both including the refill of the node contexts, the Riccati GFLOP/s and MFLOP of the
// robot subproblem and of the stacked team (the baseline's fairness check), the consensus
// residual under both metrics, and the speed-ups by critical path and by wall time next to
// the paper's, with the machine's core count.
#include <cstdio>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/plan/plan_run.h"

namespace {

using namespace aclm::firmware;
using aclm::planning::SolverKind;

struct Options {
  std::string robots = "2,3,4";
  std::string terrains = "flat,gap-slope";
  std::string solvers = "distributed,centralized";
  double duration = 6.0;
  std::string json;
  std::vector<std::string> config_dirs;
};

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

// The paper's medians (FACTS.md): distributed ms and speed-up over centralized.
struct PaperRow {
  int robots;
  const char* terrain;
  double distributed_ms;  // < 0: not given
  double speedup;
};
constexpr PaperRow kPaper[] = {{2, "flat", 6.73, 3.6},       {3, "flat", -1, 7.1},         {4, "flat", 11.63, 11.4},
                               {2, "gap-slope", 18.01, 1.7}, {3, "gap-slope", 16.39, 5.0}, {4, "gap-slope", 23.03, 7.3}};

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

const PaperRow* Paper(int robots, const std::string& terrain) {
  for (const PaperRow& p : kPaper)
    if (p.robots == robots && terrain == p.terrain) return &p;
  return nullptr;
}

int BenchMpc(const Options& o) {
  if (!RequireReleaseBuild("mpc")) return 2;
  std::vector<int> robots;
  for (const std::string& r : Split(o.robots)) {
    try {
      robots.push_back(std::stoi(r));
    } catch (const std::exception&) {
      std::fprintf(stderr, "aclm bench mpc: --robots: '%s' is not a team size\n", r.c_str());
      return 1;
    }
  }
  std::vector<SolverKind> solvers;
  for (const std::string& s : Split(o.solvers)) {
    if (s == "distributed") solvers.push_back(SolverKind::kDistributed);
    else if (s == "centralized") solvers.push_back(SolverKind::kCentralized);
    else {
      std::fprintf(stderr, "aclm bench mpc: --solvers: '%s' is not distributed or centralized\n", s.c_str());
      return 1;
    }
  }
  BenchMeta meta;
  meta.clock = "sim (kinematic simulator; solve times are thread CPU time / coordinator wall time)";
  meta.threads = 0;
  // The distributed solve gets one core per robot only where the machine has them: the
  // wall-time speed-up is the deployment number there, the critical path elsewhere. The
  // report's meta carries the same count (`cores`).
  const int cores = CoreCount();
  BenchReport report(meta);
  // (robots, terrain, solver) → critical-path and wall medians, for the speed-up table.
  std::map<std::string, double> crit_median, wall_median;
  try {
    const ConfigSearchPath search = ConfigSearchPath::ForThisProcess(o.config_dirs);
    for (const std::string& terrain : Split(o.terrains)) {
      for (int r : robots) {
        ResolvedScenario s = FindScenario(search, r, terrain);
        for (SolverKind solver : solvers) {
          if (!aclm::planning::PlannerSizeSupported(solver, r, 100)) {
            std::printf("skip: %s solver for %d robots is not compiled\n", aclm::planning::ToString(solver), r);
            continue;
          }
          const PlannerScene scene = MakePlannerScene(s, solver);
          PlanRunOptions ro;
          ro.duration = o.duration;
          std::printf("run: %s, %s solver, %.1f s ...\n", s.scenario.name.c_str(), aclm::planning::ToString(solver),
                      o.duration);
          std::fflush(stdout);
          const PlanRunResult res = RunPlan(scene, ro);
          const std::string key = std::to_string(r) + "/" + terrain + "/" + aclm::planning::ToString(solver);
          for (const char* metric : {"wall", "critical_path"}) {
            const bool wall = std::string(metric) == "wall";
            BenchResult b;
            b.name = "mpc_solve";
            b.unit = "ms";
            b.stats = Summarize(wall ? res.wall_ms : res.critical_path_ms);
            b.tags["robots"] = std::to_string(r);
            b.tags["terrain"] = terrain;
            b.tags["solver"] = aclm::planning::ToString(solver);
            b.tags["metric"] = metric;
            b.tags["scenario"] = s.scenario.name;
            b.numbers["nodes"] = scene.setup.nodes;
            b.numbers["mpc_hz"] = 1.0 / scene.mpc_period;
            b.numbers["goal_error_m"] = res.goal_position_error;
            b.numbers["subproblem_failures"] = res.failures;
            b.numbers["contexts_ms_median"] = Summarize(res.contexts_ms).median;
            b.numbers["cores"] = cores;
            if (solver == SolverKind::kDistributed) {
              b.numbers["residual_within_tol"] = ResidualWithinTolerance(res, 0.5);  // the stopping metric
              b.numbers["residual_within_tol_paper"] = ResidualWithinTolerance(res, res.residual_paper, 0.5);
              b.numbers["residual_within_tol_rss"] = ResidualWithinTolerance(res, res.residual_rss, 0.5);
            }
            (wall ? wall_median : crit_median)[key] = b.stats.median;
            report.Add(b);
          }
          BenchResult g;
          g.name = solver == SolverKind::kDistributed ? "riccati_robot" : "riccati_central";
          g.unit = "GFLOP/s";
          g.stats = Summarize(res.riccati_gflops);
          g.gflops = g.stats.median;
          g.tags["robots"] = std::to_string(r);
          g.tags["terrain"] = terrain;
          g.tags["solver"] = aclm::planning::ToString(solver);
          g.numbers["mflop_per_sweep"] = res.riccati_mflop;
          report.Add(g);
        }
      }
    }
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "aclm bench mpc: %s\n", e.what());
    return 1;
  }
  report.PrintTable();
  std::printf("\nspeed-up over the centralized solve (medians; both include the node-context refill). %d cores: the"
              " distributed wall time has one core per robot for teams of up to %d robots, beyond that the robot"
              " workers share cores and the critical path is what a team with one computer per robot sees\n",
              cores, cores);
  std::printf("%-10s %6s %12s %12s %12s %12s %10s %10s %15s %14s\n", "terrain", "robots", "distr. crit", "distr. wall",
              "central crit", "central wall", "crit x", "wall x", "paper distr. ms", "paper speed-up");
  for (const std::string& terrain : Split(o.terrains)) {
    for (int r : robots) {
      const std::string kd = std::to_string(r) + "/" + terrain + "/distributed";
      const std::string kc = std::to_string(r) + "/" + terrain + "/centralized";
      if (!crit_median.count(kd)) continue;
      const PaperRow* p = Paper(r, terrain);
      const double dc = crit_median[kd], dw = wall_median[kd];
      const double cc = crit_median.count(kc) ? crit_median[kc] : 0.0;
      const double cw = wall_median.count(kc) ? wall_median[kc] : 0.0;
      auto ms = [](double v) { return v > 0 ? Fixed(v, 2) : std::string("-"); };
      auto ratio = [](double num, double den) { return num > 0 && den > 0 ? Fixed(num / den, 2) + "x" : std::string("-"); };
      std::printf("%-10s %6d %12s %12s %12s %12s %10s %10s %15s %14s\n", terrain.c_str(), r, ms(dc).c_str(),
                  ms(dw).c_str(), ms(cc).c_str(), ms(cw).c_str(), ratio(cc, dc).c_str(), ratio(cw, dw).c_str(),
                  p && p->distributed_ms > 0 ? Fixed(p->distributed_ms, 2).c_str() : "-",
                  p ? (Fixed(p->speedup, 1) + "x").c_str() : "-");
    }
  }
  if (!o.json.empty()) {
    try {
      report.WriteJson(o.json);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "aclm bench mpc: %s\n", e.what());
      return 1;
    }
    std::printf("wrote %s\n", o.json.c_str());
  }
  return 0;
}

RunFn SetupBenchMpc(CLI::App& cmd) {
  auto o = std::make_shared<Options>();
  cmd.add_option("--robots", o->robots, "team sizes, comma-separated")->capture_default_str();
  cmd.add_option("--terrain", o->terrains, "terrains, comma-separated (flat, gap-slope)")->capture_default_str();
  cmd.add_option("--solvers", o->solvers, "distributed,centralized")->capture_default_str();
  cmd.add_option("--duration", o->duration, "simulated seconds per run")->check(CLI::PositiveNumber)->capture_default_str();
  cmd.add_option("--json", o->json, "write the results (DESIGN.md benchmark format)");
  cmd.add_option("--config-dir", o->config_dirs, "extra configuration directory (searched first)");
  return [o] { return BenchMpc(*o); };
}

ACLM_REGISTER_COMMAND("bench", "mpc", "The scalability study: MPC solve time vs team size, distributed vs centralized",
                      SetupBenchMpc);

}  // namespace
