// aclm experiment obstacles: one run's evaluation, table and JSON (obstacle_experiment.h).
#include "aclm/firmware/experiment/obstacle_experiment.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace aclm::firmware {
namespace {
const double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
double Share(std::int64_t part, std::int64_t whole) {
  return whole > 0 ? static_cast<double>(part) / static_cast<double>(whole) : kNaN;
}
double FiniteOrNaN(double x) { return std::isfinite(x) ? x : kNaN; }
}  // namespace

WindowStats WorstWindow(const std::vector<double>& t, const std::vector<double>& v, double length, double step,
                        double scale) {
  WindowStats w;
  w.t_start = w.max = w.mean = w.median_max = kNaN;
  const std::size_t n = std::min(t.size(), v.size());
  std::size_t first = 0;
  while (first < n && !std::isfinite(v[first])) ++first;
  if (first == n) return w;
  const double t_end = t[n - 1];
  std::vector<double> maxima;
  std::size_t begin = first;
  // Starts on the step grid, then one window ending at the series' end (so the last samples,
  // often a run's worst, are in a full-length window).
  std::vector<double> starts;
  for (double t0 = t[first]; t0 + length <= t_end + 1e-9; t0 += step) starts.push_back(t0);
  starts.push_back(std::max(t[first], t_end - length));
  for (const double t0 : starts) {
    begin = first;
    while (begin < n && t[begin] < t0) ++begin;
    double mx = -std::numeric_limits<double>::infinity(), sum = 0.0;
    int count = 0;
    for (std::size_t k = begin; k < n && t[k] <= t0 + length; ++k) {
      if (!std::isfinite(v[k])) continue;
      mx = std::max(mx, v[k] * scale);
      sum += v[k] * scale;
      ++count;
    }
    if (count == 0) continue;
    maxima.push_back(mx);
    if (!(mx <= w.max)) {  // NaN-safe: the first window always enters
      w.max = mx;
      w.t_start = t0;
      w.mean = sum / count;
    }
  }
  w.windows = static_cast<int>(maxima.size());
  if (!maxima.empty()) {
    std::sort(maxima.begin(), maxima.end());
    w.median_max = maxima[maxima.size() / 2];
  }
  return w;
}

ObstacleRun EvaluateObstacleRun(TerrainRun run, const RunResult& r) {
  ObstacleRun o;
  const ObstacleReport& q = r.obstacles;
  o.monitored = q.monitored;
  o.obstacles = static_cast<int>(q.obstacles.size());
  o.robot_clearance_m = o.payload_clearance_m = std::numeric_limits<double>::infinity();
  for (std::size_t b = 0; b < q.clearance.size(); ++b) {
    const bool payload = static_cast<int>(b) >= q.robots;
    o.body.push_back(payload ? std::string("payload") : "robot " + std::to_string(b));
    double best = std::numeric_limits<double>::infinity(), when = kNaN;
    int which = -1;
    std::string part;
    for (std::size_t k = 0; k < q.clearance[b].size(); ++k) {
      if (q.clearance[b][k] < best) {
        best = q.clearance[b][k];
        when = q.clearance_t[b][k];
        which = static_cast<int>(k);
        part = b < q.clearance_geom.size() && k < q.clearance_geom[b].size() ? q.clearance_geom[b][k] : "";
      }
    }
    o.clearance_m.push_back(best);
    o.clearance_t.push_back(when);
    o.clearance_obstacle.push_back(which);
    o.clearance_part.push_back(part);
    o.contact_steps.push_back(q.contact_steps[b]);
    o.first_contact_t.push_back(q.first_contact_t[b]);
    o.contact = o.contact || q.contact_steps[b] > 0;
    double& slot = payload ? o.payload_clearance_m : o.robot_clearance_m;
    slot = std::min(slot, best);
  }
  if (!q.payload) o.payload_clearance_m = kNaN;
  o.cbf_solves = q.cbf_solves;
  o.cbf_active_share = Share(q.cbf_active, q.cbf_solves);
  o.cbf_robot_share = Share(q.cbf_active_robot, q.cbf_solves);
  o.cbf_payload_share = Share(q.cbf_active_payload, q.cbf_solves);
  o.cbf_min_robot = FiniteOrNaN(q.cbf_min_robot);
  o.cbf_min_payload = FiniteOrNaN(q.cbf_min_payload);
  o.cbf_active_argument = q.cbf_active_argument;
  o.window_pos = WorstWindow(r.series.t, r.series.track_pos, 10.0, 0.5);
  o.window_ang = WorstWindow(r.series.t, r.series.track_ang, 10.0, 0.5, kRadToDeg);

  std::string why = run.failure;
  auto add = [&why](const std::string& w) { why += (why.empty() ? "" : "; ") + w; };
  if (!o.monitored || o.obstacles == 0) add("no obstacles monitored");
  for (std::size_t b = 0; b < o.body.size(); ++b) {
    if (o.contact_steps[b] > 0) {
      char line[96];
      std::snprintf(line, sizeof(line), "%s touched an obstacle at %.2f s", o.body[b].c_str(), o.first_contact_t[b]);
      add(line);
    }
  }
  const double clearance = std::min(o.robot_clearance_m, std::isfinite(o.payload_clearance_m) ? o.payload_clearance_m
                                                                                              : o.robot_clearance_m);
  if (!(clearance > 0.0)) add("clearance not positive");
  o.success = why.empty();
  o.failure = why;
  o.run = std::move(run);
  return o;
}

std::string ObstacleJson(const BenchMeta& meta, const std::vector<ObstacleRun>& runs) {
  BenchReport report(meta);
  for (const ObstacleRun& o : runs) {
    BenchResult b = ToBenchResult(o.run);
    b.name = "obstacles.payload_track_pos";
    b.tags["metric"] = "obstacle_course";
    b.numbers["robot_clearance_min_m"] = o.robot_clearance_m;
    b.numbers["payload_clearance_min_m"] = o.payload_clearance_m;
    b.numbers["cbf_solves"] = static_cast<double>(o.cbf_solves);
    b.numbers["cbf_active_share"] = o.cbf_active_share;
    b.numbers["cbf_robot_active_share"] = o.cbf_robot_share;
    b.numbers["cbf_payload_active_share"] = o.cbf_payload_share;
    b.numbers["cbf_min_robot_argument"] = o.cbf_min_robot;
    b.numbers["cbf_min_payload_argument"] = o.cbf_min_payload;
    b.numbers["cbf_active_argument"] = o.cbf_active_argument;
    b.numbers["window_s"] = 10.0;
    b.numbers["window_track_pos_max_m"] = o.window_pos.max;
    b.numbers["window_track_pos_t_start_s"] = o.window_pos.t_start;
    b.numbers["window_track_pos_mean_m"] = o.window_pos.mean;
    b.numbers["window_track_pos_median_max_m"] = o.window_pos.median_max;
    b.numbers["window_track_ang_max_deg"] = o.window_ang.max;
    b.numbers["window_track_ang_t_start_s"] = o.window_ang.t_start;
    b.numbers["window_track_ang_mean_deg"] = o.window_ang.mean;
    b.numbers["window_track_ang_median_max_deg"] = o.window_ang.median_max;
    b.numbers["paper_track_pos_max_m"] = kPaperObstacleTrackPosMax;
    b.numbers["paper_track_ang_max_deg"] = kPaperObstacleTrackAngMax;
    report.Add(std::move(b));
  }
  nlohmann::ordered_json doc = nlohmann::ordered_json::parse(report.ToJson());
  nlohmann::ordered_json& rows = doc["results"];
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const ObstacleRun& o = runs[k];
    nlohmann::ordered_json& j = rows[k];
    j["success"] = o.success;
    j["failure"] = o.failure;
    j["terrain_success"] = o.run.success;
    j["obstacle_contact"] = o.contact;
    j["faults"] = o.run.faults;
    nlohmann::ordered_json bodies = nlohmann::ordered_json::array();
    for (std::size_t b = 0; b < o.body.size(); ++b) {
      nlohmann::ordered_json e;
      e["body"] = o.body[b];
      e["clearance_min_m"] = o.clearance_m[b];
      e["clearance_min_t_s"] = o.clearance_t[b];
      e["nearest_obstacle"] = o.clearance_obstacle[b];
      e["nearest_part"] = o.clearance_part[b];
      e["contact_steps"] = o.contact_steps[b];
      if (std::isfinite(o.first_contact_t[b])) {
        e["first_contact_t_s"] = o.first_contact_t[b];
      } else {
        e["first_contact_t_s"] = nullptr;
      }
      bodies.push_back(e);
    }
    j["bodies"] = bodies;
    j["csv"] = o.run.csv;
    j["series_csv"] = o.run.series_csv;
    j["clearance_csv"] = o.clearance_csv;
    j["plan_cbf_csv"] = o.plan_cbf_csv;
    j["render"] = o.run.render;
  }
  return doc.dump(2);
}

void PrintObstacleTable(std::FILE* out, const std::vector<ObstacleRun>& runs) {
  std::fprintf(out, "%-32s %4s %-6s %9s %9s %7s %13s %15s %15s %15s %s\n", "scenario", "seed", "result", "clear rob",
               "clear pay", "contact", "CBF active", "goal", "track max", "worst 10 s", "why");
  std::fprintf(out, "%-32s %4s %-6s %9s %9s %7s %13s %15s %15s %15s\n", "", "", "", "m", "m", "", "any/rob/pay %",
               "m / deg", "m / deg", "mean m / deg");
  for (const ObstacleRun& o : runs) {
    const TerrainRun& r = o.run;
    char cbf[48], goal[32], tmax[32], win[32];
    std::snprintf(cbf, sizeof(cbf), "%.0f/%.0f/%.0f", 100 * o.cbf_active_share, 100 * o.cbf_robot_share,
                  100 * o.cbf_payload_share);
    std::snprintf(goal, sizeof(goal), "%.3f / %.2f", r.goal_err_m, r.goal_err_deg);
    std::snprintf(tmax, sizeof(tmax), "%.3f / %.2f", r.track_pos_max_m, r.track_ang_max_deg);
    std::snprintf(win, sizeof(win), "%.3f / %.2f", o.window_pos.mean, o.window_ang.mean);
    std::fprintf(out, "%-32s %4llu %-6s %9.3f %9.3f %7s %13s %15s %15s %15s %s\n", r.scenario.c_str(),
                 static_cast<unsigned long long>(r.seed), o.success ? "ok" : "FAIL", o.robot_clearance_m,
                 o.payload_clearance_m, o.contact ? "YES" : "no", cbf, goal, tmax, win, o.failure.c_str());
  }
  for (const ObstacleRun& o : runs) {
    std::fprintf(out, "  seed %llu:", static_cast<unsigned long long>(o.run.seed));
    for (std::size_t b = 0; b < o.body.size(); ++b) {
      std::fprintf(out, " %s %.3f m (obstacle %d, %s, %.1f s);", o.body[b].c_str(), o.clearance_m[b],
                   o.clearance_obstacle[b], o.clearance_part[b].c_str(), o.clearance_t[b]);
    }
    std::fprintf(out, " payload vs plan without the estimator's drift: max %.4f m\n", o.run.track_pos_est_frame_max_m);
  }
}

void WriteClearanceCsv(const std::string& path, const ObstacleReport& q) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot open '" + path + "' for writing");
  std::fprintf(f, "t,clearance_robots_m,clearance_payload_m\n");
  for (std::size_t k = 0; k < q.t.size(); ++k) {
    std::fprintf(f, "%.4f,%.5f,%.5f\n", q.t[k], q.robots_min[k], q.payload_min[k]);
  }
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) throw std::runtime_error("failed writing '" + path + "'");
}

void WritePlanCbfCsv(const std::string& path, const ObstacleReport& q) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot open '" + path + "' for writing");
  std::fprintf(f, "t,cbf_payload");
  for (std::size_t i = 0; i < q.plan_cbf_robot.size(); ++i) std::fprintf(f, ",cbf_robot%zu", i);
  std::fprintf(f, "\n");
  for (std::size_t k = 0; k < q.plan_cbf_t.size(); ++k) {
    std::fprintf(f, "%.3f,%.5f", q.plan_cbf_t[k], q.plan_cbf_payload[k]);
    for (const std::vector<double>& r : q.plan_cbf_robot) std::fprintf(f, ",%.5f", r[k]);
    std::fprintf(f, "\n");
  }
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) throw std::runtime_error("failed writing '" + path + "'");
}

}  // namespace aclm::firmware
