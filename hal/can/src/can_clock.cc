#include "aclm/hal/can/can_clock.h"

#include <poll.h>
#include <time.h>

#include <cerrno>
#include <cstdint>
#include <limits>

namespace aclm::hal::can {

namespace {

// Non-blocking readiness check of an epoll descriptor (it is readable when events wait).
bool ReadyNow(int epoll_fd) noexcept {
  pollfd p{epoll_fd, POLLIN, 0};
  const timespec zero{0, 0};
  return ppoll(&p, 1, &zero, nullptr) > 0 && (p.revents & POLLIN) != 0;
}

}  // namespace

std::int64_t MonotonicCanClock::NowNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

bool MonotonicCanClock::WaitReadable(int epoll_fd, std::int64_t deadline_ns) noexcept {
  for (;;) {
    const std::int64_t left = deadline_ns - NowNs();
    if (left <= 0) return ReadyNow(epoll_fd);
    pollfd p{epoll_fd, POLLIN, 0};
    const timespec ts{static_cast<time_t>(left / 1'000'000'000), static_cast<long>(left % 1'000'000'000)};
    const int r = ppoll(&p, 1, &ts, nullptr);
    if (r > 0) return (p.revents & POLLIN) != 0;
    if (r == 0) return false;
    if (errno != EINTR) return false;
  }
}

bool ManualCanClock::WaitReadable(int epoll_fd, std::int64_t deadline_ns) noexcept {
  for (;;) {
    const std::int64_t next = peer_ != nullptr ? peer_->Pump(now_ns_) : std::numeric_limits<std::int64_t>::max();
    if (ReadyNow(epoll_fd)) return true;
    if (now_ns_ >= deadline_ns) return false;
    std::int64_t to = next < deadline_ns ? next : deadline_ns;
    if (to <= now_ns_) to = now_ns_ + 1;
    now_ns_ = to;
  }
}

bool LockstepCanClock::WaitReadable(int epoll_fd, std::int64_t deadline_ns) noexcept {
  if (ReadyNow(epoll_fd)) {
    silent_wall_ns_ = 0;
    return true;
  }
  if (NowNs() >= deadline_ns) return false;
  if (silent_wall_ns_ < absent_after_ns_) {
    // Real wait of up to the grace (CLOCK_MONOTONIC), simulated time standing still.
    MonotonicCanClock real;
    const std::int64_t t0 = real.NowNs();
    if (real.WaitReadable(epoll_fd, t0 + grace_ns_)) {
      silent_wall_ns_ = 0;
      return true;
    }
    silent_wall_ns_ += real.NowNs() - t0;
    grace_expiries_.fetch_add(1, std::memory_order_relaxed);
  }
  AdvanceTo(deadline_ns);
  return false;
}

void LockstepCanClock::AdvanceTo(std::int64_t t_ns) noexcept {
  std::int64_t cur = now_ns_.load(std::memory_order_acquire);
  while (t_ns > cur && !now_ns_.compare_exchange_weak(cur, t_ns, std::memory_order_acq_rel)) {
  }
}

}  // namespace aclm::hal::can
