#pragma once
// The ADMM iterates as messages (docs/deployment.md "ADMM between computers"). Per ADMM
// iteration two messages cross between the coordinator (payload subproblem, consensus, duals)
// and every robot i:
//
//   coordinator → robot i   the coupling: the payload's iterate as poses (position, ZYX angles;
//                           k = 0..N) — all robot i reads of it: its handle poses — the
//                           target −(ū_i[k] + w_i[k]) (k < N), and the window it belongs to:
//                           its start t (gait clock) and mode (WindowMode)
//   robot i → coordinator   robot i's iterate: base position and ZYX angles (k = 0..N), the
//                           wrench on its handle u_h[k] (k < N) and its SQP status
//
// A solve starts at iteration −1 with no message to the robots: at the period's start every
// robot opens the window on its own clock (team time) — shifts its own warm start and latest
// coupling, refills its own node contexts from its own measured state (admm_robot.h) — and
// sends its warm-started iterate. Each side reads only what it received; a message that does
// not arrive before the iteration's deadline is replaced by the sender's previous one (the
// receiver keeps it, shifted with the windows since). AdmmTeam without a link copies every
// message in place (one process, nothing lost): that is the same code path, so a lossless
// link gives bit-identical plans (tested).
//
// The layouts are flat arrays of doubles, so that planning/ knows no wire format; the
// firmware's links (firmware/plan/network_link.h) put them into LCM messages.

#include <cstdint>

namespace aclm::planning {

struct IterateStamp {
  std::int64_t solve = 0;      // the AdmmTeam's solve index, from 1
  std::int32_t iteration = 0;  // ADMM iteration within the solve, from 0; −1: the warm start
  std::int32_t robot = 0;
};

enum class LinkDirection : std::int32_t { kToRobot = 0, kToCoordinator = 1 };
constexpr const char* ToString(LinkDirection d) {
  return d == LinkDirection::kToRobot ? "to robot" : "to coordinator";
}

// How a robot opens the window a coupling announces (admm_robot.h).
enum class WindowMode : std::int32_t {
  kFixed = 0,    // the contexts are the caller's (tests, benches solving one fixed window)
  kShift = 1,    // shift the warm start by the time since the last window, refill, project
  kRestart = 2,  // refill, the references as primal guess (first window, after a reset)
};

// Values per message for a horizon of N nodes.
template <int N>
inline constexpr int kCouplingValues = 6 * (N + 1) + 6 * N + 2;
template <int N>
inline constexpr int kIterateValues = 6 * (N + 1) + 6 * N + 1;
// Offsets inside them.
template <int N>
inline constexpr int kCouplingTargetOffset = 6 * (N + 1);
template <int N>
inline constexpr int kCouplingWindowOffset = 6 * (N + 1) + 6 * N;  // t, then WindowMode
template <int N>
inline constexpr int kIterateWrenchOffset = 6 * (N + 1);
template <int N>
inline constexpr int kIterateStatusOffset = 6 * (N + 1) + 6 * N;

// The transport between the coordinator and the robots. Threads: Send(kToRobot) and
// Receive(kToCoordinator) run on the coordinator's thread, Send(kToCoordinator, i) and
// Receive(kToRobot, i) on robot i's worker (or process); in one process the worker pool's
// wake and completion order every pair, so a channel needs no lock. Both are RT entry points:
// no allocation, lock or throw.
class AdmmLink {
 public:
  virtual ~AdmmLink() = default;
  // Hands one message to the transport.
  virtual void Send(LinkDirection d, const IterateStamp& s, const double* values, int count) noexcept = 0;
  // The message stamped exactly `s`, when it arrived before the iteration's deadline: written
  // to `values`, true. Otherwise false and `values` untouched (lost, late, or only stale or
  // duplicate copies arrived; the link counts which).
  virtual bool Receive(LinkDirection d, const IterateStamp& s, double* values, int count) noexcept = 0;
};

}  // namespace aclm::planning
