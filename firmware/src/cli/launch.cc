// aclm launch: the team in several processes on this host (docs/runtime.md, "The team in
// several processes"): a team bus in shared memory, then one `aclm sim-serve`, one
// `aclm coordinate` and one `aclm run --robot I` per robot, all with the same run options,
// supervised: a robot's process that ends with an error or a signal is lost to the team (the
// simulator and the coordinator go on without it: the team holds), the simulator's or the
// coordinator's ends every part; Ctrl-C (SIGINT/SIGTERM) goes to the coordinator, whose
// supervisor runs the team's stop sequence.
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/config/config.h"
#include "aclm/firmware/runtime/team_bus.h"
#include "aclm/firmware/runtime/team_runtime.h"

namespace {

using aclm::firmware::kExitFailure;
using aclm::firmware::kExitUsage;

std::atomic<int> g_launch_signal{0};
extern "C" void OnLaunchSignal(int sig) { g_launch_signal.store(sig, std::memory_order_relaxed); }

struct LaunchOptions {
  std::string scenario = "two-robots-flat-box";
  std::string config_file;
  std::vector<std::string> config_dirs;
  std::string bus;
  std::vector<std::string> forwarded;  // every other option, to every part
};

struct Part {
  std::string name;
  int robot = -1;  // the robot part's robot
  std::vector<std::string> args;
  pid_t pid = -1;
  int status = 0;
  bool done = false;
};

std::string Describe(int status) {
  if (WIFEXITED(status)) return "exit " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("killed by ") + strsignal(WTERMSIG(status));
  return "status " + std::to_string(status);
}

pid_t Spawn(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  // The child: its own process group (a terminal's Ctrl-C reaches the launcher only, which
  // hands it to the coordinator), and it dies with the launcher.
  ::setpgid(0, 0);
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != parent) ::_exit(127);
  ::execv("/proc/self/exe", argv.data());
  std::fprintf(stderr, "aclm launch: cannot run /proc/self/exe: %s\n", std::strerror(errno));
  ::_exit(127);
}

// The value of option `name` among the forwarded arguments (--name V or --name=V; the last
// one wins, as CLI11 takes it), or `fallback`.
std::string ForwardedValue(const std::vector<std::string>& args, const std::string& name, const std::string& fallback) {
  std::string v = fallback;
  for (std::size_t k = 0; k < args.size(); ++k) {
    if (args[k] == name && k + 1 < args.size()) v = args[k + 1];
    if (args[k].rfind(name + "=", 0) == 0) v = args[k].substr(name.size() + 1);
  }
  return v;
}

bool ForwardedFlag(const std::vector<std::string>& args, const std::string& name) {
  for (const std::string& a : args) {
    if (a == name) return true;
  }
  return false;
}

int RunLaunch(const LaunchOptions& o) {
  using namespace aclm::firmware;
  int robots = 0;
  try {
    const ConfigSearchPath search = ConfigSearchPath::ForThisProcess(o.config_dirs);
    const ResolvedScenario r = o.config_file.empty() ? ResolveScenario(search, o.scenario)
                                                     : ResolveScenarioFile(search, o.config_file);
    robots = r.scenario.robots;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "aclm launch: %s\n", e.what());
    return kExitFailure;
  }
  std::vector<std::string> common;
  if (!o.config_file.empty()) {
    common = {"--config", o.config_file};
  } else {
    common = {"--scenario", o.scenario};
  }
  for (const std::string& d : o.config_dirs) common.insert(common.end(), {"--config-dir", d});
  common.insert(common.end(), o.forwarded.begin(), o.forwarded.end());
  const std::string bus_name = o.bus.empty() ? "aclm-team-" + std::to_string(::getpid()) : o.bus;
  common.insert(common.end(), {"--bus", bus_name});

  std::string error;
  // With --mirror-ports on the wall clock the coordinator's part maps no bus: the bus's parts
  // are the simulator's and the robots'.
  const bool coordinator_off_bus =
      ForwardedFlag(o.forwarded, "--mirror-ports") && ForwardedValue(o.forwarded, "--clock", "sim") == "wall";
  // With the CAN HAL as well, no part maps it (nothing of a world to share: every robot's part
  // has its own bus, and there is no simulator's part); the launcher keeps it for its own words.
  const bool robots_off_bus = coordinator_off_bus && ForwardedValue(o.forwarded, "--hal", "sim") == "can";
  auto bus = TeamBusMapping::Create(bus_name, robots, robots_off_bus ? 0 : robots + (coordinator_off_bus ? 1 : 2),
                                    &error);
  if (!bus) {
    std::fprintf(stderr, "aclm launch: %s\n", error.c_str());
    return kExitFailure;
  }
  std::vector<Part> parts;
  auto add = [&](std::string name, std::vector<std::string> head, int robot = -1) {
    Part p;
    p.name = std::move(name);
    p.robot = robot;
    p.args = {"aclm"};
    p.args.insert(p.args.end(), head.begin(), head.end());
    p.args.insert(p.args.end(), common.begin(), common.end());
    parts.push_back(std::move(p));
  };
  if (!robots_off_bus) add("sim", {"sim-serve"});
  add("coordinator", {"coordinate"});
  for (int i = 0; i < robots; ++i) add("robot " + std::to_string(i), {"run", "--robot", std::to_string(i)}, i);

  struct sigaction sa {}, old_int {}, old_term {};
  sa.sa_handler = OnLaunchSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);
  if (robots_off_bus) {
    std::printf("aclm launch: %d parts, none on a shared bus (port mirrors): coordinate, %d x run --robot I\n",
                robots + 1, robots);
  } else {
    std::printf("aclm launch: team bus /dev/shm/%s; %d parts: sim-serve, coordinate%s, %d x run --robot I\n",
                bus_name.c_str(), robots + 2, coordinator_off_bus ? " (off the bus: port mirrors)" : "", robots);
  }
  std::fflush(stdout);
  for (Part& p : parts) {
    p.pid = Spawn(p.args);
    if (p.pid < 0) {
      std::fprintf(stderr, "aclm launch: cannot start the %s part: %s\n", p.name.c_str(), std::strerror(errno));
      for (Part& q : parts) {
        if (q.pid > 0) ::kill(q.pid, SIGKILL);
      }
      break;
    }
  }
  bool forwarded = false, killing = false;
  std::size_t running = 0;
  for (const Part& p : parts) running += p.pid > 0 ? 1 : 0;
  while (running > 0) {
    if (g_launch_signal.load() != 0 && !forwarded) {
      forwarded = true;
      std::printf("aclm launch: %s: the coordinator stops the team\n", strsignal(g_launch_signal.load()));
      std::fflush(stdout);
      for (const Part& q : parts) {
        if (q.name == "coordinator" && q.pid > 0) ::kill(q.pid, SIGINT);
      }
    }
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid <= 0) {
      const timespec ts{0, 20'000'000};
      nanosleep(&ts, nullptr);
      continue;
    }
    for (Part& p : parts) {
      if (p.pid != pid || p.done) continue;
      p.done = true;
      p.status = status;
      --running;
      const bool failed = !WIFEXITED(status) || WEXITSTATUS(status) != 0;
      const bool robot = p.robot >= 0 && bus->bus()->ready.remaining() == 0;  // of a formed team
      if (failed && robot && !killing && running > 0) {
        // A robot's process is gone (its computer, on a team): the simulator runs its drivers
        // on without commands (their watchdog: damping) and the coordinator stops waiting for
        // its answers; the team holds (link silent), the others' processes go on.
        bus->bus()->robot_lost[static_cast<std::size_t>(p.robot)].store(true, std::memory_order_release);
        std::fprintf(stderr, "aclm launch: the %s part ended (%s) at run time %.3f s: the team goes on without it\n",
                     p.name.c_str(), Describe(status).c_str(),
                     static_cast<double>(bus->bus()->coordinate_t_ns.load()) * 1e-9);
      } else if (failed && coordinator_off_bus && p.name == "coordinator" && !killing && running > 0) {
        // Off the bus, no part waits for the coordinator's: the robots hold on their last plans
        // (the stale-plan rule), the simulator runs to the run's end, and the robots' parts end
        // with it. Nothing is cut off mid-step.
        std::fprintf(stderr, "aclm launch: the coordinator part ended (%s) at run time %.3f s: the robots hold on their "
                     "last plans until the run's end\n", Describe(status).c_str(),
                     static_cast<double>(bus->bus()->coordinate_t_ns.load()) * 1e-9);
      } else if (failed && !killing && running > 0) {
        // The others would wait in lockstep for it until their timeout: end them now.
        killing = true;
        std::fprintf(stderr, "aclm launch: the %s part ended (%s): stopping the other parts\n", p.name.c_str(),
                     Describe(status).c_str());
        for (Part& q : parts) {
          if (!q.done && q.pid > 0) ::kill(q.pid, SIGKILL);
        }
      }
    }
  }
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  int rc = 0;
  std::string line;
  for (const Part& p : parts) {
    line += (line.empty() ? "" : ", ") + p.name + " " + (p.pid > 0 ? Describe(p.status) : "not started");
    const int code = p.pid > 0 && WIFEXITED(p.status) ? WEXITSTATUS(p.status) : kExitFailure;
    if (rc == 0 && code != 0) rc = code;
  }
  std::printf("aclm launch: %s\n", line.c_str());
  std::fflush(stdout);
  return rc;
}

aclm::firmware::RunFn SetupLaunch(CLI::App& cmd) {
  auto o = std::make_shared<LaunchOptions>();
  cmd.add_option("--scenario", o->scenario, "scenario name (as aclm run)")->capture_default_str();
  cmd.add_option("--config", o->config_file, "scenario file instead of --scenario");
  cmd.add_option("--config-dir", o->config_dirs, "extra configuration directory (searched first)");
  cmd.add_option("--bus", o->bus, "name of the team bus in /dev/shm (default aclm-team-<pid>)");
  cmd.allow_extras();
  cmd.footer("Every other option is aclm run's and goes to every part (--duration, --seed, --noise, --hash, "
             "--no-telemetry, --hal can --can-interfaces ..., ...). --clock sim (lockstep: --hal sim, or --hal can: "
             "each robot's part drives its own buses, the simulator's part is the CAN lockstep's clock) or --clock "
             "wall (real time, each part on its own timer; --hal sim only, use --rt), "
             "--log and --plot are written by the coordinator's part (--mirror-ports: the simulator's; with --hal can "
             "each robot's part, PATH.robot-I), --render by the simulator's; --blackbox PATH by "
             "the coordinator's and every robot's part for itself (PATH's name + .coordinator, .robot-I before the "
             "extension); no --json yet.");
  return [o, &cmd] {
    o->forwarded = cmd.remaining();
    for (const std::string& a : o->forwarded) {
      if (a == "--robot" || a.rfind("--robot=", 0) == 0 || a == "--bus" || a.rfind("--bus=", 0) == 0) {
        std::fprintf(stderr, "aclm launch: %s is set by the launcher for each part\n", a.c_str());
        return kExitUsage;
      }
    }
    return RunLaunch(*o);
  };
}

ACLM_REGISTER_COMMAND("", "launch",
                      "Start the team in several processes on this host: aclm sim-serve, aclm coordinate and "
                      "one aclm run --robot I per robot over a team bus, supervised (one Ctrl-C stops all)",
                      SetupLaunch);

}  // namespace
