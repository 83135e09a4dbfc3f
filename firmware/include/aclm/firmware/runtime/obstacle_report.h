#pragma once
// What a sim run measured about its obstacles (RunOptions::monitor_obstacles): clearance and
// contacts from MuJoCo's geometry (sim_hal/obstacle_monitor.h) and the CBF activity of the
// MPC's solves (mpc_loop.h, kCbfActiveArgument). Filled by the main thread after the join;
// read by `aclm experiment obstacles` (docs/results/obstacles.md). Non-RT: plain vectors.

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace aclm::firmware {

struct ObstacleReport {
  bool monitored = false;  // false: the run had no monitor (the fields below are empty)
  int robots = 0;
  bool payload = false;
  std::vector<std::array<double, 3>> obstacles;  // x, y, radius (the simulated cylinders)
  // [body][obstacle]: body 0 … robots−1, then the payload. Smallest clearance (m) and when.
  std::vector<std::vector<double>> clearance, clearance_t;
  std::vector<std::vector<std::string>> clearance_geom;  // the geom's body name ("rh_thigh", …)
  std::vector<std::int64_t> contact_steps;  // [body] physics steps with an obstacle contact
  std::vector<double> first_contact_t;      // [body] s, NaN without contact
  std::int64_t physics_steps = 0;
  // Per control period: run time, smallest clearance of any robot / of the payload (m).
  std::vector<double> t, robots_min, payload_min;
  // MPC solves evaluated for CBF activity, and those active (any row, a robot's, the payload's).
  std::int64_t cbf_solves = 0, cbf_active = 0, cbf_active_robot = 0, cbf_active_payload = 0;
  double cbf_min_robot = std::numeric_limits<double>::infinity();
  double cbf_min_payload = std::numeric_limits<double>::infinity();
  double cbf_active_argument = 0.0;  // the threshold used (m²/s)
  // Per evaluated solve: its time (s), and the smallest CBF argument (m²/s) over the solved
  // horizon of the payload's rows and of each robot's ([robot][solve]).
  std::vector<double> plan_cbf_t, plan_cbf_payload;
  std::vector<std::vector<double>> plan_cbf_robot;
};

}  // namespace aclm::firmware
