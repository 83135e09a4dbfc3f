#pragma once
// The resource limits the RT threads need, as in force for this process: what aclm.service's
// LimitRTPRIO= and LimitMEMLOCK= give a non-root service user (docs/deployment.md). A limit
// counts as in force when the rlimit itself is enough, or when the process holds the
// capability that overrides it (CAP_SYS_NICE for SCHED_FIFO, CAP_IPC_LOCK for mlockall), as
// root usually does. Start-up code (`aclm doctor`), not RT.

#include <cstdint>
#include <vector>

#include "aclm/firmware/core/doctor.h"

namespace aclm::firmware {

struct RtLimits {
  std::uint64_t rtprio = 0;        // RLIMIT_RTPRIO soft limit (highest SCHED_FIFO priority)
  bool memlock_unlimited = false;  // RLIMIT_MEMLOCK soft limit is RLIM_INFINITY
  std::uint64_t memlock = 0;       // RLIMIT_MEMLOCK soft limit, bytes (when limited)
  bool cap_sys_nice = false;       // effective CAP_SYS_NICE
  bool cap_ipc_lock = false;       // effective CAP_IPC_LOCK
};

// getrlimit(RLIMIT_RTPRIO, RLIMIT_MEMLOCK) and CapEff from /proc/self/status.
RtLimits ReadRtLimits();

// Two checks, "rt limit RTPRIO" (RLIMIT_RTPRIO ≥ `priority`) and "rt limit MEMLOCK"
// (unlimited: mlockall locks the whole process, libraries and static workspaces included),
// each passing on the capability instead, with a fix naming the unit's setting.
std::vector<CheckResult> JudgeRtLimits(const RtLimits& limits, int priority);

// JudgeRtLimits(ReadRtLimits(), priority).
std::vector<CheckResult> CheckRtLimits(int priority);

}  // namespace aclm::firmware
