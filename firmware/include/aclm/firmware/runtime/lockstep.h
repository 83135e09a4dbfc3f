#pragma once
// The deadline of a lockstep wait (docs/runtime.md): --clock sim waits between the loops are
// futex waits bounded in wall time (RunOptions::lockstep_timeout_s from now); a loop that does
// not answer by then is hung, and the wait ends in ACLM_DEMAND (the safe stop: damping on
// CAN) instead of blocking forever. No allocation.

#include <time.h>

#include <algorithm>
#include <cstdint>

namespace aclm::firmware {

inline timespec LockstepDeadline(double timeout_s) noexcept {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  const double s = std::clamp(timeout_s, 0.001, 1e6);
  const auto whole = static_cast<std::int64_t>(s);
  t.tv_sec += static_cast<time_t>(whole);
  t.tv_nsec += static_cast<long>((s - static_cast<double>(whole)) * 1e9);
  if (t.tv_nsec >= 1'000'000'000L) {
    t.tv_nsec -= 1'000'000'000L;
    ++t.tv_sec;
  }
  return t;
}

}  // namespace aclm::firmware
