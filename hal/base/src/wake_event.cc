#include "aclm/base/wake_event.h"

#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>

namespace aclm::base {

RtStatus FutexWait(std::atomic<std::uint32_t>* word, std::uint32_t expected,
                   const timespec* abs_deadline_monotonic) noexcept {
  // FUTEX_WAIT_BITSET takes an absolute CLOCK_MONOTONIC deadline (FUTEX_WAIT a relative one).
  // Not FUTEX_PRIVATE_FLAG: the word may sit in a mapping shared between processes (the
  // runtime's team bus, firmware/runtime/team_bus.h), where a private futex never wakes the
  // other process. The shared form costs a page lookup per call, nothing measurable at 500 Hz.
  const long r = ::syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(word),
                           FUTEX_WAIT_BITSET, expected,
                           abs_deadline_monotonic, nullptr, FUTEX_BITSET_MATCH_ANY);
  if (r == 0) return RtStatus::kOk;
  switch (errno) {
    case EAGAIN: return RtStatus::kOk;  // value already changed
    case EINTR: return RtStatus::kInterrupted;
    case ETIMEDOUT: return RtStatus::kTimeout;
    default: return RtStatus::kSystemError;
  }
}

void FutexWakeAll(std::atomic<std::uint32_t>* word) noexcept {
  ::syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(word), FUTEX_WAKE,
            0x7fffffff, nullptr, nullptr, 0);
}

}  // namespace aclm::base
