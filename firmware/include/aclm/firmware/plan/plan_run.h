#pragma once
// One run of the team MPC against the kinematic simulator (planning/kinematic_sim.h): what
// `aclm plan`, `aclm bench mpc` and `aclm bench convergence` share. Per MPC period: measure
// the simulator's state, solve, apply the previous plan's first input during the solve's
// latency (modelled under --clock sim, measured under --clock wall), then hold the new first
// input until the next period. Deterministic under --clock sim for a seed.

#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "aclm/firmware/config/planner_setup.h"

namespace aclm::firmware {

struct PlanRunOptions {
  double duration = -1.0;          // s; < 0: the scenario's
  bool wall_clock = false;         // latency = measured wall time of each solve
  std::uint64_t seed = 0;          // 0: start exactly at the references
  double start_perturbation = 0.02;  // with a seed: uniform ±a m (x-y) and ±a rad (yaw) on every body
  bool progress = false;           // a line per simulated second on stdout
  std::FILE* log = nullptr;        // CSV, one row per simulation step (`aclm plan --log`)
  // Start at this reference's t = 0 pose instead of the planner's (a step in the goal: the
  // convergence study).
  const planning::WaypointReference* start_reference = nullptr;
};

struct PlanRunResult {
  int robots = 0;
  int solves = 0;
  int failures = 0;       // solves whose status was kSubproblemFailed
  int overruns = 0;       // solves whose latency exceeded the MPC period
  double goal_position_error = 0.0;  // m, payload CoM x-y-z at the end vs the goal
  double goal_yaw_error = 0.0;       // rad
  double max_tracking_error = 0.0;   // m, payload CoM vs its reference over the run (x-y-z)
  std::vector<double> solve_t;           // gait time of each solve, s
  // Per solve, each including the node-context refill before the solver (TeamPlanStats).
  std::vector<double> wall_ms;           // monotonic clock on the calling thread
  std::vector<double> critical_path_ms;  // thread CPU: refill (slowest robot's) + payload + slowest robot + consensus
  std::vector<double> contexts_ms;       // the refill alone, thread CPU
  std::vector<double> residual;          // per solve, the stopping metric's value
  std::vector<double> residual_paper;    // dt·Σ‖s_k‖ (the paper's formula)
  std::vector<double> residual_rss;      // √(dt·Σ‖s_k‖²) (the authors' released code)
  std::vector<int> admm_iterations;      // per solve
  double tolerance = 0.0;
  // Riccati throughput per solve (robot 0's last sweep for distributed, the stacked team's
  // for centralized), GFLOP/s.
  std::vector<double> riccati_gflops;
  double riccati_mflop = 0.0;  // counted model flops of the last solve's sweep, MFLOP
};

// The CSV header of `aclm plan --log` for a team of R robots (docs/distributed-mpc.md).
std::string PlanCsvHeader(int robots);

// Runs `scene` (the planner is created here, and destroyed at the end). Throws ConfigError
// when the planner cannot be built.
PlanRunResult RunPlan(const PlannerScene& scene, const PlanRunOptions& options);

// The scenario with `robots` robots on terrain `terrain` (its name contains "-<terrain>-"
// when several match); ConfigError naming both when there is none.
ResolvedScenario FindScenario(const ConfigSearchPath& search, int robots, const std::string& terrain);

// Fraction of solves after `skip_s` whose residual is below the tolerance: the stopping
// metric's (r.residual), or the given series (r.residual_paper, r.residual_rss).
double ResidualWithinTolerance(const PlanRunResult& r, double skip_s);
double ResidualWithinTolerance(const PlanRunResult& r, const std::vector<double>& residual, double skip_s);

}  // namespace aclm::firmware
