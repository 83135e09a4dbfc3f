#pragma once
// Injectable time for the CAN backend and the emulator core. The backend reads the time at
// the start of a tick, computes each bus's reply deadline on this clock, and waits through
// WaitReadable — so tests can run the whole tick on simulated time (ManualCanClock), with the
// emulator pumped while the backend "waits", and never depend on wall-clock deadlines.

#include <atomic>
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

// Lockstep time for a backend on REAL sockets (`aclm run --hal can --clock sim`): NowNs is
// simulated time, moved forward by the runtime once per control period (AdvanceTo). While the
// backend waits for replies the simulated time stands still and the wait is a real poll of up
// to `grace_ns` of wall time; a reply that arrives within the grace is on time however slowly
// the machine delivers it (qemu, a loaded host). If nothing arrives within the grace, the
// simulated time jumps to the deadline and the backend sees a missing reply, as on hardware.
// So the period is simulated time, the frames still travel through the kernel to a real peer.
// A peer that stays silent through `absent_after_ns` of wall time in a row (graces that expired
// with nothing readable in between) is treated as absent: later waits jump at once until a
// frame arrives again — so a run (or a handshake) without any peer fails in bounded wall time.
// One instance per backend (its wait state is the calling thread's). RT: no allocation.
class LockstepCanClock final : public CanClock {
 public:
  LockstepCanClock(std::int64_t start_ns, std::int64_t grace_ns, std::int64_t absent_after_ns) noexcept
      : now_ns_(start_ns), grace_ns_(grace_ns), absent_after_ns_(absent_after_ns) {}

  std::int64_t NowNs() noexcept override { return now_ns_.load(std::memory_order_acquire); }
  bool WaitReadable(int epoll_fd, std::int64_t deadline_ns) noexcept override;
  // Moves the simulated time to t_ns; never backwards (a wait may have jumped past it).
  void AdvanceTo(std::int64_t t_ns) noexcept;
  // Waits that ended at the grace with nothing readable (each one a simulated jump).
  std::uint64_t grace_expiries() const noexcept { return grace_expiries_.load(std::memory_order_relaxed); }
  std::int64_t grace_ns() const noexcept { return grace_ns_; }

 private:
  std::atomic<std::int64_t> now_ns_;
  std::int64_t grace_ns_;
  std::int64_t absent_after_ns_;
  std::int64_t silent_wall_ns_ = 0;  // wall time of consecutive expired graces
  std::atomic<std::uint64_t> grace_expiries_{0};
};

}  // namespace aclm::hal::can
