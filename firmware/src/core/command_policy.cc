#include "aclm/firmware/core/command_policy.h"

#include <cstdio>

namespace aclm::firmware {

void ApplyCommandPolicy(const CommandConfig& commands, bool hal_can, bool insecure_commands,
                        TelemetryServiceOptions* tc) {
  tc->commands = commands;
  tc->require_signed = hal_can && !insecure_commands;
  if (hal_can && insecure_commands) {
    std::fprintf(stderr,
                 "aclm: ***************************************************************************\n"
                 "aclm: *** --insecure-commands: goal, enable, stand, carry, hold and reset are    ***\n"
                 "aclm: *** accepted WITHOUT a MAC from ANY host that reaches this LCM network.   ***\n"
                 "aclm: ***************************************************************************\n");
  } else if (hal_can && commands.key_file.empty()) {
    std::fprintf(stderr,
                 "aclm: --hal can without [commands] key_file: only a stop is accepted over LCM (signed "
                 "commands need the team's key; docs/reliability.md)\n");
  }
}

}  // namespace aclm::firmware
