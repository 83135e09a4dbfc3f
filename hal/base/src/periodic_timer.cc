#include "aclm/base/periodic_timer.h"

#include <cerrno>

namespace aclm::base {

std::int64_t MonotonicNowNs() noexcept {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return ToNanos(t);
}

std::int64_t ThreadCpuNowNs() noexcept {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return ToNanos(t);
}

DeadlineStep AdvanceDeadline(std::int64_t deadline_ns, std::int64_t now_ns,
                             std::int64_t period_ns) noexcept {
  std::int64_t next = deadline_ns + period_ns;
  if (next > now_ns) return {next, 0};
  // The iteration ran past `next` (and maybe more): skip to the first future deadline on
  // the same grid, counting each skipped one.
  const std::int64_t missed = (now_ns - next) / period_ns + 1;
  next += missed * period_ns;
  return {next, missed};
}

void PeriodicTimer::Start() noexcept {
  deadline_ns_ = MonotonicNowNs();
  overruns_ = 0;
  iterations_ = 0;
  last_latency_ns_ = 0;
}

RtStatus PeriodicTimer::WaitNext() noexcept {
  const DeadlineStep step = AdvanceDeadline(deadline_ns_, MonotonicNowNs(), period_ns_);
  overruns_ += step.missed;
  deadline_ns_ = step.next_deadline_ns;
  const timespec target = FromNanos(deadline_ns_);
  int r;
  do {
    r = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &target, nullptr);
  } while (r == EINTR);
  last_latency_ns_ = MonotonicNowNs() - deadline_ns_;
  ++iterations_;
  return r == 0 ? RtStatus::kOk : RtStatus::kSystemError;
}

}  // namespace aclm::base
