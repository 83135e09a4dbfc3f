#pragma once
// Injectable time for the CAN backend and the emulator core. The backend reads the time at
// the start of a tick, computes each bus's reply deadline on this clock, and waits through
// WaitReadable — so tests can run the whole tick on simulated time (ManualCanClock), with the
// emulator pumped while the backend "waits", and never depend on wall-clock deadlines.

#include <cstdint>

namespace aclm::hal::can {

class CanClock {
 public:
  virtual ~CanClock() = default;
  virtual std::int64_t NowNs() noexcept = 0;
  // Waits until `epoll_fd` has a ready event or the clock reaches `deadline_ns`.
  // True if events are ready. RT: no allocation.
  virtual bool WaitReadable(int epoll_fd, std::int64_t deadline_ns) noexcept = 0;
};

// CLOCK_MONOTONIC; waits with ppoll on the epoll descriptor (ns resolution).
class MonotonicCanClock final : public CanClock {
 public:
  std::int64_t NowNs() noexcept override;
  bool WaitReadable(int epoll_fd, std::int64_t deadline_ns) noexcept override;
};

// Simulated time for deterministic tests. While the backend waits, the clock pumps its peer
// (e.g. the emulator core on the other ends of socket pairs); if nothing became readable,
// time jumps to the peer's next event or the deadline, whichever comes first.
class ManualCanClock final : public CanClock {
 public:
  class Peer {
   public:
    virtual ~Peer() = default;
    // Handles everything due at `now_ns`; returns the time of its next event (INT64_MAX: none).
    virtual std::int64_t Pump(std::int64_t now_ns) noexcept = 0;
  };

  explicit ManualCanClock(std::int64_t start_ns = 1'000'000'000) noexcept : now_ns_(start_ns) {}
  void set_peer(Peer* peer) noexcept { peer_ = peer; }
  void Advance(std::int64_t dt_ns) noexcept { now_ns_ += dt_ns; }
  void Set(std::int64_t now_ns) noexcept { now_ns_ = now_ns; }

  std::int64_t NowNs() noexcept override { return now_ns_; }
  bool WaitReadable(int epoll_fd, std::int64_t deadline_ns) noexcept override;

 private:
  std::int64_t now_ns_;
  Peer* peer_ = nullptr;
};

}  // namespace aclm::hal::can
