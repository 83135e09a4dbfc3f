// aclm doctor: bring-up checks with the motors passive (docs/firmware.md "Bring-up").
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/config/config.h"
#include "aclm/firmware/core/doctor.h"
#include "aclm/firmware/core/fault_counters.h"
#include "aclm/firmware/core/rt_limits.h"

namespace {

struct DoctorOptions {
  std::string hal = "sim";
  std::string config;  // CAN config file (--hal can)
  std::string scenario = "two-robots-flat-box";
  std::vector<std::string> config_dirs;
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  int polls = 50;
  int rt_priority = 80;
  double listen_s = 0.0;  // --listen: print the running controller's fault counters instead
};

// --listen SECONDS: the fault counters a running `aclm run` publishes (lcmt_fault_counters).
int ListenDoctor(const DoctorOptions& o) {
  using namespace aclm::firmware;
  std::map<int, FaultTelemetry> latest;
  std::string error;
  if (!ListenFaultCounters(o.lcm_url, o.listen_s, &latest, &error)) {
    std::fprintf(stderr, "aclm doctor --listen: %s\n", error.c_str());
    return 1;
  }
  if (latest.empty()) {
    std::printf("aclm doctor --listen: no fault counters on %s in %g s (is aclm run publishing telemetry there?)\n",
                o.lcm_url.c_str(), o.listen_s);
    return 1;
  }
  std::printf("fault counters (%zu loop(s), newest message of each in %g s on %s):\n", latest.size(), o.listen_s,
              o.lcm_url.c_str());
  for (const auto& [loop, counters] : latest) PrintFaultCounters(loop, counters, stdout);
  return 0;
}

int RunDoctor(const DoctorOptions& o) {
  using namespace aclm::firmware;
  if (o.listen_s > 0.0) return ListenDoctor(o);
  std::vector<CheckResult> checks;
  checks.push_back(CheckScenarioConfig(o.config_dirs, o.scenario));
  if (o.hal == "can") {
    std::string path = o.config;
    if (path.empty()) {
      try {
        path = ConfigSearchPath::ForThisProcess(o.config_dirs).Find("can", "b1-z1");
      } catch (const std::exception& e) {
        checks.push_back({"can config", false, e.what(), "pass --config FILE (firmware/config/can/)"});
      }
    }
    if (!path.empty()) {
      for (CheckResult& c : CheckCanMotors(path, o.polls)) checks.push_back(std::move(c));
    }
  }
  checks.push_back(CheckLcmRoute(o.lcm_url));
  for (CheckResult& c : CheckRtPermissions(o.rt_priority)) checks.push_back(std::move(c));
  for (CheckResult& c : CheckRtLimits(o.rt_priority)) checks.push_back(std::move(c));
  return PrintChecks(checks) == 0 ? 0 : 1;
}

aclm::firmware::RunFn SetupDoctor(CLI::App& cmd) {
  auto o = std::make_shared<DoctorOptions>();
  cmd.add_option("--hal", o->hal, "Which HAL to check")->check(CLI::IsMember({"sim", "can"}));
  cmd.add_option("--config", o->config,
                 "CAN configuration file (bus map, motor models); default: can/b1-z1.toml on the "
                 "search path");
  cmd.add_option("--scenario", o->scenario, "Scenario whose files must load");
  cmd.add_option("--config-dir", o->config_dirs, "Extra configuration directory (searched first)");
  cmd.add_option("--lcm-url", o->lcm_url, "LCM provider to check");
  cmd.add_option("--polls", o->polls, "Zero-gain polls per motor (CAN)")->check(CLI::Range(1, 10000));
  cmd.add_option("--rt-priority", o->rt_priority, "SCHED_FIFO priority to probe")
      ->check(CLI::Range(1, 99));
  cmd.add_option("--listen", o->listen_s,
                 "Instead of the checks: listen SECONDS on --lcm-url and print every loop's fault counters "
                 "(counts, last time, last cause) as a running aclm run publishes them")
      ->check(CLI::Range(0.01, 3600.0));
  cmd.footer("Exit 0 only when every check passes. Motors are only polled with zero gains.");
  return [o] { return RunDoctor(*o); };
}

ACLM_REGISTER_COMMAND("", "doctor", "Bring-up checks with the motors passive: config, CAN, LCM, RT",
                      SetupDoctor);

}  // namespace
