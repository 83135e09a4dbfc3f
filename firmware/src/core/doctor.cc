#include "aclm/firmware/core/doctor.h"

#include <sys/mman.h>
#include <sys/resource.h>

#include <cstdio>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>
#include <thread>

#include <aclmlcm/lcmt_loop_timing.hpp>

#include "aclm/base/thread_setup.h"
#include "aclm/firmware/config/config.h"
#include "aclm/firmware/core/lcm_subscription.h"

#if __has_include("aclm/firmware/config/can_config.h")
#include "aclm/firmware/config/can_config.h"
#include "aclm/hal/can/can_backend.h"
#define ACLM_DOCTOR_HAS_CAN 1
#endif

namespace aclm::firmware {

namespace {

CheckResult Pass(std::string name, std::string detail) {
  return CheckResult{std::move(name), true, std::move(detail), ""};
}
CheckResult Fail(std::string name, std::string detail, std::string fix) {
  return CheckResult{std::move(name), false, std::move(detail), std::move(fix)};
}

std::string ReadFirstLine(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  return line;
}

std::string RunCapture(const std::string& command) {
  std::string out;
  if (FILE* p = ::popen(command.c_str(), "r")) {
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof(buf), p)) > 0) out.append(buf, n);
    ::pclose(p);
  }
  return out;
}

bool SafeInterfaceName(const std::string& name) {
  if (name.empty() || name.size() > 15) return false;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.';
    if (!ok) return false;
  }
  return true;
}

}  // namespace

CheckResult CheckScenarioConfig(const std::vector<std::string>& config_dirs,
                                const std::string& scenario) {
  try {
    const ResolvedScenario r = ResolveScenario(ConfigSearchPath::ForThisProcess(config_dirs), scenario);
    return Pass("config", "scenario '" + scenario + "' (" + std::to_string(r.scenario.robots) +
                              " robots, payload '" + r.scenario.payload + "', terrain '" +
                              r.scenario.terrain + "') loads and validates");
  } catch (const std::exception& e) {
    return Fail("config", e.what(), "fix the file and key named above (docs/configuration.md)");
  }
}

std::vector<CheckResult> CheckCanInterface(const std::string& ifname, unsigned bitrate) {
  std::vector<CheckResult> out;
  const std::string base = "can " + ifname;
  if (!SafeInterfaceName(ifname)) {
    out.push_back(Fail(base + " present", "'" + ifname + "' is not a valid interface name",
                       "name the interface in the CAN config, e.g. can0"));
    return out;
  }
  const std::string sys = "/sys/class/net/" + ifname;
  if (ReadFirstLine(sys + "/type").empty()) {
    out.push_back(Fail(base + " present", "no such network interface",
                       "load the driver (modprobe can_raw; for tests: ip link add dev " + ifname +
                           " type vcan)"));
    return out;
  }
  const std::string type = ReadFirstLine(sys + "/type");
  if (type != "280") {  // ARPHRD_CAN
    out.push_back(Fail(base + " present", "interface type " + type + " is not CAN (280)",
                       "point the bus map at a CAN interface"));
    return out;
  }
  out.push_back(Pass(base + " present", "CAN interface"));

  const unsigned long flags = std::strtoul(ReadFirstLine(sys + "/flags").c_str(), nullptr, 16);
  if ((flags & 0x1UL) == 0) {
    out.push_back(Fail(base + " up", "interface is down",
                       "ip link set " + ifname + " up type can bitrate " + std::to_string(bitrate) +
                           " restart-ms 100"));
  } else {
    out.push_back(Pass(base + " up", "administratively up"));
  }

  // Bit timing from iproute2's JSON output.
  const std::string json = RunCapture("ip -d -j link show dev " + ifname + " 2>/dev/null");
  try {
    const auto j = nlohmann::json::parse(json);
    const auto& info = j.at(0).at("linkinfo");
    const std::string kind = info.value("info_kind", "");
    if (kind == "vcan") {
      out.push_back(Pass(base + " bitrate", "virtual CAN: no bit timing (configured " +
                                                std::to_string(bitrate) + " bit/s not checked)"));
    } else {
      const unsigned actual = info.at("info_data").at("bittiming").value("bitrate", 0U);
      if (actual == bitrate) {
        out.push_back(Pass(base + " bitrate", std::to_string(actual) + " bit/s"));
      } else {
        out.push_back(Fail(base + " bitrate",
                           std::to_string(actual) + " bit/s, configured " + std::to_string(bitrate),
                           "ip link set " + ifname + " down; ip link set " + ifname +
                               " up type can bitrate " + std::to_string(bitrate) + " restart-ms 100"));
      }
    }
  } catch (const std::exception&) {
    out.push_back(Fail(base + " bitrate", "could not read bit timing from 'ip -d -j link'",
                       "install iproute2 (toolchain/install-deps.sh) and check the interface"));
  }
  return out;
}

std::vector<CheckResult> CheckCanMotors(const std::string& can_config_path, int poll_ticks) {
  std::vector<CheckResult> out;
#if defined(ACLM_DOCTOR_HAS_CAN)
  hal::can::CanBackendConfig config;
  try {
    config = LoadCanConfig(can_config_path);
  } catch (const std::exception& e) {
    out.push_back(Fail("can config", e.what(), "fix the file and key named above (docs/can.md)"));
    return out;
  }
  out.push_back(Pass("can config", can_config_path + ": " + std::to_string(config.map.buses.size()) +
                                       " buses, " + std::to_string(config.map.motors.size()) +
                                       " motors, load within limits"));
  for (const auto& bus : config.map.buses) {
    for (CheckResult& r : CheckCanInterface(bus.interface, bus.bitrate)) out.push_back(std::move(r));
  }
  hal::can::MonotonicCanClock clock;
  std::string error;
  auto backend = hal::can::CanRobotHal::OpenSocketCan(config, &clock, &error);
  if (!backend) {
    out.push_back(Fail("can motors", "cannot open the buses: " + error,
                       "bring the interfaces up (see above) and run as a user allowed raw CAN"));
    return out;
  }
  for (int t = 0; t < poll_ticks; ++t) {
    (void)backend->Poll();  // zero gains: the motors stay passive
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  const hal::can::CanCounters& c = backend->counters();
  for (int m = 0; m < backend->motor_count(); ++m) {
    const auto& mc = config.map.motors[static_cast<std::size_t>(m)];
    const std::string name = "motor " + std::string(hal::kJointNames[static_cast<std::size_t>(mc.joint)]) +
                             " (" + config.map.buses[static_cast<std::size_t>(mc.bus)].interface + " id " +
                             std::to_string(mc.can_id) + ")";
    const auto replies = c.motor[static_cast<std::size_t>(m)].replies;
    if (replies > 0) {
      out.push_back(Pass(name, std::to_string(replies) + "/" + std::to_string(poll_ticks) + " replies"));
    } else {
      out.push_back(Fail(name, "no reply to " + std::to_string(poll_ticks) + " polls",
                         "check the driver's power, CAN id and termination (candump " +
                             config.map.buses[static_cast<std::size_t>(mc.bus)].interface + ")"));
    }
  }
  if (config.map.imu.enabled) {
    if (c.imu_samples > 0) {
      out.push_back(Pass("imu", std::to_string(c.imu_samples) + " samples"));
    } else {
      out.push_back(Fail("imu", "no IMU frames", "check the IMU's CAN node (docs/can.md, IMU frames)"));
    }
  }
#else
  (void)poll_ticks;
  out.push_back(Fail("can", "this build has no SocketCAN backend (" + can_config_path + ")",
                     "build with hal/can present"));
#endif
  return out;
}

namespace {
struct LoopbackReceiver {
  int count = 0;
  void Handle(const aclmlcm::lcmt_loop_timing& m) {
    if (m.loop_id == 99) ++count;
  }
};
}  // namespace

CheckResult CheckLcmRoute(const std::string& url) {
  lcm::LCM lcm(url);
  if (!lcm.good()) {
    return Fail("lcm route", "cannot open LCM provider '" + url + "'",
                "for udpm: ip route add 224.0.0.0/4 dev lo (or the robot's LAN interface)");
  }
  LoopbackReceiver rx;
  const std::string channel = "ACLM_DOCTOR_" + std::to_string(::getpid());
  const LcmSubscription<aclmlcm::lcmt_loop_timing> sub(lcm, channel, &LoopbackReceiver::Handle, &rx);
  aclmlcm::lcmt_loop_timing msg{};
  msg.loop_id = 99;
  if (lcm.publish(channel, &msg) != 0) {
    return Fail("lcm route", "publish on '" + url + "' failed",
                "check the multicast route: ip route add 224.0.0.0/4 dev lo");
  }
  for (int i = 0; i < 10 && rx.count == 0; ++i) lcm.handleTimeout(100);
  if (rx.count == 0) {
    return Fail("lcm route", "a message published on '" + url + "' did not come back within 1 s",
                "allow multicast loopback (ttl=0 stays on the host) or use another provider");
  }
  return Pass("lcm route", "publish → receive on '" + url + "'");
}

std::vector<CheckResult> CheckRtPermissions(int priority) {
  std::vector<CheckResult> out;
  base::ThreadGrant grant;
  std::thread probe([&] { grant = base::ApplyToCurrentThread({"aclm-doctor", -1, true, priority}); });
  probe.join();
  rlimit rt{};
  getrlimit(RLIMIT_RTPRIO, &rt);
  if (grant.fifo_ok) {
    out.push_back(Pass("rt SCHED_FIFO", "priority " + std::to_string(priority) + " granted"));
  } else {
    out.push_back(Fail("rt SCHED_FIFO",
                       "priority " + std::to_string(priority) + " refused (RLIMIT_RTPRIO " +
                           std::to_string(rt.rlim_cur) + ")",
                       "run as root, or add '<user> - rtprio 95' to /etc/security/limits.conf"));
  }
  rlimit ml{};
  getrlimit(RLIMIT_MEMLOCK, &ml);
  const bool unlimited = ml.rlim_cur == RLIM_INFINITY;
#if defined(__SANITIZE_ADDRESS__)
  out.push_back(Fail("rt mlockall", "not probed: AddressSanitizer's shadow memory cannot be locked",
                     "run doctor from a release build"));
  return out;
#endif
  if (mlockall(MCL_CURRENT) == 0) {
    munlockall();
    out.push_back(Pass("rt mlockall", std::string("granted (RLIMIT_MEMLOCK ") +
                                          (unlimited ? "unlimited" : std::to_string(ml.rlim_cur)) + ")"));
  } else {
    out.push_back(Fail("rt mlockall", "refused (RLIMIT_MEMLOCK " + std::to_string(ml.rlim_cur) + ")",
                       "add '<user> - memlock unlimited' to /etc/security/limits.conf"));
  }
  return out;
}

int PrintChecks(const std::vector<CheckResult>& checks) {
  int failures = 0;
  for (const CheckResult& c : checks) {
    std::printf("%s %s: %s\n", c.pass ? "PASS" : "FAIL", c.name.c_str(), c.detail.c_str());
    if (!c.pass) {
      std::printf("     fix: %s\n", c.fix.c_str());
      ++failures;
    }
  }
  std::printf("%d checks, %d failed\n", static_cast<int>(checks.size()), failures);
  return failures;
}

}  // namespace aclm::firmware
