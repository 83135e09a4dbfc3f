#pragma once
// LCM telemetry and commands (docs/firmware.md "LCM"). RT threads never touch LCM: they
// write fixed-size records into lock-free slots (latest-value triple buffers for states,
// timing and the plan summary; an SPSC ring for state-machine transitions, where every one
// counts), and the `telemetry` thread publishes them at a fixed rate with per-channel
// sequence numbers. A failed publish is counted and never stops control. The `command`
// thread receives goals and mode requests, validates them (command_validation.h), answers
// every one on ACLM_COMMAND_ACK, and hands accepted ones to the control side through SPSC
// rings.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "aclm/base/spsc_ring.h"
#include "aclm/base/triple_buffer.h"
#include "aclm/firmware/core/command_auth.h"
#include "aclm/firmware/core/command_validation.h"
#include "aclm/firmware/config/telemetry_config.h"
#include "aclm/firmware/core/safety.h"
#include "aclm/hal/types.h"

namespace lcm {
class LCM;
}

namespace aclm::firmware {

// Channel names (docs/firmware.md lists them with their types).
inline constexpr const char* kChannelRobotState = "ACLM_ROBOT_STATE_";  // + robot index
inline constexpr const char* kChannelPlan = "ACLM_PLAN";
inline constexpr const char* kChannelTiming = "ACLM_TIMING_";           // + loop id
inline constexpr const char* kChannelTransition = "ACLM_MODE_TRANSITION";
inline constexpr const char* kChannelFaults = "ACLM_FAULTS_";           // + loop id
inline constexpr const char* kChannelGoal = "ACLM_GOAL";
inline constexpr const char* kChannelModeRequest = "ACLM_MODE_REQUEST";
inline constexpr const char* kChannelAck = "ACLM_COMMAND_ACK";

// What a WBC thread publishes about its robot (trivially copyable).
struct RobotTelemetry {
  std::int64_t t_ns = 0;
  Mode mode = Mode::kBoot;
  hal::RobotState state{};
  std::array<double, 3> base_position{};
  std::array<double, 3> base_rpy{};
  std::array<double, 3> base_velocity{};
  std::array<double, 3> base_omega{};
  std::array<std::int8_t, hal::kFeet> contact{};
};

struct PlanTelemetry {
  std::int64_t t_ns = 0;
  std::int64_t plan_t0_ns = 0;
  std::int64_t state_ns = 0;
  std::int32_t solve_index = 0;
  std::int8_t robots = 0, admm_iterations = 0, sqp_iterations = 0, status = 0;
  double residual = 0, solve_ms = 0, critical_path_ms = 0;
  std::array<double, 3> payload_position{}, payload_rpy{}, goal_position{};
  double goal_yaw = 0;
};

struct LoopTelemetry {
  std::int64_t t_ns = 0;
  std::int64_t iterations = 0, overruns = 0;
  double period_us = 0, wake_latency_us_max = 0, compute_us_last = 0, compute_us_max = 0;
};

// Loop ids: wbc-i (0..7), mpc (16), and for the fault counters only can-i (18..25: robot i's
// CAN backend, fault_counters.h kCanLoopIdBase).
inline constexpr int kMaxLoops = 3 * hal::kMaxRobots + 2;

// One loop's fault counters (fault_counters.h; lcmt_fault_counters).
inline constexpr int kMaxFaultKinds = 16;
inline constexpr int kFaultCauseChars = 192;
struct FaultTelemetry {
  std::int64_t t_ns = 0;                                 // newest cycle counted
  std::int8_t kinds = 0;                                 // entries in use
  std::array<std::int64_t, kMaxFaultKinds> number{};     // occurrences per kind
  std::array<std::int64_t, kMaxFaultKinds> last_t_ns{-1, -1, -1, -1, -1, -1, -1, -1,
                                                     -1, -1, -1, -1, -1, -1, -1, -1};
  std::array<std::int32_t, kMaxFaultKinds> last_info{-1, -1, -1, -1, -1, -1, -1, -1,
                                                     -1, -1, -1, -1, -1, -1, -1, -1};
  std::int64_t last_cause_t_ns = -1;
  std::array<char, kFaultCauseChars> last_cause{};       // NUL-terminated
};

struct TelemetryCounters {
  std::atomic<std::uint64_t> published{0};
  std::atomic<std::uint64_t> publish_failures{0};
  std::atomic<std::uint64_t> commands_received{0};
  std::atomic<std::uint64_t> commands_refused{0};
  std::atomic<std::uint64_t> decode_failures{0};
  std::atomic<std::uint64_t> auth_failures{0};  // signed commands refused by CommandAuthenticator
  // Every command gets exactly one ack: accepted or refused (with its reason).
  std::atomic<std::uint64_t> acks_accepted{0};
  std::atomic<std::uint64_t> acks_refused{0};
};

// The slots between RT producers and the telemetry thread. Create once at start-up.
struct TelemetrySlots {
  std::array<base::TripleBuffer<RobotTelemetry>, hal::kMaxRobots> robot;
  base::TripleBuffer<PlanTelemetry> plan;
  std::array<base::TripleBuffer<LoopTelemetry>, kMaxLoops> loop;
  // Fault counters per loop (same ids as `loop`); the producer is that loop.
  std::array<base::TripleBuffer<FaultTelemetry>, kMaxLoops> faults;
  // The safety state machine's transition ring (TeamSafety::transitions()); its consumer is
  // the telemetry thread. May be null.
  base::SpscRing<Transition, 256>* transitions = nullptr;
  // Accepted commands, consumer: the MPC / safety side.
  base::SpscRing<GoalCommand, 16> goals;
  base::SpscRing<ModeCommand, 16> mode_requests;
  // An accepted stop, latched here as well as queued: a stop is never lost to a full ring.
  // The supervisor takes it with exchange(false).
  std::atomic<bool> stop_requested{false};
  // An accepted black-box request (lcmt_mode_request 7); the main thread takes it with
  // exchange(false) and writes the dump.
  std::atomic<bool> black_box_requested{false};
  // Whether the plan source acts on goals now (written by the control side): kGoalsUnsupported
  // (e.g. the reference source), kGoalsNotYet (no plan computed yet), kGoalsReady. A goal sent
  // while not ready is refused (CommandRefusal::kIgnored) instead of acked "accepted".
  std::atomic<int> goal_state{kGoalsNotYet};
  static constexpr int kGoalsUnsupported = -1;
  static constexpr int kGoalsNotYet = 0;
  static constexpr int kGoalsReady = 1;
};

// What the telemetry service is built with: the scenario's [telemetry] and [commands] tables
// as they are, and what the runtime adds.
struct TelemetryServiceOptions {
  TelemetryConfig telemetry;  // LCM URL (after --lcm-url) and publish rate
  // Authenticated commands (command_auth.h, docs/reliability.md): with a key file, signed
  // commands on ACLM_SIGNED_COMMAND are verified; without one they are refused.
  CommandConfig commands;
  int robots = 2;
  int loops = 0;  // loop slots in use (0..kMaxLoops)
  CommandLimits limits;  // limits.robots is replaced by `robots` (the team's size)
  // Movement commands (everything but stop) without a MAC are refused (--hal can, unless
  // --insecure-commands). A stop is accepted from anyone, signed or not.
  bool require_signed = false;
  // Publish only: no command channels, no key (robot I's part of a team in several processes
  // publishes its own robot's state, loop timing and fault counters; the team's one command
  // endpoint is the coordinator's part).
  bool publish_only = false;
};

// Owns the LCM instance and the two non-RT threads.
class TelemetryService {
 public:
  TelemetryService(const TelemetryServiceOptions& options, TelemetrySlots* slots);
  ~TelemetryService();
  TelemetryService(const TelemetryService&) = delete;
  TelemetryService& operator=(const TelemetryService&) = delete;

  // Opens LCM and starts `telemetry` and `command`. False (with *error) if LCM cannot open.
  bool Start(std::string* error);
  // What Start does before its threads: the key, both LCM instances, the command
  // subscriptions. Start calls it; a test or fuzz harness calls it alone and then feeds
  // HandleCommandBytes itself (tests/fuzz/telemetry_handlers_fuzz.cc).
  bool Open(std::string* error);
  // One raw message of a command channel (kChannelGoal, kChannelModeRequest,
  // kChannelSignedCommand) through its handler on the calling thread, as the command thread
  // does on receipt: decoded, validated, queued in the slots, acked. Needs Open; not while the
  // command thread runs. False for any other channel.
  bool HandleCommandBytes(const char* channel, const void* data, std::uint32_t size);
  void Stop();
  // Publishes everything fresh once (what the telemetry thread does each period). Public for
  // tests and for a final flush at shutdown.
  void PublishOnce(std::int64_t now_ns);
  // The payload yaw the goal validator compares against (written by the MPC side).
  void SetCurrentPayloadYaw(double yaw) { payload_yaw_.store(yaw, std::memory_order_relaxed); }

  const TelemetryCounters& counters() const { return counters_; }

 private:
  void TelemetryLoop();
  void CommandLoop();

  TelemetryServiceOptions config_;
  TelemetrySlots* slots_;
  std::unique_ptr<lcm::LCM> lcm_pub_;
  std::unique_ptr<lcm::LCM> lcm_sub_;
  std::thread telemetry_thread_;
  std::thread command_thread_;
  std::atomic<bool> running_{false};
  std::atomic<double> payload_yaw_{0.0};
  TelemetryCounters counters_;
  // Per-channel sequence numbers (telemetry thread only, except ack_seq_: command thread).
  std::array<std::int64_t, hal::kMaxRobots> robot_seq_{};
  std::array<std::int64_t, kMaxLoops> loop_seq_{};
  std::array<std::int64_t, kMaxLoops> fault_seq_{};
  std::int64_t plan_seq_ = 0, transition_seq_ = 0, ack_seq_ = 0;
  CommandValidator validator_;
  std::unique_ptr<CommandAuthenticator> auth_;  // null: no key file

  struct Handler;
  std::unique_ptr<Handler> handler_;
};

}  // namespace aclm::firmware
