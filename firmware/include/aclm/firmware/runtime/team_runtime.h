#pragma once
// The team runtime (docs/firmware.md): the whole team in one process — one `wbc-<i>` thread
// per robot (500 Hz: HAL read → estimate → WBC → HAL write, or the safety state machine's
// command when the WBC does not run), the `mpc` thread filling the time-stamped plan (a
// PlanSource), the `stepper` thread of the simulated HAL, and the non-RT `telemetry` and
// `command` threads of TelemetryService. Every workspace is created before the loops start;
// after start-up no RT thread allocates, locks or blocks except in its periodic wait, its HAL
// I/O and the lockstep/worker hand-off (futex).
//
//   --clock sim   lockstep: simulated time advances only when every loop has finished its
//                 step; the MPC's compute latency is modelled as the scenario's mpc.latency
//                 (the plan computed from the state at t becomes visible at t + latency).
//                 Deterministic for a seed.
//   --clock wall  absolute-time periodic loops (PeriodicTimer); overruns counted.
//
// --hal can drives every robot of the scenario, each on its own buses (RunOptions::can_config,
// can_interfaces). With --clock sim the CAN backends run on a lockstep clock
// (hal::can::LockstepCanClock): the control period is simulated time, the frames still go
// through the kernel to the motor drivers (or the emulator), and the `stepper` thread advances
// the time once every robot has sent its commands.
//
// Start-up and teardown allocate and print; RunTeam is not re-entrant (one run per process
// at a time: it owns the SIGINT/SIGTERM handlers while it runs).

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "aclm/firmware/plan/network_link.h"
#include "aclm/firmware/runtime/latency_histogram.h"
#include "aclm/firmware/runtime/obstacle_report.h"
#include "aclm/firmware/runtime/run_series.h"
#include "aclm/firmware/runtime/runtime_role.h"
#include "aclm/firmware/core/safety.h"
#include "aclm/hal/types.h"

namespace aclm::firmware {

// Exit codes of RunTeam (and `aclm run-team` / `aclm profile`).
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;      // set-up failed (config, model, HAL, simulator)
inline constexpr int kExitUsage = 2;        // bad option value
inline constexpr int kExitRtRefused = 3;    // --hal can and a requested RT setting was refused
inline constexpr int kExitRobotFault = 4;   // the run ended with a robot in the fault state

// Test instrumentation: called on every RT thread (wbc-i, mpc, stepper) after its set-up and
// before its loop, and again after the loop, on the same thread. `thread` numbers the RT
// threads in the --cpus order (wbc-0 … wbc-R−1, mpc, stepper).
struct RuntimeHooks {
  void (*rt_thread_started)(void* ctx, int thread) = nullptr;
  void (*rt_thread_finished)(void* ctx, int thread) = nullptr;
  // Called on every RT thread right after it counted itself ready (the gate may open, and the
  // other threads run, while it is here): a test delays a thread there.
  void (*rt_thread_ready)(void* ctx, int thread) = nullptr;
  void* ctx = nullptr;
  // Drill: creating RT thread number N (the order above) fails as std::thread does when the
  // system refuses a thread (std::system_error); −1: never.
  int fail_thread_creation = -1;
  // Drill (--clock sim): from this run time on the mpc thread never finishes its solve
  // (a hung loop); < 0: never.
  double stall_mpc_after_s = -1.0;
  // Drill (--clock sim): from this run time on the last robot's wbc thread never finishes
  // its cycle (a hung loop: the stepper waits for its command); < 0: never.
  double stall_wbc_after_s = -1.0;
  // Called on the main thread at the set-up steps "plan source" (the plan source exists),
  // "motors active" (every HAL activated) and "go" (the RT loops are released), in the
  // order they happen.
  void (*setup_step)(void* ctx, const char* step) = nullptr;
};

struct RunOptions {
  std::string hal = "sim";                        // sim | can
  std::string scenario = "two-robots-flat-box";   // scenario name (config search path)
  std::string config_file;                        // --config FILE: a scenario file instead
  std::vector<std::string> config_dirs;           // searched before the default places
  double duration = 0.0;                          // s; 0: the scenario's duration
  std::string planner = "mpc";                    // mpc (distributed ADMM) | reference (simple, no payload model)
  // The reference plan source's program: auto (the scenario's) | stand | trot | walk
  // (plan/reference_motion.h); only "auto" where the distributed MPC plans.
  std::string motion = "auto";
  std::string clock = "sim";                      // sim | wall
  bool rt = false;                                // SCHED_FIFO for the RT threads
  std::string cpus;                               // CPU list, assigned in the --cpus order
  bool allow_non_rt = false;                      // --hal can: run even if RT was refused
  bool ground_truth = false;                      // sim: the WBC uses the simulator's base state
  std::string log;                                // CSV, one row per WBC cycle
  std::string render;                             // PNG of the final state (sim)
  std::string plot;                               // PNG plot of the --log CSV (python3-matplotlib)
  // The black box (runtime/black_box.h): where its dumps go ("" → the recorder is off with
  // --hal sim; --hal can writes aclm-blackbox.bin in the working directory).
  std::string black_box;
  // The caller's own output (aclm profile --json): checked writable, with --log/--render/
  // --plot, before any motor is activated (docs/reliability.md); written by the caller.
  std::string json;
  std::uint64_t seed = 1;                         // sensor-noise seed of the simulator
  double noise = 0.0;                             // scale of the simulator's sensor noise (0: none)
  std::string lcm_url;                            // "" → the scenario's [telemetry] lcm_url
  bool telemetry = true;                          // start TelemetryService (LCM)
  // config/can/<name>.toml or a path; "a,b,…" gives one per robot (scenario order). One config
  // for several robots: robot i's interface names <prefix><n> become <prefix><n + i·B> (B: the
  // map's bus count), so can0..can6 serve robot 0 and can7..can13 robot 1.
  std::string can_config = "b1-z1";
  // "can0,can1,…" overriding the maps' names: every robot's buses in order (robot 0's, then
  // robot 1's, …). No interface may serve two robots.
  std::string can_interfaces;
  bool quiet = false;                             // no progress lines
  bool auto_carry = true;                         // sequence the team boot → … → carry itself
  // After a fault (and an operator reset), sequence the team back to carry by itself. Off:
  // a reset brings the robot to damping, and stand/carry need an operator request.
  bool auto_rearm = false;
  // --hal can: accept movement commands without a MAC (command_policy.h; printed loudly).
  bool insecure_commands = false;
  // Drill: the MPC stops publishing plans after this many seconds of run time (< 0: never).
  double mpc_stop_after = -1.0;
  // Drill: from this run time on, robot 0's WBC output carries a NaN (< 0: never).
  double nan_drill_at = -1.0;
  // Drill (sim HAL): robot 0's simulated drivers latch a fault at this run time, as the CAN
  // fault ladder does; only an operator reset (RobotHal::ResetFault) clears it (< 0: never).
  double hal_fault_drill_at = -1.0;
  // Drills (tests): every solve from this run time on gets a NaN mid-plan; robot 0's
  // observed hand position is NaN for 0.1 s from this run time (< 0: never).
  double plan_nan_drill_at = -1.0;
  double observe_nan_drill_at = -1.0;
  // After SIGINT/SIGTERM (or the end of a stop): damping for this long before deactivating.
  double shutdown_damping_s = 0.2;
  // --clock sim: a lockstep wait for another loop longer than this (wall time) means a hung
  // loop: the run ends through ACLM_DEMAND (the safe stop) instead of waiting forever.
  double lockstep_timeout_s = 30.0;
  bool print_histograms = false;                  // text histograms in the summary (profile)
  // Sim with --log: fill RunResult::series from the logged rows (experiment terrains).
  bool record_series = false;
  // Sim: measure clearance and contacts of every robot and the payload to the scene's obstacle
  // cylinders after every physics step, and the MPC's CBF activity (RunResult::obstacles).
  bool monitor_obstacles = false;
  // End the run (the stop sequence: damping, then the loops end) once any robot faults.
  bool stop_on_fault = false;
  // Payload overrides (aclm run --payload-mass, --model-error-mass, --model-error-inertia;
  // aclm experiment robustness). NaN: the files' values. payload_mass is the TRUE mass (kg)
  // that the simulator carries; the payload file's inertia is scaled by the same ratio (a
  // denser body of the same shape). The model errors replace the scenario's [model_error].
  double payload_mass = std::numeric_limits<double>::quiet_NaN();
  double model_error_mass = std::numeric_limits<double>::quiet_NaN();
  double model_error_inertia = std::numeric_limits<double>::quiet_NaN();
  // aclm run --wrench-mode: full | force | torque_x replaces the scenario's [wrench] mode
  // ("": the scenario's).
  std::string wrench_mode;
  // aclm run --identify-payload: identify the payload online and plan with the estimate
  // (sets the scenario's [identification] enabled; docs/estimation.md).
  bool identify_payload = false;
  // aclm run --link, --link-*: overrides of the scenario's [link] table (config/link_config.h;
  // "", NaN, −1: the scenario's). A fault option without --link selects transport "lcm".
  std::string link_transport;    // in_process | lcm
  double link_loss = std::numeric_limits<double>::quiet_NaN();
  double link_duplicate = std::numeric_limits<double>::quiet_NaN();
  double link_deadline_ms = std::numeric_limits<double>::quiet_NaN();
  std::string link_delay_ms;     // "MAX" or "MIN:MAX", ms
  std::string link_partition;    // "ROBOT:FROM:TO", s of run time
  std::int64_t link_seed = -1;
  // The team in several processes on one host (docs/runtime.md, team_bus.h): which part of
  // the team this process runs (`aclm sim-serve`, `aclm coordinate`, `aclm run --robot I`,
  // started together by `aclm launch`) and the name of the team bus they share. kTeam: the
  // whole team in this process (aclm run), no bus name.
  RuntimeRole part = RuntimeRole::kTeam;
  int robot = -1;                // part kRobot: which robot
  std::string bus;               // /dev/shm name of the team bus (aclm launch creates it)
  // --mirror-ports (aclm launch, --clock wall): the coordinator's part keeps robot i's ports
  // (runtime/port_mirror.h: window, receipt, plan header, observation, safety inputs, mode,
  // HAL reset, black-box trigger, progress) on a bus in its own heap, mirrored to each robot's
  // part over UDP multicast, instead of reading and writing them in the shared mapping.
  bool mirror_ports = false;
  // --team-ttl N: the multicast TTL of the team's UDP traffic (the ADMM link, the forming, the
  // port mirrors): 0 keeps it on this host (aclm launch), 1 reaches the robots' subnet (one
  // aclm per computer). Not part of the run options the parts must share.
  int team_ttl = 0;
  // --mirror-loss P (fault injection, tests): each end drops each datagram it sends with
  // probability P (a seeded draw per end); needs --mirror-ports.
  double mirror_loss = 0.0;
  // --clock-drift-ppm X (fault injection, tests): robot I's part off the bus (--mirror-ports,
  // --hal can) runs on a clock that gains X µs per second from its run's start on, as a
  // computer with a drifting crystal: its run time and its answers to the coordinator's clock
  // probes. Not part of the run options the parts must share.
  double clock_drift_ppm = 0.0;
  // aclm run --dump-wbc-problems FILE --dump-robot I --dump-from T0 --dump-to T1: robot I's
  // HQP problems of run time [T0, T1] (T1 < 0: the run's end) written to FILE after the run,
  // as an `aclm bench hqp --sequence` file (runtime/wbc_problem_recorder.h). "": off.
  std::string dump_wbc_problems;
  int dump_robot = 0;
  double dump_from = 0.0;
  double dump_to = -1.0;
  RuntimeHooks hooks;
};

// The options that shape a run, as one string (a part of a team in several processes must
// run with the same ones as every other: TeamBus::options_hash). Leaves out what differs
// per part (the part, the robot, the bus, outputs, telemetry, printing).
std::string CanonicalRunOptions(const RunOptions& o);

// Applies RunOptions' payload, wrench-mode and link overrides to a resolved scenario (RunTeam
// and --print-config call it after ResolveScenario). Throws ConfigError naming the option on a
// value out of range (payload mass (0, 500] kg, errors [−0.9, 4], the ranges of the files'
// keys), an unknown wrench mode or transport, or a malformed delay range or partition.
struct ResolvedScenario;
void ApplyPayloadOverrides(const RunOptions& o, ResolvedScenario* s);
void ApplyLinkOverrides(const RunOptions& o, ResolvedScenario* s);  // the --link* part (called by the above)

struct StageProfile {
  std::string name;        // "read", "estimate", "wbc", "write", "cycle", "wake", ...
  std::string unit = "us";
  LatencyHistogram hist;   // thread CPU time (compute stages) or wall ns (wake, cycle_wall)
};

struct LoopProfile {
  std::string name;        // wbc-0, mpc, stepper
  double period_s = 0.0;
  std::int64_t iterations = 0;
  std::int64_t overruns = 0;      // deadline misses (wall clock)
  std::vector<StageProfile> stages;
};

// --hal can: one robot's backend counters at the end of the run (after the exit frames).
struct CanRobotSummary {
  bool valid = false;
  std::uint64_t ticks = 0, tx_frames = 0, tx_failures = 0;      // failures: ENOBUFS + other
  std::uint64_t rx_frames = 0, replies = 0, missing = 0;        // replies/missing: Σ over motors
  std::uint64_t late = 0, duplicate = 0, wrong_length = 0, unknown_id = 0, bad_frame = 0;
  std::uint64_t deadline_misses = 0, error_frames = 0, bus_off = 0;
  std::uint64_t damping_entries = 0, handshakes = 0, handshake_timeouts = 0, invalid_commands = 0;
  std::uint64_t imu_samples = 0, imu_missing = 0;
  std::uint64_t grace_expiries = 0;  // --clock sim: waits that hit the lockstep grace
  int motors = 0, buses = 0;
  int fault_motor = -1;             // motor that latched the last damping (−1: none)
  std::string fault_reason;         // "missing", "loss", "dual_mismatch" or empty
};

struct RobotSummary {
  std::int64_t wbc_fallbacks = 0, estimator_faults = 0, nan_commands = 0, hal_errors = 0;
  std::int64_t hal_resets = 0;  // operator resets that reset the HAL (ResetFault + Activate)
  std::int64_t slices_missing = 0;  // robot I's part: plans whose slice its store did not hold (not taken)
  std::int64_t own_holds = 0;       // times it held on its own (RobotLoopConfig::own_hold_after_ns)
  double base_err_max = 0, base_err_mean = 0;     // m (trunk vs reference), commanded modes
  double foot_err_max = 0, hand_err_max = 0;      // m
  double est_pos_err_max = 0, est_att_err_max = 0;  // estimate vs truth (sim), m / rad
  // Payload identification (sim): the hand force estimated from the arm's torques against the
  // grasp weld's force, N, over the carry's cycles with a valid estimate.
  double hand_force_err_mean = 0, hand_force_err_max = 0;
  std::int64_t hand_force_samples = 0;
  Mode final_mode = Mode::kBoot;
  // The reason of the robot's last transition into fault or damping (Transition::reason;
  // "" if none), printed in the run summary.
  std::string last_fault;
  CanRobotSummary can;
};

// The payload identification of a run (RunResult::identification).
struct PayloadIdReport {
  bool enabled = false;
  double true_mass = 0.0, model_mass = 0.0;  // kg: the simulated payload and the planner's prior
  double mass = 0.0, mass_std = 0.0;         // kg: the final estimate (bounded) and its σ
  bool mass_identified = false;
  double first_t = -1.0;                     // s: the first sample used (the payload held)
  double identified_t = -1.0;                // s: the mass first counted as identified
  bool have_report = false;                  // the estimate report_after_s after first_t:
  double report_after_s = 5.0;
  double mass_at_report = 0.0;
  std::array<double, 3> com{};               // m, payload frame (final, bounded)
  std::array<double, 3> inertia_diag{};      // kg·m² (final, bounded: the model's where not identified)
  std::array<double, 3> true_inertia_diag{}, model_inertia_diag{};
  std::array<bool, 3> inertia_identified{};
  std::int64_t samples = 0, invalid = 0, refused = 0, applied = 0;
  std::int64_t update_ns_max = 0;
};

// The ADMM link of a run with [link] transport = "lcm" (plan/network_link.h).
struct LinkReport {
  bool enabled = false;
  LinkCounts to_robots, to_coordinator;  // every channel of a direction, summed
  std::int64_t couplings_missed = 0;     // replaced by the coordinator's previous one
  std::int64_t iterates_missed = 0;      // replaced by the robot's previous one
  double delay_max_ms = 0.0;             // the largest modelled network time of a solve
  int coupling_bytes = 0, iterate_bytes = 0;  // one encoded message of each
  int holds = 0;                          // transitions to ready because a robot was silent
  int degraded_holds = 0;                 // … because a robot's link was degraded
};

struct RunResult {
  int exit_code = kExitOk;
  int black_box_dumps = 0;                    // black-box files written (RunOptions::black_box)
  double sim_time = 0.0;                      // s of run time covered by the loops
  int robots = 0;
  std::array<std::int64_t, hal::kMaxRobots> wbc_iterations{};
  std::int64_t mpc_solves = 0;
  std::int64_t mpc_failures = 0;               // solves that produced no publishable plan
  std::int64_t mpc_rejected_observations = 0;  // non-finite observations kept from the plan source
  std::int64_t mpc_rejected_plans = 0;         // plans with a non-finite number, not published
  std::int64_t plans_published = 0;
  std::int64_t stepper_steps = 0;
  std::uint64_t trace_hash = 0;               // FNV-1a over every period's simulator state
  bool rt_refused = false;
  bool all_rt_granted = false;
  bool stopped_by_signal = false;
  std::vector<std::string> grants;            // FormatGrant lines, one per RT thread
  std::vector<Transition> transitions;        // every state-machine transition, in order
  std::array<RobotSummary, hal::kMaxRobots> robot{};
  double goal_pos_err = -1, goal_yaw_err = -1;  // payload vs last waypoint (sim), m / rad
  std::array<double, 3> goal{};               // the goal those errors are measured against
  double goal_yaw = 0.0;                      // rad
  double payload_track_pos_max = 0, payload_track_ang_max = 0;  // vs planned pose (sim)
  double payload_track_pos_est_frame_max = 0;  // m, without the estimator's drift (RunStats)
  std::array<double, 6> payload_final{};      // x y z roll pitch yaw at the end (sim)
  double joint_margin_min = 0;                // rad to the nearest joint limit over carry (< 0: beyond)
  std::vector<LoopProfile> loops;
  std::int64_t telemetry_published = 0, telemetry_failures = 0;
  RunSeries series;                           // with RunOptions::record_series (and --log)
  ObstacleReport obstacles;                   // with RunOptions::monitor_obstacles
  PayloadIdReport identification;             // with [identification] enabled (--identify-payload)
  LinkReport link;                            // with [link] transport = "lcm"
};

// Runs the team; returns one of the exit codes above. Prints progress and a summary unless
// quiet. `result` (optional) receives what the tests and the profiler read.
int RunTeam(const RunOptions& options, RunResult* result = nullptr);

// Bytes of each statically sized component (docs/firmware.md "Memory budget").
struct MemoryItem {
  std::string component;
  std::size_t bytes;
  std::string note;
};
std::vector<MemoryItem> MemoryBudget(int robots);

}  // namespace aclm::firmware
