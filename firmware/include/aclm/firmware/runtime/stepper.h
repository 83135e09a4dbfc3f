#pragma once
// The stepper of the runtime (docs/runtime.md): the loop that owns simulated time.
//
//   RunSimStepper (simulated HAL): owns the MuJoCo scene. Each period (lockstep: once every
//     robot has written its command; wall clock: on its own absolute-time period) it runs
//     the supervisor and, in lockstep, the modelled MPC schedule (here, or in the
//     coordinator's process: PeriodCoordinator), steps the physics one
//     control period, publishes every robot's ground truth and the payload's pose, folds the
//     state hash and releases the robot loops (the tick).
//   RunCanLockstepStepper (--hal can --clock sim): no physics; once every robot has sent its
//     CAN tick it runs the supervisor and the MPC schedule and moves every robot's CAN clock
//     one period on.
//
// Both are RT entry points (no allocation, no lock; the lockstep waits are futexes, the CAN
// one with a deadline).

#include <atomic>
#include <cstdint>

#include "aclm/base/thread_setup.h"
#include "aclm/base/triple_buffer.h"
#include "aclm/base/wake_event.h"
#include "aclm/firmware/runtime/latency_histogram.h"
#include "aclm/firmware/runtime/mpc_loop.h"
#include "aclm/firmware/runtime/run_log.h"
#include "aclm/firmware/runtime/team_bus.h"
#include "aclm/firmware/runtime/team_supervisor.h"

namespace aclm::sim_hal {
class ObstacleMonitor;
}  // namespace aclm::sim_hal
#include "aclm/sim_hal/sim_world.h"

namespace aclm::firmware {

// Stages of the stepper's latency histograms.
enum StepStage { kStepPhysics = 0, kStepWake, kStepStages };
inline constexpr const char* kStepStageNames[kStepStages] = {"physics", "wake_latency"};

inline constexpr std::uint64_t kFnvOffset = 1469598103934665603ull;
inline constexpr std::uint64_t kFnvPrime = 1099511628211ull;
inline std::uint64_t FoldHash(std::uint64_t h, std::uint64_t v) noexcept {
  for (int b = 0; b < 8; ++b) {
    h ^= (v >> (8 * b)) & 0xffu;
    h *= kFnvPrime;
  }
  return h;
}

struct StepperConfig {
  int robots = 0;
  bool lockstep = true;               // --clock sim
  bool payload = false;               // the scene has a payload (its pose is logged)
  std::int64_t period_ns = 2'000'000; // control period
  std::int64_t end_ns = 0;            // the run's duration
  double lockstep_timeout_s = 30.0;   // a lockstep wait longer than this is a hung loop
  // Drill (sim HAL): robot 0's simulated drivers latch a fault at this run time, once, as the
  // CAN fault ladder latches damping (< 0: never). Cleared only by RobotHal::ResetFault.
  double hal_fault_drill_at = -1.0;
  // --clock wall with --mirror-ports: the coordinator's part runs on its own clock
  // (RunCoordinatorWall) and is not asked for the periods; the stepper reads its decisions
  // about the end of the run from the bus (TeamBus::stop_at_ns, stop_requested, which the
  // robots' port mirrors write), and publishes the world's start (TeamBus::run_origin_ns).
  bool coordinator_own_clock = false;
};

// The team's decisions of one control period, before its physics step: the supervisor's step
// and the lockstep MPC schedule. In one process the stepper runs them itself; with the team in
// several processes the coordinator's process does (RunCoordinatorPeriods), asked through the
// team bus (team_bus.h). RT entry points.
struct PeriodCoordinator {
  TeamSupervisor* supervisor = nullptr;
  MpcLoop* mpc = nullptr;
  bool lockstep = true;     // the MPC schedule runs here (--clock sim)
  LockstepMpcState mpc_state;
};
struct PeriodVerdict {
  std::int64_t stop_at_ns = -1;  // the supervisor's end of the run (−1: not yet)
  bool stop_requested = false;   // a stop sequence is under way
};
void CoordinatePeriod(PeriodCoordinator* c, std::int64_t t_ns, PeriodVerdict* v) noexcept;
// The coordinator's process: answers the simulator's period requests on `bus` until the run
// ends (TeamBus::stop). `seen`: the coordinate generation before the loops started.
void RunCoordinatorPeriods(PeriodCoordinator* c, TeamBus* bus, std::uint32_t seen, double timeout_s) noexcept;
// The coordinator's process on its own clock: with --mirror-ports (it shares no memory with
// the other parts), or with --hal can --clock wall (no simulator asks it for the periods).
// Every `period_ns` it steps the supervisor at run time MonotonicNowNs() − origin_ns (origin_ns:
// the team's start on this host's clock, team time), publishes the time
// (TeamBus::coordinate_t_ns) and its decisions about the end of the run (stop_at_ns,
// stop_requested: the port mirror's RUN word) on `bus`, ends the run at end_ns, and stops the
// loops on `bus` (TeamBus::stop) once the supervisor has ended it. What robot 0's wbc thread
// does in one process with the CAN HAL. RT.
void RunCoordinatorWall(PeriodCoordinator* c, TeamBus* bus, std::int64_t period_ns, std::int64_t origin_ns,
                        std::int64_t end_ns) noexcept;

struct StepperLinks {
  sim_hal::SimWorld* world = nullptr;       // sim: the scene (owned by the runtime)
  PeriodCoordinator* coordinator = nullptr; // each period's supervisor step and MPC schedule, here
  TeamBus* remote_coordinator = nullptr;    // or in the coordinator's process (team bus)
  std::array<base::TripleBuffer<sim_hal::RobotTruth>*, hal::kMaxRobots> truth_out{};  // stepper → robot i
  PayloadLogRing* payload_log = nullptr;    // stepper → run log
  // Lockstep: pause while the log ring of the first robot still running is half full.
  const RunLogPorts* backpressure = nullptr;
  CanLockstepPorts* can = nullptr;          // CAN lockstep: the robots' ticks (team_bus.h)
  base::WakeEvent* tick = nullptr;          // stepper → robot loops: the next period
  std::atomic<bool>* stop = nullptr;        // stepper → every loop: the run ends
  sim_hal::ObstacleMonitor* obstacles = nullptr;  // sim: EndPeriod after each control period
};

struct StepperLoop {
  StepperConfig config;  // set-up; constant once the loops start
  StepperLinks links;

  // Thread-owned (the stepper); the statistics, hash, status and final payload pose are read
  // by the main thread after the join.
  std::array<LatencyHistogram, kStepStages> hist{};
  std::int64_t steps = 0, overruns = 0;
  base::ThreadGrant grant{};
  int cpu = -1;
  std::uint64_t hash = kFnvOffset;  // RunResult::trace_hash: FNV-1a over every period's SimWorld::StateHash
  std::int64_t cycle = 0;           // control periods stepped (the payload row's cycle)
  std::atomic<bool> sim_fault{false};
  sim_hal::SimStatus sim_status = sim_hal::SimStatus::kOk;  // the first physics fault
  std::array<double, 6> payload_final{};                    // x y z roll pitch yaw
  std::atomic<double> payload_x{0.0};                        // for the progress line
  bool hal_fault_drilled = false;                            // StepperConfig::hal_fault_drill_at done
};

void RunSimStepper(StepperLoop* S) noexcept;
void RunCanLockstepStepper(StepperLoop* S) noexcept;

}  // namespace aclm::firmware
