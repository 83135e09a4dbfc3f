#pragma once
// The MPC loop of the runtime (docs/runtime.md): the coordinator side of the plan — it
// observes the team (every robot's latest ObservedRobot), runs the plan source (the
// distributed ADMM MPC: payload subproblem, consensus and dual update on this thread, the
// robot subproblems on the plan source's mpc-robot-<i> workers behind planning's worker
// pool; or the simple reference), checks the result and publishes one slice per robot.
//
//   --clock sim   the stepper drives it (LockstepMpcTick): the mpc thread observes at t_k,
//                 solves, and the stepper publishes at t_k + mpc.latency (RunMpcLockstep).
//   --clock wall  the mpc thread runs on its own absolute-time period and publishes itself
//                 (RunMpcPeriodic); its consecutive overruns feed the supervisor.
//
// MpcObserve/MpcSolveOnce/MpcPublishPlan, the run functions and LockstepMpcTick are RT entry
// points: no allocation, no lock (the lockstep waits are futexes with a deadline).

#include "aclm/firmware/runtime/black_box.h"
#include "aclm/firmware/core/fault_counters.h"
#include <atomic>
#include <limits>
#include <cstdint>
#include <memory>
#include <vector>

#include "aclm/base/thread_setup.h"
#include "aclm/base/triple_buffer.h"
#include "aclm/base/wake_event.h"
#include "aclm/control/plan.h"
#include "aclm/firmware/runtime/latency_histogram.h"
#include "aclm/firmware/plan/plan_source.h"
#include "aclm/firmware/runtime/payload_id_loop.h"
#include "aclm/firmware/runtime/robot_loop.h"
#include "aclm/firmware/core/telemetry.h"

namespace aclm::firmware {

// Telemetry loop ids (lcmt_loop_timing.loop_id): wbc-<i> = i, mpc = 16.
inline constexpr std::size_t kMpcLoopId = 16;
static_assert(kMpcLoopId < static_cast<std::size_t>(kMaxLoops));
static_assert(kMpcLoopId == static_cast<std::size_t>(kMpcLoopIdForFaults));


enum MpcStage { kMpcSolve = 0, kMpcPayload, kMpcRobots, kMpcConsensus, kMpcWake, kMpcStages };
inline constexpr const char* kMpcStageNames[kMpcStages] = {"solve", "payload", "robots", "consensus",
                                                    "wake_latency"};

struct MpcLoopConfig {
  int robots = 0;
  std::int64_t period_ns = 10'000'000;        // 1 / mpc.rate_hz
  std::int64_t latency_ns = 5'000'000;        // --clock sim: modelled compute latency (mpc.latency)
  std::int64_t stop_ns = -1;                  // drill --mpc-stop-after (−1: never)
  std::int64_t control_period_ns = 2'000'000; // the WBC period (the lockstep's step)
  double observe_nan_drill_at = -1.0;         // drill: robot 0's observed hand NaN for 0.1 s
  double plan_nan_drill_at = -1.0;            // drill: every solve from then on gets a NaN
  double stall_after_s = -1.0;                // drill (lockstep): the solve never returns
  double lockstep_timeout_s = 30.0;           // a lockstep wait longer than this is a hung loop
};

struct MpcLoopLinks {
  std::array<base::TripleBuffer<ObservedRobot>*, hal::kMaxRobots> observed_in{};  // robot i → mpc
  std::array<base::TripleBuffer<RobotPlanMsg>*, hal::kMaxRobots> plan_out{};      // plan writer → robot i
  TelemetrySlots* telemetry = nullptr;                                             // loop timing, plan summary, goals
  const std::atomic<std::int64_t>* now_ns = nullptr;                               // newest run time
  BlackBoxRing<MpcRecord>* black_box = nullptr;                                    // mpc → black box (one record per solve)
  PayloadIdLoop* payload_id = nullptr;  // mpc ⇄ payload-id (samples out, estimates in; --identify-payload)
};

// A CBF row is "active" in a solve when its barrier argument b = ∇h·ẋ + α h (planning/cbf.h)
// is below this at some node of the solved horizon (m²/s). With α = 2 and the course's
// inflated radii (≈ 1.7–2.0 m) a body at rest reaches it ≈ 0.13 m from its inflated radius,
// one approaching an obstacle head-on at 0.3 m/s ≈ 0.28 m before it: the barrier's gradient
// μ/b is then ≥ 5 (μ = 5), the order of the tracking terms (docs/results/obstacles.md).
inline constexpr double kCbfActiveArgument = 1.0;

struct MpcLoop {
  MpcLoopConfig config;  // set-up; constant once the loops start
  MpcLoopLinks links;    // the robots' observations in, their plan slices out

  // Resources and thread-owned working state (the mpc thread; the plan writer reads the
  // solve's output only between a solve's end and the next start: lockstep, or the mpc
  // thread itself on the wall clock).
  std::unique_ptr<PlanSource> source;
  std::unique_ptr<control::Plan> plan;  // the solve's output (mpc thread)
  PayloadPlan payload;
  PlanSolveInfo info;
  PlanObservation obs;
  std::int64_t solve_stamp_ns = 0;
  base::WakeEvent start;                // lockstep: stepper → mpc
  base::CompletionCounter observed;     // mpc has read the observation
  base::CompletionCounter done;         // mpc has finished the solve
  std::array<LatencyHistogram, kMpcStages> hist{};
  std::int64_t solves = 0, overruns = 0, failures = 0, goals_accepted = 0;
  std::int64_t rejected_observations = 0, rejected_plans = 0;  // non-finite, never handed on
  // CBF activity of the successful solves in a scene with obstacles (PlanSolveInfo::cbf_min_*):
  // how many were evaluated, how many had a robot's / the payload's / any CBF argument below
  // kCbfActiveArgument at some node, and the smallest arguments seen.
  std::int64_t cbf_solves = 0, cbf_active = 0, cbf_active_robot = 0, cbf_active_payload = 0;
  double cbf_min_robot = std::numeric_limits<double>::infinity();
  double cbf_min_payload = std::numeric_limits<double>::infinity();
  // Per CBF-evaluated solve, when the run monitors obstacles: [t, payload's minimum, robot 0's,
  // robot 1's, …] (m²/s). Sized at set-up; the mpc thread fills rows up to its size.
  std::vector<std::array<double, 2 + hal::kMaxRobots>> cbf_series;
  std::size_t cbf_series_rows = 0;
  bool publishable = false;     // the last solve's plan may be published (set by SolveOnce)
  FaultTelemetry fault_counters{};  // failed / rejected / overrun solves, the last cause
  std::atomic<int> consecutive_overruns{0};
  base::ThreadGrant grant{};
  int cpu = -1;
  double period_s = 0.01;
  // The goal the plans aim at (the scenario's last waypoint, then accepted LCM goals); written
  // by the mpc thread, read by the plan writer and, after the join, the summary.
  std::array<double, 3> goal{};
  double goal_yaw = 0.0;
  // Hand-offs out: the newest published plan's stamp (−1: none; the supervisor's plan age)
  // and how many plans were published.
  std::atomic<std::int64_t> plan_stamp_ns{-1};
  std::atomic<std::int64_t> plans_published{0};
  // The ADMM link ([link] transport = "lcm"): the robot silent longer than its limit (−1:
  // none) and its silence, for the supervisor's hold; the run's substituted messages and the
  // largest modelled network time of a solve (mpc thread; read after the join).
  std::atomic<int> link_silent_robot{-1};
  std::atomic<std::int64_t> link_silent_ns{0};
  std::atomic<int> link_degraded_robot{-1};
  std::atomic<int> link_miss_permille{0};
  std::int64_t couplings_missed = 0, iterates_missed = 0, link_delay_max_ns = 0;
  // Payload identification (links.payload_id): a sample of the last solve awaits processing
  // (lockstep), how many identified models the source took, and the last one's mass.
  bool id_pending = false;
  PayloadIdSampleMsg id_sample{};  // the one being filled (mpc thread)
  std::int64_t id_applied = 0;
  double id_mass = std::numeric_limits<double>::quiet_NaN();
};


// The lockstep MPC schedule, kept by the stepper (one LockstepMpcTick per control period).
struct LockstepMpcState {
  std::int64_t next_mpc_ns = 0;
  bool pending = false;
  bool solved = false;  // the pending solve is done (its link delay is in release_ns)
  std::int64_t release_ns = 0;
};

// The team's observation from every robot's latest ObservedRobot (mpc thread).
void MpcObserve(MpcLoop* L) noexcept;
// Accepted LCM goals, then one solve; decides whether its plan may be published.
void MpcSolveOnce(MpcLoop* L) noexcept;
// Copies the solve's plan into every robot's triple buffer. Called by exactly one thread per
// run: the stepper under --clock sim (at the modelled release time), the mpc thread under
// --clock wall.
void MpcPublishPlan(MpcLoop* L) noexcept;
// The mpc thread's loops until `stop` (lockstep: woken by the stepper; `gen0` is the start
// event's generation read before the start gate).
void RunMpcLockstep(MpcLoop* L, std::uint32_t gen0, const std::atomic<bool>& stop) noexcept;
void RunMpcPeriodic(MpcLoop* L, const std::atomic<bool>& stop) noexcept;
// The stepper's side of the lockstep MPC at run time t_ns: observe at t_k, publish at
// t_k + latency + the solve's modelled network time (PlanSolveInfo::link_delay_ns; 0 without
// a link) — waits for the solve if it is not done: simulated time stops.
void LockstepMpcTick(MpcLoop* L, std::int64_t t_ns, LockstepMpcState* s) noexcept;

}  // namespace aclm::firmware
