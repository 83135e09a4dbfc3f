// The robustness experiment's statistics, JSON and table (robustness_experiment.h).
#include "aclm/firmware/experiment/robustness_experiment.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>

namespace aclm::firmware {

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

// Linear interpolation between the order statistics of sorted `v` at q in [0, 1].
double Interpolated(const std::vector<double>& v, double q) {
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// Nearest rank (bench_report.h's convention) on sorted `v`.
double NearestRank(const std::vector<double>& v, double q) {
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::min(std::max<std::size_t>(rank, 1), v.size()) - 1];
}

const char* RowName(bool ang) { return ang ? "robustness.payload_track_ang" : "robustness.payload_track_pos"; }

}  // namespace

BoxStats CalcBoxStats(const std::vector<double>& samples, double scale) {
  std::vector<double> v;
  v.reserve(samples.size());
  for (double x : samples) {
    if (std::isfinite(x)) v.push_back(x * scale);
  }
  BoxStats b;
  if (v.empty()) return b;
  std::sort(v.begin(), v.end());
  b.n = static_cast<std::int64_t>(v.size());
  b.min = v.front();
  b.max = v.back();
  double sum = 0.0;
  for (double x : v) sum += x;
  b.mean = sum / static_cast<double>(v.size());
  b.q1 = Interpolated(v, 0.25);
  b.median = Interpolated(v, 0.5);
  b.q3 = Interpolated(v, 0.75);
  const double iqr = b.q3 - b.q1;
  const double lo_fence = b.q1 - 1.5 * iqr, hi_fence = b.q3 + 1.5 * iqr;
  // The whiskers end at the most extreme samples inside the fences (never inside the box).
  b.whisker_lo = *std::lower_bound(v.begin(), v.end(), lo_fence);
  b.whisker_hi = *(std::upper_bound(v.begin(), v.end(), hi_fence) - 1);
  b.whisker_lo = std::min(b.whisker_lo, b.q1);
  b.whisker_hi = std::max(b.whisker_hi, b.q3);
  for (double x : v) b.outliers += (x < lo_fence || x > hi_fence) ? 1 : 0;
  b.p90 = NearestRank(v, 0.90);
  b.p99 = NearestRank(v, 0.99);
  b.p999 = NearestRank(v, 0.999);
  return b;
}

const char* ToString(ModelErrorKind k) { return k == ModelErrorKind::kMass ? "mass" : "inertia"; }

bool ParseModelErrorKind(const std::string& text, ModelErrorKind* kind) {
  if (text == "mass") {
    *kind = ModelErrorKind::kMass;
  } else if (text == "inertia") {
    *kind = ModelErrorKind::kInertia;
  } else {
    return false;
  }
  return true;
}

double FirstFailureError(const std::vector<RobustnessCell>& cells, double mass_kg, ModelErrorKind kind) {
  double first = kNaN;
  for (const RobustnessCell& c : cells) {
    if (c.mass_kg != mass_kg || c.kind != kind || c.successes >= c.trials) continue;
    if (std::isnan(first) || c.error < first) first = c.error;
  }
  return first;
}

namespace {
// The (mass, kind) pairs of `cells`, in their order of appearance.
std::vector<std::pair<double, ModelErrorKind>> MassKindGroups(const std::vector<RobustnessCell>& cells) {
  std::vector<std::pair<double, ModelErrorKind>> groups;
  for (const RobustnessCell& c : cells) {
    const std::pair<double, ModelErrorKind> g{c.mass_kg, c.kind};
    if (std::find(groups.begin(), groups.end(), g) == groups.end()) groups.push_back(g);
  }
  return groups;
}
}  // namespace

std::string RobustnessJson(const BenchMeta& meta, const std::vector<RobustnessCell>& cells) {
  BenchReport report(meta);
  for (const RobustnessCell& c : cells) {
    for (const bool ang : {false, true}) {
      const BoxStats& s = ang ? c.track_ang : c.track_pos;
      BenchResult b;
      b.name = RowName(ang);
      b.unit = ang ? "deg" : "m";
      b.stats.n = s.n;
      b.stats.median = s.median;
      b.stats.p90 = s.p90;
      b.stats.p99 = s.p99;
      b.stats.p999 = s.p999;
      b.stats.max = s.max;
      b.stats.mean = s.mean;
      b.stats.min = s.min;
      b.tags["scenario"] = c.scenario;
      b.tags["robots"] = "2";
      b.tags["solver"] = "distributed";
      b.tags["metric"] = "payload_tracking";
      b.tags["error_kind"] = ToString(c.kind);
      b.numbers["mass_kg"] = c.mass_kg;
      b.numbers["error"] = c.error;
      b.numbers["trials"] = c.trials;
      b.numbers["successes"] = c.successes;
      b.numbers["success_rate"] = c.trials > 0 ? static_cast<double>(c.successes) / c.trials : kNaN;
      b.numbers["min"] = s.min;
      b.numbers["q1"] = s.q1;
      b.numbers["q3"] = s.q3;
      b.numbers["mean"] = s.mean;
      b.numbers["whisker_lo"] = s.whisker_lo;
      b.numbers["whisker_hi"] = s.whisker_hi;
      b.numbers["outliers"] = static_cast<double>(s.outliers);
      b.numbers["goal_err_max_m"] = c.goal_err_max_m;
      b.numbers["track_pos_max_m"] = c.track_pos_max_m;
      b.numbers["track_ang_max_deg"] = c.track_ang_max_deg;
      b.tags["identify_payload"] = c.identify_payload ? "on" : "off";
      b.numbers["id_mass_err_max"] = c.id_mass_err_max;
      report.Add(std::move(b));
    }
  }
  // One first-failure row per (mass, kind), in the cells' order of appearance.
  const std::vector<std::pair<double, ModelErrorKind>> groups = MassKindGroups(cells);
  for (const auto& [mass, kind] : groups) {
    const double first = FirstFailureError(cells, mass, kind);
    BenchResult b;
    b.name = "robustness.first_failure";
    b.unit = "relative error";
    b.stats.n = 1;
    b.stats.median = b.stats.p90 = b.stats.p99 = b.stats.p999 = b.stats.max = b.stats.min = b.stats.mean = first;
    b.tags["error_kind"] = ToString(kind);
    b.tags["metric"] = "first_failure";
    b.numbers["mass_kg"] = mass;
    report.Add(std::move(b));
  }
  nlohmann::ordered_json doc = nlohmann::ordered_json::parse(report.ToJson());
  nlohmann::ordered_json& rows = doc["results"];
  std::size_t k = 0;
  for (const RobustnessCell& c : cells) {
    for (int r = 0; r < 2; ++r, ++k) {
      rows[k]["seeds"] = c.seeds;
      rows[k]["failures"] = c.failures;
    }
  }
  return doc.dump(2);
}

std::vector<RobustnessCell> RobustnessCellsFromJson(const std::string& text) {
  const nlohmann::json doc = nlohmann::json::parse(text);  // throws on malformed input
  auto num = [](const nlohmann::json& j, const char* k) {
    const nlohmann::json& v = j.at(k);
    return v.is_null() ? kNaN : v.get<double>();
  };
  auto box = [&](const nlohmann::json& j) {
    BoxStats s;
    s.n = j.at("n").get<std::int64_t>();
    s.median = num(j, "median");
    s.p90 = num(j, "p90");
    s.p99 = num(j, "p99");
    s.p999 = num(j, "p999");
    s.max = num(j, "max");
    s.min = num(j, "min");
    s.q1 = num(j, "q1");
    s.q3 = num(j, "q3");
    s.mean = num(j, "mean");
    s.whisker_lo = num(j, "whisker_lo");
    s.whisker_hi = num(j, "whisker_hi");
    s.outliers = static_cast<std::int64_t>(num(j, "outliers"));
    return s;
  };
  std::vector<RobustnessCell> cells;
  const nlohmann::json& rows = doc.at("results");
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const nlohmann::json& j = rows[k];
    if (j.at("name").get<std::string>() != RowName(false)) continue;
    if (k + 1 >= rows.size() || rows[k + 1].at("name").get<std::string>() != RowName(true)) {
      throw std::runtime_error("robustness JSON: a position row without its angle row");
    }
    RobustnessCell c;
    c.scenario = j.at("scenario").get<std::string>();
    c.mass_kg = num(j, "mass_kg");
    if (!ParseModelErrorKind(j.at("error_kind").get<std::string>(), &c.kind)) {
      throw std::runtime_error("robustness JSON: unknown error_kind");
    }
    c.error = num(j, "error");
    c.trials = static_cast<int>(num(j, "trials"));
    c.successes = static_cast<int>(num(j, "successes"));
    c.seeds = j.at("seeds").get<std::vector<std::uint64_t>>();
    c.failures = j.at("failures").get<std::vector<std::string>>();
    c.goal_err_max_m = num(j, "goal_err_max_m");
    c.track_pos_max_m = num(j, "track_pos_max_m");
    c.track_ang_max_deg = num(j, "track_ang_max_deg");
    // Files written before payload identification existed have neither field.
    c.identify_payload = j.contains("identify_payload") && j.at("identify_payload").get<std::string>() == "on";
    c.id_mass_err_max = j.contains("id_mass_err_max") ? num(j, "id_mass_err_max") : kNaN;
    c.track_pos = box(j);
    c.track_ang = box(rows[k + 1]);
    cells.push_back(std::move(c));
  }
  return cells;
}

void PrintRobustnessTable(std::FILE* out, const std::vector<RobustnessCell>& cells) {
  std::fprintf(out, "%8s %-8s %6s %7s  %-33s  %-33s %s\n", "mass kg", "error of", "error", "success",
               "position m: median [q1, q3] whisk", "angle deg: median [q1, q3] whisk", "failures");
  for (const RobustnessCell& c : cells) {
    char pos[64], ang[64];
    std::snprintf(pos, sizeof(pos), "%.4f [%.4f, %.4f] %.4f", c.track_pos.median, c.track_pos.q1, c.track_pos.q3,
                  c.track_pos.whisker_hi);
    std::snprintf(ang, sizeof(ang), "%.3f [%.3f, %.3f] %.3f", c.track_ang.median, c.track_ang.q1, c.track_ang.q3,
                  c.track_ang.whisker_hi);
    std::string why;
    if (c.identify_payload) {
      char id[64];
      std::snprintf(id, sizeof(id), "identified mass err %.1f %% (5 s)", 100.0 * c.id_mass_err_max);
      why = id;
    }
    for (const std::string& f : c.failures) why += (why.empty() ? "" : "; ") + f;
    std::fprintf(out, "%8.2f %-8s %6.2f %3d/%-3d  %-33s  %-33s %s\n", c.mass_kg, ToString(c.kind), c.error,
                 c.successes, c.trials, pos, ang, why.c_str());
  }
  const std::vector<std::pair<double, ModelErrorKind>> groups = MassKindGroups(cells);
  for (const auto& [mass, kind] : groups) {
    const double first = FirstFailureError(cells, mass, kind);
    if (std::isnan(first)) {
      std::fprintf(out, "mass %.2f kg, %s error: no failure at the levels run\n", mass, ToString(kind));
    } else {
      std::fprintf(out, "mass %.2f kg, %s error: first failure at %+.2f\n", mass, ToString(kind), first);
    }
  }
}

}  // namespace aclm::firmware
