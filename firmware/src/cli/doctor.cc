// aclm doctor: bring-up checks with the motors passive (docs/firmware.md "Bring-up").
#include <memory>
#include <string>
#include <vector>

#include "aclm/firmware/command_registry.h"
#include "aclm/firmware/config/config.h"
#include "aclm/firmware/doctor.h"
#include "aclm/firmware/rt_limits.h"

namespace {

struct DoctorOptions {
  std::string hal = "sim";
  std::string config;  // CAN config file (--hal can)
  std::string scenario = "two-robots-flat-box";
  std::vector<std::string> config_dirs;
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  int polls = 50;
  int rt_priority = 80;
};

int RunDoctor(const DoctorOptions& o) {
  using namespace aclm::firmware;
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
  cmd.footer("Exit 0 only when every check passes. Motors are only polled with zero gains.");
  return [o] { return RunDoctor(*o); };
}

ACLM_REGISTER_COMMAND("", "doctor", "Bring-up checks with the motors passive: config, CAN, LCM, RT",
                      SetupDoctor);

}  // namespace
