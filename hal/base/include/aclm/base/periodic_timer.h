#pragma once
// Absolute-time periodic wait on CLOCK_MONOTONIC (clock_nanosleep with TIMER_ABSTIME).
// An iteration that runs past one or more deadlines counts them as overruns and the next
// deadline moves to the first one still in the future: missed periods are skipped, never
// caught up in a burst.

#include <cstdint>
#include <ctime>

#include "aclm/base/status.h"

namespace aclm::base {

constexpr std::int64_t kNanosPerSecond = 1'000'000'000;

inline std::int64_t ToNanos(const timespec& t) noexcept {
  return static_cast<std::int64_t>(t.tv_sec) * kNanosPerSecond + t.tv_nsec;
}
inline timespec FromNanos(std::int64_t ns) noexcept {
  timespec t{};
  t.tv_sec = static_cast<time_t>(ns / kNanosPerSecond);
  t.tv_nsec = static_cast<long>(ns % kNanosPerSecond);
  return t;
}
std::int64_t MonotonicNowNs() noexcept;
std::int64_t ThreadCpuNowNs() noexcept;  // CLOCK_THREAD_CPUTIME_ID

// The deadline arithmetic, pure so it can be tested without a clock.
struct DeadlineStep {
  std::int64_t next_deadline_ns;  // the next deadline to sleep until (> now_ns)
  std::int64_t missed;            // deadlines that passed while the iteration ran
};
// `deadline_ns` is the deadline the loop just woke for; `now_ns` the time the iteration ended.
DeadlineStep AdvanceDeadline(std::int64_t deadline_ns, std::int64_t now_ns,
                             std::int64_t period_ns) noexcept;

class PeriodicTimer {
 public:
  explicit PeriodicTimer(std::int64_t period_ns) noexcept : period_ns_(period_ns) {}

  // The first deadline is one period from now.
  void Start() noexcept;
  // Sleeps until the next deadline. Records wake-up latency (actual wake − deadline) and
  // counts overruns. Returns kInterrupted only if a signal interrupted the sleep.
  RtStatus WaitNext() noexcept;

  std::int64_t period_ns() const noexcept { return period_ns_; }
  std::int64_t deadline_ns() const noexcept { return deadline_ns_; }  // last deadline woken for
  std::int64_t overruns() const noexcept { return overruns_; }
  std::int64_t iterations() const noexcept { return iterations_; }
  std::int64_t last_wake_latency_ns() const noexcept { return last_latency_ns_; }

 private:
  std::int64_t period_ns_;
  std::int64_t deadline_ns_ = 0;
  std::int64_t overruns_ = 0;
  std::int64_t iterations_ = 0;
  std::int64_t last_latency_ns_ = 0;
};

}  // namespace aclm::base
