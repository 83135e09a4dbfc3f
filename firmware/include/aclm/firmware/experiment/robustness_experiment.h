#pragma once
// `aclm experiment robustness` (issue 12 part 2, the paper's "robustness analysis"): the
// payload's tracking error under deliberate errors of the payload model, one cell per
// (true mass, kind of error, error level) with `trials` runs (seeds 1..trials) each. A
// cell's box statistics pool the per-control-period samples of every trial of the cell
// (the paper's box plots: median, IQR, whiskers). Field names in docs/benchmarks.md,
// results in docs/results/robustness.md. Non-RT: allocates freely.

#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "aclm/firmware/core/bench_report.h"

namespace aclm::firmware {

// Tukey's box of a sample set (what matplotlib's boxplot draws): quartiles by linear
// interpolation between order statistics (numpy's default), whiskers at the most extreme
// samples within 1.5 IQR of the box, and the count of samples beyond them. Non-finite samples
// are skipped; all zero (n = 0) when none is left.
struct BoxStats {
  std::int64_t n = 0;
  double min = 0, q1 = 0, median = 0, q3 = 0, max = 0, mean = 0;
  double whisker_lo = 0, whisker_hi = 0;
  double p90 = 0, p99 = 0, p999 = 0;  // nearest rank, as bench_report.h's Summarize
  std::int64_t outliers = 0;
};
BoxStats CalcBoxStats(const std::vector<double>& samples, double scale = 1.0);

// Which part of the payload model is wrong in a cell.
enum class ModelErrorKind { kMass, kInertia };
const char* ToString(ModelErrorKind k);  // "mass" | "inertia"
// false for anything else.
bool ParseModelErrorKind(const std::string& text, ModelErrorKind* kind);

struct RobustnessCell {
  std::string scenario;
  double mass_kg = 0;          // the true payload mass (the simulator's)
  ModelErrorKind kind = ModelErrorKind::kMass;
  double error = 0;            // relative: modelled = true × (1 + error)
  int trials = 0;
  int successes = 0;           // terrain_experiment.h's success (goal reached, no fault)
  std::vector<std::uint64_t> seeds;
  std::vector<std::string> failures;  // "seed 2: <why>" per failed trial
  BoxStats track_pos;          // m, payload position vs its plan, every period of every trial
  BoxStats track_ang;          // deg, payload rotation angle vs its plan
  double goal_err_max_m = 0;   // the worst trial's final goal error (NaN if a trial has none)
  double track_pos_max_m = 0, track_ang_max_deg = 0;  // over the trials
  // --identify-payload: the planner identified the payload online (docs/estimation.md); the
  // worst trial's relative error |m̂ − m| / m of the mass estimate 5 s after its first sample
  // (NaN without identification, or if a trial ended before).
  bool identify_payload = false;
  double id_mass_err_max = std::numeric_limits<double>::quiet_NaN();
};

// The smallest error level of (mass, kind) whose cell is not a full success (successes <
// trials); NaN if every level of it succeeded. `cells` in any order.
double FirstFailureError(const std::vector<RobustnessCell>& cells, double mass_kg, ModelErrorKind kind);

// The DESIGN.md JSON: two rows per cell ("robustness.payload_track_pos", m, and
// "robustness.payload_track_ang", deg) with the box statistics and the cell's fields, and one
// row per (mass, kind) "robustness.first_failure" (unit "relative error", median = max = the
// first failing level, null if none).
std::string RobustnessJson(const BenchMeta& meta, const std::vector<RobustnessCell>& cells);
// The cells back from RobustnessJson's text (--jobs: the parent reads its children's files).
// Throws (nlohmann::json's exceptions) on malformed JSON or a missing field.
std::vector<RobustnessCell> RobustnessCellsFromJson(const std::string& text);

// One row per cell, then the first failing level per (mass, kind).
void PrintRobustnessTable(std::FILE* out, const std::vector<RobustnessCell>& cells);

}  // namespace aclm::firmware
