#pragma once
// The robot loop of the runtime (docs/runtime.md): one robot's control cycle — HAL read →
// plan update → estimate (or the simulator's base state with --ground-truth) → reference for
// the mode → WBC (or the safety state machine's own command) → NaN check → HAL write — and
// what it hands on: its safety inputs, its observation for the MPC, telemetry, a log row.
// One RobotLoop per robot, owned by its `wbc-<i>` thread once the loops start; RunRobotCycle
// is its RT entry point (no allocation, no lock, no throw).

#include <atomic>
#include <cstdint>
#include <memory>

#include <Eigen/Core>

#include "aclm/base/thread_setup.h"
#include "aclm/base/triple_buffer.h"
#include "aclm/control/estimation/hand_wrench.h"
#include "aclm/control/estimation/state_estimator.h"
#include "aclm/control/plan.h"
#include "aclm/control/reference.h"
#include "aclm/control/wbc.h"
#include "aclm/firmware/runtime/latency_histogram.h"
#include "aclm/firmware/plan/plan_source.h"
#include "aclm/firmware/runtime/black_box.h"
#include "aclm/firmware/runtime/robot_slice_store.h"
#include "aclm/firmware/core/fault_counters.h"
#include "aclm/firmware/runtime/run_log.h"
#include "aclm/firmware/core/safety.h"
#include "aclm/firmware/runtime/team_runtime.h"
#include "aclm/firmware/runtime/wbc_problem_recorder.h"
#include "aclm/firmware/core/telemetry.h"
#include "aclm/hal/can/can_backend.h"
#include "aclm/hal/robot_hal.h"
#include "aclm/planning/terrain.h"
#include "aclm/sim_hal/sim_robot_hal.h"
#include "aclm/sim_hal/sim_world.h"

namespace aclm::firmware {

class PortMirror;

// One robot's slice of a plan: what wbc-i needs, published by the plan writer.
struct RobotPlanMsg {
  std::int64_t stamp_ns = 0;
  std::int64_t solve_index = 0;
  double t0 = 0.0;
  int nodes = 0;
  std::array<double, control::kPlanMaxNodes> t{};
  PayloadPlan payload;
  // This robot's slice: here, or — `own_slice` — its own, kept in its process from its answer
  // to the ADMM stamp (slice_solve, slice_iteration) (runtime/robot_slice_store.h; the
  // coordinator does not hold it, so `robot` is not written).
  bool own_slice = false;
  std::int64_t slice_solve = 0;
  std::int32_t slice_iteration = -1;
  control::RobotPlan robot;
  // This robot's share of the payload weight (N) for the WBC's own references (stand-up,
  // ready): NaN keeps RobotLoopConfig::payload_share; with payload identification the share
  // of the identified mass the planner was given.
  double payload_share = std::numeric_limits<double>::quiet_NaN();
};


// What robot i's loop exchanges with the rest of the team (the other side named). Plain
// triple buffers and atomics: they work the same in one process and in a mapping shared by
// the team's processes (team_bus.h).
struct RobotPorts {
  base::TripleBuffer<RobotPlanMsg> plan_in;          // plan writer (mpc) → this loop
  base::TripleBuffer<sim_hal::RobotTruth> truth_in;  // stepper → this loop (sim)
  base::TripleBuffer<RobotSafetyInputs> safety_out;  // this loop → supervisor
  base::TripleBuffer<ObservedRobot> observed_out;    // this loop → mpc
  std::atomic<std::uint8_t> mode{static_cast<std::uint8_t>(Mode::kBoot)};  // supervisor → this loop
  std::atomic<bool> hal_reset{false};  // supervisor → this loop: ResetFault + Activate
  std::atomic<double> progress_x{0.0}, progress_z{0.0};  // this loop → the monitor's progress line
};

// Stages of the WBC cycle's latency histograms (RobotLoop::hist, the profile's stage names).
enum WbcStage { kStageRead = 0, kStageEstimate, kStageWbc, kStageWrite, kStageCycle, kStageWake, kWbcStages };
inline constexpr const char* kWbcStageNames[kWbcStages] = {"hal_read", "estimate", "wbc", "hal_write",
                                                    "compute", "wake_latency"};

// The ground under a foot, this cycle (the estimator's foot-height rows, the WBC's normals).
struct GroundSupport {
  double z = 0.0;                           // surface height under the foot, m
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();  // surface normal
};

// Constant once the loops start.
struct RobotLoopConfig {
  int index = 0;                      // robot index (scenario order)
  int robots = 0;                     // team size
  bool sim = true;                    // simulated HAL (ground truth available)
  bool ground_truth = false;          // --ground-truth: the WBC uses the simulator's base state
  double nan_drill_at = -1.0;         // drill: robot 0's WBC output carries a NaN from then on
  double damping_kd = 5.0;            // the state machine's damping command
  std::int64_t period_ns = 2'000'000; // control period
  std::int64_t origin_ns = 0;         // run time = HAL stamp − origin (CAN: the newest first reading)
  // The robot's own hold: in carry on a plan this much older than the state it was made from
  // (2 × [safety] plan_stale_after), it holds (ready) on its own, until the supervisor's mode
  // leaves carry. The supervisor has acted after 1 × by then, unless it is gone (a team in
  // several processes whose coordinator died). ≤ 0: never.
  std::int64_t own_hold_after_ns = 0;
  control::PlanSampleSettings sample; // how the plan is sampled (mass: the robot model's)
  double payload_share = 0.0;         // N, this robot's share of the payload weight
  // [wrench] mode force: the WBC's wrench task asks for zero handle torque (the plan's torque,
  // bounded to ±0.01 N·m by the MPC in that mode, is not tracked).
  bool track_hand_torque = true;
  // Estimate the payload's wrench on the hand from the arm's torques each cycle and hand it
  // to the mpc thread in ObservedRobot (the payload identification's input; --identify-payload).
  bool estimate_hand_wrench = false;
  // The scenario's ground (the planner's height map and foothold regions), shared read-only.
  const planning::Terrain* ground = nullptr;
};

// Where the loop's outputs to shared consumers go.
struct RobotLoopLinks {
  TelemetrySlots* telemetry = nullptr;         // this loop → telemetry (robot state, loop timing)
  std::atomic<std::int64_t>* now_ns = nullptr; // newest run time, for the monitor
  RobotLogRing* log = nullptr;                 // this loop → run log (RunLog owns the ring)
  BlackBoxRing<WbcRecord>* black_box = nullptr; // this loop → black box (BlackBox owns the ring)
  WbcProblemRecorder* problems = nullptr;       // --dump-wbc-problems of this robot (TeamRuntime owns it)
  const RobotSliceStore* own_slices = nullptr;  // robot I's part: its own slices (its subproblem thread writes them)
  PortMirror* mirror = nullptr;  // --mirror-ports, robot I's part: told when the safety inputs and observation are out
  // Robot I's part off the bus (--mirror-ports, --hal can): team time. The part's monitor
  // writes how far this computer's clock has moved from the coordinator's since the forming
  // (slewed, docs/deployment.md "Team time"); run time = HAL stamp − origin − this.
  const std::atomic<std::int64_t>* time_shift_ns = nullptr;
};

struct RobotLoop {
  RobotLoopConfig config;  // set-up (main thread); constant once the loops start
  RobotLoopLinks links;    // where this loop's outputs go; constant once the loops start

  // Resources, created in set-up, used by this loop's thread only.
  hal::RobotHal* hal = nullptr;
  std::unique_ptr<sim_hal::SimRobotHal> sim_hal;
  hal::can::CanRobotHal* can_hal = nullptr;  // --hal can: the same backend as `hal` (CanTeam owns it)
  std::unique_ptr<control::Wbc> wbc;
  std::unique_ptr<control::estimation::StateEstimator> estimator;
  control::estimation::HandWrenchEstimator hand_wrench;  // config.estimate_hand_wrench

  // Hand-offs into and out of this loop: its own, or robot i's ports on a team bus shared
  // with the other processes of the team (team_bus.h); set up before the loops start.
  RobotPorts own_io;
  RobotPorts* io = &own_io;

  // Thread-owned working state.
  std::unique_ptr<control::Plan> plan;  // this robot's slice at index config.index
  std::unique_ptr<control::RobotPlan> slice_in;  // with links.own_slices: the slice taken from the store
  bool have_plan = false;
  PayloadPlan payload_plan;
  double payload_share = 0.0;  // N: config.payload_share, then the plans' (RobotPlanMsg::payload_share)
  hal::RobotState state{};
  hal::RobotCommand cmd{};
  control::WbcReference ref{};
  control::WbcReference hold{};
  control::BaseState base{};
  control::estimation::StateEstimate estimate{};
  sim_hal::RobotTruth truth{};
  control::RobotNominal nominal{};
  Mode last_mode = Mode::kBoot;
  std::int64_t mode_since_ns = 0;
  bool own_hold = false;  // RobotLoopConfig::own_hold_after_ns: holding on its own
  // The run time it began holding on its own (−1: never), and the plan's age then (ns): for
  // the part's monitor line and the summary.
  std::atomic<std::int64_t> own_hold_at_ns{-1};
  std::atomic<std::int64_t> own_hold_age_ns{0};
  // main → this loop: a mode it acts in whatever it is told (kNoForcedMode: none). Robot I's
  // part damps its motors so when it was asked to stop and no supervisor ended the run.
  static constexpr std::uint8_t kNoForcedMode = 0xff;
  std::atomic<std::uint8_t> forced_mode{kNoForcedMode};
  Eigen::Vector3d standup_from{0, 0, 0};
  std::array<bool, hal::kFeet> hold_stance{true, true, true, true};
  // The arm's joint posture when the team first carries (the grasp the stand-up ended in):
  // the WBC's arm IK falls back on it (WbcReference::arm_posture). NaN until then.
  std::array<double, hal::kArmJoints> arm_posture = control::WbcReference{}.arm_posture;
  std::array<GroundSupport, hal::kFeet> ground{};  // under each foot, this cycle

  // Statistics (thread-owned; read after join).
  std::array<LatencyHistogram, kWbcStages> hist{};
  std::int64_t iterations = 0, overruns = 0;
  RobotSummary summary{};
  FaultTelemetry fault_counters{};  // per fault kind: count, last time, info; the last cause
  FaultTelemetry can_fault_counters{};  // --hal can: the backend's events (loop can-i)
  CanFaultTotals can_fault_totals{};    // its counters' totals at the last count
  double base_err_sum = 0.0;
  std::int64_t base_err_n = 0;
  double hand_force_err_sum = 0.0;  // RobotSummary::hand_force_err_mean's sum
  base::ThreadGrant grant{};
  int cpu = -1;
};


// One control period of the robot (its wbc thread). RT entry point.
void RunRobotCycle(RobotLoop* L) noexcept;

// Nominal poses (and the plan source's start) from the robot's kinematics at its current
// state (after the CAN HAL's first reading on the CAN path). Set-up.
void ComputeNominal(RobotLoop* L);

// The standing reference at the nominal pose: every foot in stance, the weight split evenly,
// the hand holding its share of the payload (the handle pulls the hand down).
void StandReference(const RobotLoop& L, double mass, const Eigen::Vector3d& com, control::WbcReference* r);

}  // namespace aclm::firmware
