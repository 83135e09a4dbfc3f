#pragma once
// [safety] of a scenario file: the safety state machine's thresholds (safety.h, TeamSafety).
// One struct for the file's table and the state machine (docs/conventions.md: *Config is
// file-backed). Header-only, no dependencies, so that the state machine needs no TOML.

namespace aclm::firmware {

struct SafetyConfig {
  double max_tilt = 0.8;           // rad, |roll| or |pitch| beyond this is a fault
  double plan_stale_after = 0.1;   // s, a plan older than this holds the team
  int mpc_overrun_limit = 5;       // consecutive MPC overruns that hold the team
};

}  // namespace aclm::firmware
