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
};

// Returns true so it can initialise a namespace-scope constant. One command per parent and
// name: a second one is a programming error that CLI11 refuses when main() adds it.
bool RegisterCommand(const char* parent, const char* name, const char* help, SetupFn setup);
// Every registered command, in registration order.
std::vector<CommandSpec> RegisteredCommands();

}  // namespace aclm::firmware

#define ACLM_REGISTER_COMMAND_CAT2(a, b) a##b
#define ACLM_REGISTER_COMMAND_CAT(a, b) ACLM_REGISTER_COMMAND_CAT2(a, b)
#define ACLM_REGISTER_COMMAND(parent, name, help, setup)                          \
  [[maybe_unused]] const bool ACLM_REGISTER_COMMAND_CAT(aclm_registered_, __LINE__) = \
      ::aclm::firmware::RegisterCommand(parent, name, help, setup)
