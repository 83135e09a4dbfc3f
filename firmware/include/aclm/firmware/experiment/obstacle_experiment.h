#pragma once
// The result of one `aclm experiment obstacles` run (docs/results/obstacles.md): the terrain
// experiment's row (goal, tracking, faults; terrain_experiment.h) plus what the obstacle
// monitor and the MPC's CBF counters measured (obstacle_report.h), the table, the DESIGN.md
// JSON (field names in docs/benchmarks.md) and the per-period series. Non-RT: allocates.

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/runtime/obstacle_report.h"
#include "aclm/firmware/experiment/terrain_experiment.h"

namespace aclm::firmware {

// The paper's obstacle-course maxima (sec. "Obstacle Avoidance"), for the table and docs.
inline constexpr double kPaperObstacleTrackPosMax = 0.018;  // m
inline constexpr double kPaperObstacleTrackAngMax = 1.64;   // deg

// A window of a series: the one with the largest maximum of the finite samples, among the
// windows [t0, t0 + length) with t0 on a `step` grid from the first finite sample, and the
// median over all windows of their maxima (a "representative" window, as the paper's 10 s).
struct WindowStats {
  double t_start = 0.0;      // s, the worst window's start (NaN: no finite sample)
  double max = 0.0;          // its maximum (= the series' maximum)
  double mean = 0.0;         // its mean
  double median_max = 0.0;   // median over the windows of their maxima
  int windows = 0;
};
WindowStats WorstWindow(const std::vector<double>& t, const std::vector<double>& v, double length, double step,
                        double scale = 1.0);

struct ObstacleRun {
  TerrainRun run;  // goal, tracking, faults (EvaluateRun)
  bool monitored = false;
  int obstacles = 0;
  // Per body (robot 0 … R−1, then the payload): the smallest clearance over every obstacle,
  // which obstacle and when; contact steps and the first contact's time (NaN: none).
  std::vector<std::string> body;  // "robot 0", …, "payload"
  std::vector<double> clearance_m, clearance_t;
  std::vector<int> clearance_obstacle;
  std::vector<std::string> clearance_part;  // the body (MJCF) of the nearest geom
  std::vector<std::int64_t> contact_steps;
  std::vector<double> first_contact_t;
  double robot_clearance_m = 0.0, payload_clearance_m = 0.0;  // the smallest of the robots / payload's
  bool contact = false;
  std::int64_t cbf_solves = 0;
  double cbf_active_share = 0.0, cbf_robot_share = 0.0, cbf_payload_share = 0.0;
  double cbf_min_robot = 0.0, cbf_min_payload = 0.0, cbf_active_argument = 0.0;
  WindowStats window_pos, window_ang;  // 10-s windows of the payload tracking error (m, deg)
  bool success = false;    // the terrain success, no obstacle contact, positive clearance
  std::string failure;
  std::string clearance_csv;
  std::string plan_cbf_csv;
};

ObstacleRun EvaluateObstacleRun(TerrainRun run, const RunResult& r);

std::string ObstacleJson(const BenchMeta& meta, const std::vector<ObstacleRun>& runs);
void PrintObstacleTable(std::FILE* out, const std::vector<ObstacleRun>& runs);
// t, clearance_robots_m, clearance_payload_m (per control period). Throws on failure.
void WriteClearanceCsv(const std::string& path, const ObstacleReport& q);
// t, cbf_payload, cbf_robot0, … (per evaluated MPC solve: the smallest CBF argument over the
// solved horizon, m²/s; ObstacleReport::plan_cbf_*). Throws on failure.
void WritePlanCbfCsv(const std::string& path, const ObstacleReport& q);

}  // namespace aclm::firmware
