#pragma once
// Which LCM commands `aclm run` accepts unsigned (docs/reliability.md "Authenticated
// commands"): with --hal can only a stop, unless --insecure-commands (printed loudly); with
// the simulated HAL every command, signed or not. Signed commands need the scenario's
// [commands] key_file. Set-up code.

#include "aclm/firmware/config/config.h"
#include "aclm/firmware/core/telemetry.h"

namespace aclm::firmware {

// Fills the command part of *tc and prints, on stderr, what an operator must know: the
// insecure mode's warning, or that only a stop is accepted when --hal can has no key.
void ApplyCommandPolicy(const CommandConfig& commands, bool hal_can, bool insecure_commands,
                        TelemetryServiceOptions* tc);

}  // namespace aclm::firmware
