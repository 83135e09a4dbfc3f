#pragma once
// Tuning without recompiling (issue 16 item 5): the planner's cost weights and barrier
// parameters, the WBC's task weights and gains, and the gait, read from a scenario's
// [weights], [barrier], [wbc] and [gait] tables. Defaults are the compiled structs'
// (planning/params.h, control/wbc.h, control/hqp.h): this file holds no value of its own.
//
// One table of keys (TuningKeys()) is the single source of truth for the names, ranges,
// units and meanings: the loader, `aclm run --print-config` and the table in
// docs/configuration.md (`aclm run --print-config-keys`) are all generated from it.
// Start-up code: allocates and throws ConfigError.

#include <string>
#include <vector>

#include "aclm/control/wbc.h"
#include "aclm/planning/params.h"

namespace aclm::firmware {

// The structs the tuning tables fill; copied into the planner's TeamSetup and every
// robot's Wbc by planner_setup.cc and the team runtime. `constraints.friction_coeff` and
// `constraints.perceptive` come from the robot and terrain files (not tunable here), and
// `wbc.control_period` from the bus rate.
struct TuningConfig {
  planning::RobotWeights robot_weights;
  planning::PayloadWeights payload_weights;
  planning::ConstraintParams constraints;
  control::WbcSettings wbc;
};

struct ScenarioConfig;
class TomlTable;

enum class TuningKind { kNumber, kVector3, kInteger, kBool };

// One key: `table` is its dotted TOML table ("weights.robot", "barrier.friction", "wbc",
// "wbc.hqp", "gait"), `key` its name there. Exactly one of the slots is set, by `kind`.
struct TuningKey {
  const char* table;
  const char* key;
  TuningKind kind;
  double min;
  double max;
  const char* unit;
  const char* meaning;
  double* (*number)(ScenarioConfig&) = nullptr;  // kNumber (1 value), kVector3 (3 values)
  int* (*integer)(ScenarioConfig&) = nullptr;
  bool* (*flag)(ScenarioConfig&) = nullptr;
};

// Every tunable key, grouped by table, in the order they are printed.
const std::vector<TuningKey>& TuningKeys();

// Reads the keys of table `path` (and its sub-tables, each finished) from `t` into `s`, with
// the cross-checks of that table (fz_min < fz_max, …). The caller finishes `t` itself.
void ReadTuningTable(TomlTable& t, const std::string& path, ScenarioConfig* s);

// The keys of table `path` as TOML lines ("key = value\n"), from `s` (print-config).
std::string WriteTuningKeys(const std::string& path, const ScenarioConfig& s);

// Markdown rows "| `table.key` | unit | range | default | meaning |" of every key, with
// the compiled defaults (docs/configuration.md's generated table).
std::string TuningKeysMarkdown();

// Shortest text that reads back as the same double (std::to_chars), written as a TOML float
// ("500.0", "0.001", "1e-10").
std::string TomlNumber(double v);

}  // namespace aclm::firmware
