#include "aclm/firmware/command_registry.h"

namespace aclm::firmware {

namespace {
std::vector<CommandSpec>& Registry() {
  static std::vector<CommandSpec> registry;
  return registry;
}
}  // namespace

bool RegisterCommand(const char* parent, const char* name, const char* help, SetupFn setup,
                     int priority) {
  Registry().push_back(CommandSpec{parent, name, help, setup, false, priority});
  return true;
}

bool RegisterPlaceholder(const char* parent, const char* name, const char* help, SetupFn setup) {
  Registry().push_back(CommandSpec{parent, name, help, setup, true});
  return true;
}

std::vector<CommandSpec> RegisteredCommands() {
  const std::vector<CommandSpec>& all = Registry();
  std::vector<CommandSpec> out;
  for (std::size_t i = 0; i < all.size(); ++i) {
    const CommandSpec& c = all[i];
    bool replaced = false;
    for (std::size_t j = 0; j < all.size(); ++j) {
      const CommandSpec& other = all[j];
      if (j == i || other.placeholder || other.parent != c.parent || other.name != c.name) continue;
      // A real command replaces a placeholder; of two real ones the higher priority (then the
      // earlier registration) stays.
      replaced = replaced || c.placeholder || other.priority > c.priority ||
                 (other.priority == c.priority && j < i);
    }
    if (!replaced) out.push_back(c);
  }
  return out;
}

}  // namespace aclm::firmware
