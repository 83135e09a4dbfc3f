#include "aclm/firmware/cli/command_registry.h"

namespace aclm::firmware {

namespace {
std::vector<CommandSpec>& Registry() {
  static std::vector<CommandSpec> registry;
  return registry;
}
}  // namespace

bool RegisterCommand(const char* parent, const char* name, const char* help, SetupFn setup) {
  Registry().push_back(CommandSpec{parent, name, help, setup});
  return true;
}

std::vector<CommandSpec> RegisteredCommands() { return Registry(); }

}  // namespace aclm::firmware
