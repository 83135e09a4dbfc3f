// Python tools shipped with the binary: next to it or in the share tree (tool_script.h).
#include "aclm/firmware/experiment/tool_script.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>

#include "aclm/base/install_dirs.h"

namespace aclm::firmware {

std::string ToolScriptPath(const std::string& name) {
  // Next to the binary, then the installed share tree (aclm/base/install_dirs.h).
  const std::string found = base::FindDataFile(base::InstallDirsForThisProcess(), "tools", name);
  if (!found.empty()) return found;
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return "";
  return (exe.parent_path() / "tools" / name).string();
}

bool RunToolScript(const std::string& name, const std::vector<std::string>& args, std::string* error) {
  const std::string script = ToolScriptPath(name);
  std::error_code ec;
  if (script.empty() || !std::filesystem::is_regular_file(script, ec)) {
    *error = (script.empty() ? "tools/" + name : script) + " not found";
    return false;
  }
  const std::string py = "/usr/bin/python3";
  std::vector<std::string> argv_s{py, script};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, py.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
    *error = "cannot start " + py;
    return false;
  }
  int status = 0;
  (void)waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    *error = script + " failed (python3-matplotlib installed?)";
    return false;
  }
  return true;
}

}  // namespace aclm::firmware
