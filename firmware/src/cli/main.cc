// aclm: the one binary. Subcommands register themselves (command_registry.h); main builds
// the CLI from the registry, parses, and runs the chosen command.
#include <cstdio>
#include <map>
#include <memory>
#include <set>
#include <string>

#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/cli/command_registry.h"

int main(int argc, char** argv) {
  using aclm::firmware::RunFn;
  CLI::App app{
      "aclm — ADMM-based distributed MPC and whole-body control for a team of quadruped "
      "manipulators (Unitree B1 + Z1) carrying one payload.",
      "aclm"};
  // At most one subcommand; "none" is reported after parsing, so that an unknown flag is
  // named in the error instead of CLI11's "A subcommand is required".
  app.require_subcommand(0, 1);
  // The version names the revision built (git, at build time), the build type and the ISA,
  // so that a bug report or a bench result says which binary it came from.
  app.set_version_flag("--version", std::string("aclm 0.1.0 (git ") + aclm::firmware::GitRevision() + ", " +
                                        aclm::firmware::BuildType() + ", " + aclm::firmware::Isa() + ")");
  app.footer("Run 'aclm <command> --help' for a command's options. Docs: docs/README.md");

  std::map<std::string, CLI::App*> parents;
  std::vector<std::pair<CLI::App*, RunFn>> runs;
  auto parent_app = [&](const std::string& name) -> CLI::App* {
    if (name.empty()) return &app;
    auto it = parents.find(name);
    if (it != parents.end()) return it->second;
    const std::string help = name == "bench"     ? "Benchmarks (Release builds); results in DESIGN.md's JSON format"
                             : name == "command" ? "Operator commands over LCM: signed goal/stand/carry/reset, unsigned stop"
                             : name == "experiment"
                                 ? "Physics experiments in MuJoCo (the paper's): table, JSON, plots, renders"
                                 : name;
    CLI::App* p = app.add_subcommand(name, help);
    p->require_subcommand(0, 1);
    parents[name] = p;
    return p;
  };
  parent_app("bench");  // always present, even before any bench registers
  const std::vector<aclm::firmware::CommandSpec> commands = aclm::firmware::RegisteredCommands();
  std::set<std::string> seen;
  for (const auto& spec : commands) {
    if (!seen.insert(spec.parent + " " + spec.name).second) {  // a programming error, not input
      std::fprintf(stderr, "aclm: internal error: command '%s %s' is registered twice\n", spec.parent.c_str(),
                   spec.name.c_str());
      return 70;
    }
    CLI::App* parent = parent_app(spec.parent);
    CLI::App* sub = parent->add_subcommand(spec.name, spec.help);
    runs.emplace_back(sub, spec.setup(*sub));
  }

  // An unknown command word is an error even with --help after it (CLI11 would otherwise
  // print the parent's help and exit 0).
  CLI::App* level = &app;
  for (int i = 1; i < argc && level != nullptr; ++i) {
    const std::string word = argv[i];
    if (word.empty() || word[0] == '-') break;
    if (level->get_subcommands({}).empty()) break;  // a leaf: the rest are its arguments
    CLI::App* next = nullptr;
    for (CLI::App* sub : level->get_subcommands({})) {
      if (sub->get_name() == word) next = sub;
    }
    if (next == nullptr) {
      std::fprintf(stderr, "aclm: unknown command '%s'; run '%s --help' for the list\n",
                   word.c_str(), level == &app ? "aclm" : ("aclm " + level->get_name()).c_str());
      return 109;
    }
    level = next;
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  for (auto& [sub, run] : runs) {
    if (sub->parsed()) {
      try {
        return run();
      } catch (const std::exception& e) {
        std::fprintf(stderr, "aclm: error: %s\n", e.what());
        return 1;
      }
    }
  }
  // No leaf command chosen: say which level needs one.
  for (const auto& [name, parent] : parents) {
    if (parent->parsed()) {
      std::fprintf(stderr, "aclm %s: a subcommand is required\n%s", name.c_str(),
                   parent->help().c_str());
      return 1;
    }
  }
  std::fprintf(stderr, "aclm: a command is required\n%s", app.help().c_str());
  return 1;
}
