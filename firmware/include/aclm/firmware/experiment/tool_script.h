#pragma once
// The Python tools that travel next to the `aclm` binary (<binary dir>/tools/<name>, copied
// there by firmware/CMakeLists.txt from docs/results/): `aclm run --plot` and
// `aclm experiment terrains` draw their plots with them (Debian's python3-matplotlib).
// Non-RT: spawns /usr/bin/python3 and waits for it.

#include <string>
#include <vector>

namespace aclm::firmware {

// The path tools/<name> next to the running binary ("" if /proc/self/exe is unreadable).
std::string ToolScriptPath(const std::string& name);

// Runs `python3 tools/<name> args...`; false with `error` naming the script and what failed
// (not found, cannot start, non-zero exit).
bool RunToolScript(const std::string& name, const std::vector<std::string>& args, std::string* error);

}  // namespace aclm::firmware
