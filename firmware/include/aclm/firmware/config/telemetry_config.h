#pragma once
// [telemetry] and [commands] of a scenario file: the LCM link and the authenticated
// commands' key. One struct per table, used as they are by the scenario parser and by the
// telemetry service (telemetry.h, TelemetryServiceOptions) — docs/conventions.md: *Config is
// file-backed. Header-only, no dependencies, so that the service needs no TOML.

#include <string>

namespace aclm::firmware {

// [telemetry] — LCM telemetry and commands. `aclm run --lcm-url` overrides the URL.
struct TelemetryConfig {
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  double rate_hz = 100;  // publish rate of the telemetry thread
};

// [commands] — authenticated operator commands (command_auth.h, docs/reliability.md). The
// paths are used as written (absolute, or relative to the working directory).
struct CommandConfig {
  std::string key_file;       // the team's key (64 hex digits, mode 0600); "" = none
  std::string sequence_file;  // the controller's per-sender seqs; "" → key_file + ".seq"
  double window_s = 5.0;      // |utime − the controller's clock| allowed for a signed command
};

}  // namespace aclm::firmware
