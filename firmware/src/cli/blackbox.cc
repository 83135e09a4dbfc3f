// aclm blackbox FILE [--plot OUT.png] [--csv PREFIX]: reads a black-box dump (aclm run
// --blackbox; docs/reliability.md "Black-box recorder"), prints its summary and plots it.
#include <cstdio>
#include <memory>
#include <string>

#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/runtime/black_box_file.h"
#include "aclm/firmware/experiment/tool_script.h"

namespace {

struct BlackBoxOptions {
  std::string file;
  std::string plot;  // PNG (python3-matplotlib); its CSVs are kept next to it
  std::string csv;   // <prefix>.wbc.csv and <prefix>.mpc.csv
};

int RunBlackBox(const BlackBoxOptions& o) {
  using namespace aclm::firmware;
  BlackBoxContents c;
  std::string error;
  if (!ReadBlackBox(o.file, &c, &error)) {
    std::fprintf(stderr, "aclm blackbox: %s\n", error.c_str());
    return 1;
  }
  PrintBlackBoxSummary(c, stdout);
  std::string prefix = !o.csv.empty() ? o.csv : (!o.plot.empty() ? o.plot : std::string());
  if (!prefix.empty()) {
    if (!WriteBlackBoxCsv(c, prefix, &error)) {
      std::fprintf(stderr, "aclm blackbox: %s\n", error.c_str());
      return 1;
    }
    std::printf("aclm blackbox: wrote %s.wbc.csv and %s.mpc.csv\n", prefix.c_str(), prefix.c_str());
  }
  if (!o.plot.empty()) {
    if (!RunToolScript("blackbox_plot.py", {prefix + ".wbc.csv", prefix + ".mpc.csv", o.plot}, &error)) {
      std::fprintf(stderr, "aclm blackbox: --plot: %s\n", error.c_str());
      return 1;
    }
    std::printf("aclm blackbox: plotted %s\n", o.plot.c_str());
  }
  return 0;
}

aclm::firmware::RunFn SetupBlackBox(CLI::App& cmd) {
  auto o = std::make_shared<BlackBoxOptions>();
  cmd.add_option("file", o->file, "Black-box file written by aclm run (--blackbox)")->required();
  cmd.add_option("--plot", o->plot, "PNG plot (python3-matplotlib); its CSVs are written as OUT.png.wbc.csv/.mpc.csv");
  cmd.add_option("--csv", o->csv, "Write PREFIX.wbc.csv (one row per robot cycle) and PREFIX.mpc.csv (per solve)");
  cmd.footer("Exit 1 when the file is not a black box of this version (the message names the field).");
  return [o] { return RunBlackBox(*o); };
}

ACLM_REGISTER_COMMAND("", "blackbox", "Print and plot a black-box dump (the last 10 s of every loop)", SetupBlackBox);

}  // namespace
