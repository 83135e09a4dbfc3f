#pragma once
// The team supervisor of the runtime (docs/runtime.md): once per control period, in one
// thread (the stepper with the simulated HAL or the CAN lockstep; wbc-0 with the CAN HAL on
// the wall clock), it reads every robot's safety inputs and the plan's age, decides the
// operator request (the stop sequence on SIGINT/SIGTERM, LCM mode requests, the latched
// operator stop, the automatic sequencer), steps the safety state machine (TeamSafety) and
// hands every robot its mode. It owns the state machine, the arbiter and the stop sequence.
//
// Hand-offs (SupervisorLinks, all set up before the loops start):
//   robot i → supervisor: RobotSafetyInputs (triple buffer written by wbc-i)
//   supervisor → robot i: its mode (atomic byte) and a HAL-reset request (atomic flag)
//   plan writer → supervisor: the newest published plan's stamp (atomic, −1: none)
//   mpc → supervisor: consecutive MPC overruns (atomic)
//   command thread → supervisor: TelemetrySlots::mode_requests, stop_requested
//   signal handlers → supervisor: the stop and release flags
//   supervisor → telemetry / run log: every transition (two SPSC rings)
// Step is an RT entry point: no allocation, no lock, no throw.

#include <atomic>
#include <cstdint>

#include "aclm/base/spsc_ring.h"
#include "aclm/base/triple_buffer.h"
#include "aclm/firmware/core/operator_requests.h"
#include "aclm/firmware/runtime/black_box.h"
#include "aclm/firmware/runtime/run_log.h"
#include "aclm/firmware/core/safety.h"
#include "aclm/firmware/core/telemetry.h"

namespace aclm::firmware {

struct TeamSupervisorConfig {
  int robots = 0;
  SafetyConfig safety;                  // the scenario's [safety] thresholds
  RequestArbiterSettings requests;      // --no-auto, --auto-rearm
  bool stop_on_fault = false;           // RunOptions::stop_on_fault
  double shutdown_damping_s = 0.2;      // damping after a stop before the loops end
};

using TelemetryTransitionRing = base::SpscRing<Transition, 256>;

struct SupervisorRobotLink {
  base::TripleBuffer<RobotSafetyInputs>* safety_in = nullptr;
  std::atomic<std::uint8_t>* mode_out = nullptr;
  std::atomic<bool>* hal_reset_out = nullptr;
};

struct SupervisorLinks {
  std::array<SupervisorRobotLink, hal::kMaxRobots> robot{};
  const std::atomic<std::int64_t>* plan_stamp_ns = nullptr;
  const std::atomic<int>* mpc_consecutive_overruns = nullptr;
  // mpc → supervisor: the robot silent on the ADMM link (−1: none) and for how long (ns);
  // null without a link.
  const std::atomic<int>* link_silent_robot = nullptr;
  const std::atomic<std::int64_t>* link_silent_ns = nullptr;
  double link_silence_limit = 0.0;  // s, for the reason text
  // mpc → supervisor: the robot whose link is degraded (−1: none), its miss share (‰).
  const std::atomic<int>* link_degraded_robot = nullptr;
  const std::atomic<int>* link_miss_permille = nullptr;
  double link_miss_limit = 0.0;  // for the reason text
  TelemetrySlots* slots = nullptr;
  const std::atomic<int>* stop_signal = nullptr;  // ≠ 0: SIGINT/SIGTERM seen
  std::atomic<int>* release_signal = nullptr;     // ≠ 0: SIGUSR1 (consumed here)
  TransitionLogRing* log_transitions = nullptr;
  BlackBox* black_box = nullptr;  // a transition to fault triggers a dump (main writes it)
};

class TeamSupervisor {
 public:
  TeamSupervisor(const TeamSupervisorConfig& config, const SupervisorLinks& links) noexcept;
  TeamSupervisor(const TeamSupervisor&) = delete;
  TeamSupervisor& operator=(const TeamSupervisor&) = delete;

  // One control period at run time `now_ns`. RT entry point.
  void Step(std::int64_t now_ns) noexcept;
  // The run's end by duration (wall-clock CAN: wbc-0 calls it): ends the loops at `now_ns`
  // unless a stop sequence is already under way (it ends them itself). Supervisor thread.
  void EndByDuration(std::int64_t now_ns) noexcept {
    if (stop_requested_ns_ < 0) stop_at_ns_.store(now_ns, std::memory_order_release);
  }

  // Supervisor thread (and main after the join).
  bool stop_requested() const noexcept { return stop_requested_ns_ >= 0; }
  bool stopped_on_fault() const noexcept { return stopped_on_fault_; }
  const TeamSafety& safety() const noexcept { return safety_; }
  const RequestArbiter& requests() const noexcept { return arbiter_; }  // its counters: any thread
  // Any thread: the run time at which the loops end (−1: not yet).
  std::int64_t stop_at_ns() const noexcept { return stop_at_ns_.load(std::memory_order_acquire); }
  // Any thread: the stop sequence began (signal, stop on fault).
  bool stopping() const noexcept { return stopping_.load(std::memory_order_acquire); }
  // The telemetry thread's transition ring (TelemetrySlots::transitions points here).
  TelemetryTransitionRing* telemetry_transitions() noexcept { return &telemetry_transitions_; }

 private:
  TeamSupervisorConfig config_;
  SupervisorLinks links_;
  TeamSafety safety_;
  RequestArbiter arbiter_;
  TelemetryTransitionRing telemetry_transitions_;
  std::int64_t stop_requested_ns_ = -1;
  bool stopped_on_fault_ = false;
  std::atomic<bool> stopping_{false};
  std::atomic<std::int64_t> stop_at_ns_{-1};
};

}  // namespace aclm::firmware
