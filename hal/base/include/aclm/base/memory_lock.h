#pragma once
// mlockall and stack pre-faulting, so that page faults do not land on RT deadlines.

#include <cstddef>

#include "aclm/base/status.h"

namespace aclm::base {

// mlockall(MCL_CURRENT | MCL_FUTURE). kNotPermitted when RLIMIT_MEMLOCK/privilege refuses.
RtStatus LockAllMemory() noexcept;
// True if the process currently has its memory locked (reads /proc/self/status VmLck > 0).
bool MemoryIsLocked() noexcept;
// Touches `bytes` of the calling thread's stack so its pages are resident before the loop.
void PrefaultStack(std::size_t bytes) noexcept;

}  // namespace aclm::base
