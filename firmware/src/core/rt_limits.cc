#include "aclm/firmware/core/rt_limits.h"

#include <sys/resource.h>

#include <fstream>
#include <string>

namespace aclm::firmware {

namespace {

constexpr int kCapIpcLock = 14;  // linux/capability.h
constexpr int kCapSysNice = 23;

std::uint64_t EffectiveCapabilities() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("CapEff:", 0) == 0) return std::stoull(line.substr(7), nullptr, 16);
  }
  return 0;
}

}  // namespace

RtLimits ReadRtLimits() {
  RtLimits l;
  rlimit rt{};
  if (getrlimit(RLIMIT_RTPRIO, &rt) == 0) l.rtprio = rt.rlim_cur == RLIM_INFINITY ? 99 : rt.rlim_cur;
  rlimit ml{};
  if (getrlimit(RLIMIT_MEMLOCK, &ml) == 0) {
    l.memlock_unlimited = ml.rlim_cur == RLIM_INFINITY;
    l.memlock = l.memlock_unlimited ? 0 : ml.rlim_cur;
  }
  const std::uint64_t caps = EffectiveCapabilities();
  l.cap_sys_nice = ((caps >> kCapSysNice) & 1U) != 0;
  l.cap_ipc_lock = ((caps >> kCapIpcLock) & 1U) != 0;
  return l;
}

std::vector<CheckResult> JudgeRtLimits(const RtLimits& l, int priority) {
  std::vector<CheckResult> out;
  const std::string rt = "RLIMIT_RTPRIO " + std::to_string(l.rtprio);
  if (l.rtprio >= static_cast<std::uint64_t>(priority)) {
    out.push_back({"rt limit RTPRIO", true, rt + " ≥ " + std::to_string(priority), ""});
  } else if (l.cap_sys_nice) {
    out.push_back({"rt limit RTPRIO", true,
                   rt + " < " + std::to_string(priority) + ", but CAP_SYS_NICE overrides it", ""});
  } else {
    out.push_back({"rt limit RTPRIO", false,
                   rt + " < " + std::to_string(priority) + " and no CAP_SYS_NICE: SCHED_FIFO refused",
                   "the service: aclm.service sets LimitRTPRIO=95; by hand: '<user> - rtprio 95' in "
                   "/etc/security/limits.conf, or run as root"});
  }
  const std::string ml =
      "RLIMIT_MEMLOCK " + (l.memlock_unlimited ? std::string("unlimited") : std::to_string(l.memlock) + " bytes");
  if (l.memlock_unlimited) {
    out.push_back({"rt limit MEMLOCK", true, ml, ""});
  } else if (l.cap_ipc_lock) {
    out.push_back({"rt limit MEMLOCK", true, ml + ", but CAP_IPC_LOCK overrides it", ""});
  } else {
    out.push_back({"rt limit MEMLOCK", false,
                   ml + " and no CAP_IPC_LOCK: mlockall of the whole process fails",
                   "the service: aclm.service sets LimitMEMLOCK=infinity; by hand: '<user> - memlock "
                   "unlimited' in /etc/security/limits.conf, or run as root"});
  }
  return out;
}

std::vector<CheckResult> CheckRtLimits(int priority) { return JudgeRtLimits(ReadRtLimits(), priority); }

}  // namespace aclm::firmware
