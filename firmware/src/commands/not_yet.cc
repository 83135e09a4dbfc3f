// Subcommands whose implementation belongs to an open issue. Each one says so and exits
// with status 2, so no script mistakes it for a working command. Each is removed from this
// file when its issue lands.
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

aclm::firmware::RunFn SetupProfile(CLI::App& cmd) { return NotYet(cmd, "profile"); }
aclm::firmware::RunFn SetupDoctor(CLI::App& cmd) { return NotYet(cmd, "doctor"); }

ACLM_REGISTER_COMMAND("", "profile", "Worst-case latency profiler of the real loops (planned)",
                      SetupProfile);
ACLM_REGISTER_COMMAND("", "doctor", "Bring-up checks with the motors passive (planned)",
                      SetupDoctor);

}  // namespace
