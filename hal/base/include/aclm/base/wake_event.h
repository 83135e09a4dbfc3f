#pragma once
// Blocking hand-off for idle workers on Linux futexes: no spinning, no locks, no
// allocation. A worker that has nothing to do sleeps in the kernel until the coordinator
// signals; so the pool behaves when workers outnumber cores. The futexes are shared ones, so
// these objects also work between processes when they live in a shared mapping.

#include <atomic>
#include <cstdint>
#include <ctime>

#include "aclm/base/status.h"

namespace aclm::base {

// Sleeps while *word == expected (or until the absolute CLOCK_MONOTONIC deadline, if given).
// Spurious wake-ups are possible: callers re-check their condition.
RtStatus FutexWait(std::atomic<std::uint32_t>* word, std::uint32_t expected,
                   const timespec* abs_deadline_monotonic = nullptr) noexcept;
void FutexWakeAll(std::atomic<std::uint32_t>* word) noexcept;

// A generation counter: Signal() starts a new generation and wakes every waiter;
// WaitForChange(seen) returns once the generation differs from `seen`.
class WakeEvent {
 public:
  std::uint32_t generation() const noexcept { return gen_.load(std::memory_order_acquire); }
  void Signal() noexcept {
    gen_.fetch_add(1, std::memory_order_acq_rel);
    FutexWakeAll(&gen_);
  }
  RtStatus WaitForChange(std::uint32_t seen, const timespec* abs_deadline = nullptr) noexcept {
    while (gen_.load(std::memory_order_acquire) == seen) {
      const RtStatus s = FutexWait(&gen_, seen, abs_deadline);
      if (s == RtStatus::kTimeout) return s;
    }
    return RtStatus::kOk;
  }

 private:
  std::atomic<std::uint32_t> gen_{0};
};

// Countdown the coordinator waits on: Reset(n) before handing out n jobs, each worker calls
// Arrive() when done, Wait() returns when all have arrived.
class CompletionCounter {
 public:
  void Reset(std::uint32_t n) noexcept { remaining_.store(n, std::memory_order_release); }
  void Arrive() noexcept {
    if (remaining_.fetch_sub(1, std::memory_order_acq_rel) == 1) FutexWakeAll(&remaining_);
  }
  RtStatus Wait(const timespec* abs_deadline = nullptr) noexcept {
    for (;;) {
      const std::uint32_t r = remaining_.load(std::memory_order_acquire);
      if (r == 0) return RtStatus::kOk;
      if (FutexWait(&remaining_, r, abs_deadline) == RtStatus::kTimeout &&
          remaining_.load(std::memory_order_acquire) != 0) {
        return RtStatus::kTimeout;
      }
    }
  }
  std::uint32_t remaining() const noexcept { return remaining_.load(std::memory_order_acquire); }

 private:
  std::atomic<std::uint32_t> remaining_{0};
};

}  // namespace aclm::base
