#pragma once
// `aclm doctor`: bring-up checks with the motors passive. Each check says PASS or FAIL,
// what it saw, and for a failure a one-line fix. Non-RT code.

#include <string>
#include <vector>

namespace aclm::firmware {

struct CheckResult {
  std::string name;    // "config", "can:can0 present", "lcm route", ...
  bool pass = false;
  std::string detail;  // what was seen
  std::string fix;     // one line, failures only
};

// The scenario and every file it names load and validate.
CheckResult CheckScenarioConfig(const std::vector<std::string>& config_dirs,
                                const std::string& scenario);

// One CAN interface: present, administratively up, and (for real CAN) at `bitrate`.
// vcan has no bit timing: its bitrate is reported as "virtual" and not checked.
std::vector<CheckResult> CheckCanInterface(const std::string& interface, unsigned bitrate);

// Every motor and the IMU of the CAN config answer zero-gain polls (motors stay passive).
std::vector<CheckResult> CheckCanMotors(const std::string& can_config_path, int poll_ticks);

// A message published on `url` comes back to a subscriber of the same URL within 1 s.
CheckResult CheckLcmRoute(const std::string& url);

// SCHED_FIFO at `priority` for a probe thread, mlockall, and the limits behind them.
std::vector<CheckResult> CheckRtPermissions(int priority);

// Prints "PASS name: detail" / "FAIL name: detail\n      fix: …" lines; returns the count of
// failures.
int PrintChecks(const std::vector<CheckResult>& checks);

}  // namespace aclm::firmware
