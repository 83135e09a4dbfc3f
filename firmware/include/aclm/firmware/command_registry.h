#pragma once
// Subcommands of the `aclm` binary register themselves from their own file, so each part of
// the project adds its commands (`aclm bench sqp`, `aclm plan`, ...) without editing main:
//
//   namespace {
//   aclm::firmware::RunFn SetupBenchSqp(CLI::App& cmd) {
//     auto opts = std::make_shared<Options>();
//     cmd.add_option("--json", opts->json, "write results to FILE");
//     return [opts] { return RunBenchSqp(*opts); };   // exit code
//   }
//   ACLM_REGISTER_COMMAND("bench", "sqp", "Time one SQP iteration of each subproblem", SetupBenchSqp);
//   }
//
// Command files are compiled into the executable itself (not a static library), so their
// registrations are never dropped by the linker. Start-up code: allocation is fine here.

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace aclm::firmware {

using RunFn = std::function<int()>;
using SetupFn = RunFn (*)(CLI::App& command);

struct CommandSpec {
  std::string parent;  // "" for top-level subcommands, else the parent ("bench")
  std::string name;
  std::string help;
  SetupFn setup;
  bool placeholder = false;  // stands in until the real command registers (it then wins)
  int priority = 0;          // of two real commands with one name, the higher one is kept
};

// Returns true so it can initialise a namespace-scope constant.
bool RegisterCommand(const char* parent, const char* name, const char* help, SetupFn setup,
                     int priority = 0);
// A command of an open issue: it says so and exits 2. Dropped when a real command of the
// same parent and name registers, whatever the static-initialisation order.
bool RegisterPlaceholder(const char* parent, const char* name, const char* help, SetupFn setup);
// Real commands (of duplicates only the highest priority, ties: the first registered), plus
// placeholders that no real command replaces, in registration order.
std::vector<CommandSpec> RegisteredCommands();

}  // namespace aclm::firmware

#define ACLM_REGISTER_COMMAND_CAT2(a, b) a##b
#define ACLM_REGISTER_COMMAND_CAT(a, b) ACLM_REGISTER_COMMAND_CAT2(a, b)
#define ACLM_REGISTER_COMMAND(parent, name, help, setup)                          \
  [[maybe_unused]] const bool ACLM_REGISTER_COMMAND_CAT(aclm_registered_, __LINE__) = \
      ::aclm::firmware::RegisterCommand(parent, name, help, setup)
// The product's version of a command that a simpler one elsewhere also registers.
#define ACLM_REGISTER_COMMAND_PRIORITY(parent, name, help, setup, priority)       \
  [[maybe_unused]] const bool ACLM_REGISTER_COMMAND_CAT(aclm_registered_, __LINE__) = \
      ::aclm::firmware::RegisterCommand(parent, name, help, setup, priority)
