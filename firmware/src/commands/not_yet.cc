// Subcommands whose implementation belongs to an open issue. Each one says so and exits
// with status 2, so no script mistakes it for a working command. A real command with the
// same name replaces its placeholder automatically; remove the line here when it lands.
#include <cstdio>

#include "aclm/firmware/command_registry.h"

namespace {

aclm::firmware::RunFn NotYet(CLI::App& cmd, const char* what) {
  cmd.allow_extras();
  return [what] {
    std::fprintf(stderr, "aclm: '%s' is not available in this build yet (see docs/README.md)\n",
                 what);
    return 2;
  };
}

aclm::firmware::RunFn SetupRun(CLI::App& cmd) { return NotYet(cmd, "run"); }
aclm::firmware::RunFn SetupPlan(CLI::App& cmd) { return NotYet(cmd, "plan"); }

[[maybe_unused]] const bool kRun = aclm::firmware::RegisterPlaceholder(
    "", "run", "Run the team on a HAL (planned)", SetupRun);
[[maybe_unused]] const bool kPlan = aclm::firmware::RegisterPlaceholder(
    "", "plan", "Run the distributed MPC on the kinematic simulator (planned)", SetupPlan);


}  // namespace
