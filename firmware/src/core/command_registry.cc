#include "aclm/firmware/command_registry.h"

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

bool RegisterPlaceholder(const char* parent, const char* name, const char* help, SetupFn setup) {
  Registry().push_back(CommandSpec{parent, name, help, setup, true});
  return true;
}

std::vector<CommandSpec> RegisteredCommands() {
  std::vector<CommandSpec> out;
  for (const CommandSpec& c : Registry()) {
    bool replaced = false;
    if (c.placeholder) {
      for (const CommandSpec& other : Registry()) {
        replaced = replaced ||
                   (!other.placeholder && other.parent == c.parent && other.name == c.name);
      }
    }
    if (!replaced) out.push_back(c);
  }
  return out;
}

}  // namespace aclm::firmware
