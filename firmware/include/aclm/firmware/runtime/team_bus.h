#pragma once
// The team bus (docs/runtime.md, "The team in several processes"): every hand-off between the
// parts of the runtime that can run in separate processes on one host — the simulator (the
// stepper and the MuJoCo world), the coordinator (the MPC loop and the team supervisor) and
// each robot (its loop: HAL, estimator, WBC) — in one block of triple buffers, atomics and
// futex words. `aclm run` keeps it on the heap; `aclm launch` puts it in a POSIX
// shared-memory object that every part maps (TeamBusMapping). The parts then run exactly
// the code they run in one process, in the same order (lockstep), so a run gives the same
// state hash in one process and in several.
//
// Per control period in lockstep (--clock sim):
//   robot i   waits for `tick`, runs its cycle, writes its command (sim.arrivals counts it);
//   simulator once every robot has written: `coordinate` (run time t) →
//   coordinator runs the supervisor and the MPC schedule for t, answers on `coordinated`
//             (with the supervisor's stop decision) →
//   simulator steps the physics, publishes the readings and every robot's truth, `tick`.
// With --hal can (lockstep CAN clock, no physics) the simulator's place is the CAN stepper:
//   robot i   waits for `tick`, moves its CAN clock to can.t_ns, sends its frames (can.sent);
//   stepper   once every robot has sent: `coordinate` as above, then can.t_ns, `tick`.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <type_traits>

#include "aclm/base/wake_event.h"
#include "aclm/firmware/plan/remote_robots.h"
#include "aclm/firmware/runtime/black_box.h"
#include "aclm/firmware/runtime/robot_loop.h"
#include "aclm/firmware/runtime/run_log.h"
#include "aclm/firmware/runtime/runtime_role.h"
#include "aclm/sim_hal/sim_world.h"

namespace aclm::firmware {

inline constexpr std::uint64_t kTeamBusMagic = 0x31535542'4d4c4341ull;  // "ACLMBUS1"

// Robot i's subproblem in its own process (plan/remote_robots.h): the window the coordinator
// opens, and the receipt of robot i's plan slice after each of its answers (the slice stays in
// robot i's process). The ADMM messages themselves go over UDP (plan/udp_link.h), as between
// computers.
struct SubproblemPorts {
  base::TripleBuffer<RobotWindow> window;          // coordinator (mpc) → robot i
  base::WakeEvent window_event;
  base::TripleBuffer<RobotSliceReceipt> receipt;   // robot i → coordinator (mpc)
  base::WakeEvent receipt_event;
};

// --hal can --clock sim (runtime/stepper.h RunCanLockstepStepper): the CAN lockstep across
// the parts. Robot i's process owns its buses and its CAN clock; the stepper (the simulator's
// part, with no physics) owns the period.
struct CanLockstepPorts {
  CanLockstepPorts() noexcept {
    for (auto& t : sent_tick) t.store(0xffffffffu, std::memory_order_relaxed);
  }
  base::CompletionCounter sent;  // robots that have sent this period's frames
  // The `tick` generation robot i last sent in: the stepper counts a robot whose process is
  // gone once per period (its drivers' watchdog damps its motors).
  std::array<std::atomic<std::uint32_t>, hal::kMaxRobots> sent_tick;
  std::atomic<std::int64_t> t_ns{0};  // stepper → robots: run time of the period to send next
  // Start-up: robot i's reading before its motors are activated (a zero-gain poll), from
  // which every part computes the robots' nominal poses; `started` counts the robots.
  std::array<hal::RobotState, hal::kMaxRobots> start{};
  base::CompletionCounter started;
  // Robot i's start reading is in start[i] (set before it arrives on `started`): what robot
  // i's port mirror waits for to send it to a coordinator's part off the bus (INITIAL).
  std::array<std::atomic<bool>, hal::kMaxRobots> start_ready{};
  // --clock wall: robot i's first reading once its motors are active, on this host's clock
  // (CLOCK_MONOTONIC); the team's run time starts at the newest of them (every part computes
  // the same origin: CanStart), `activated` counts the robots.
  std::array<std::int64_t, hal::kMaxRobots> active_ns{};
  base::CompletionCounter activated;

  // Robot i has sent its frames of the period that `tick` generation `tick` started; counted
  // once per period (the stepper may have counted it already, as lost). RT.
  void Sent(int i, std::uint32_t tick) noexcept {
    if (sent_tick[static_cast<std::size_t>(i)].exchange(tick, std::memory_order_acq_rel) != tick) sent.Arrive();
  }
  void Reset(int robots) noexcept {
    sent.Reset(static_cast<std::uint32_t>(robots));
    started.Reset(static_cast<std::uint32_t>(robots));
    activated.Reset(static_cast<std::uint32_t>(robots));
  }
};

struct TeamBus {
  std::uint64_t magic = kTeamBusMagic;
  std::uint64_t size = sizeof(TeamBus);  // the layout of this build (a part of another build refuses)
  // TeamFileHash (plan/team_forming.h) of the CanonicalRunOptions every part must run: 0 until the first part opens the bus,
  // which sets it; every later part must bring the same.
  std::atomic<std::uint64_t> options_hash{0};
  std::int32_t robots = 0;

  std::array<RobotPorts, hal::kMaxRobots> robot;  // robot i ⇄ coordinator, simulator → robot i
  sim_hal::SimPorts sim;                          // robot i's HAL ⇄ the world
  std::array<SubproblemPorts, hal::kMaxRobots> subproblem;  // robot i's subproblem ⇄ coordinator
  CanLockstepPorts can;                                    // --hal can: robot i's CAN ticks ⇄ stepper
  RunLogPorts log;  // robot i's and the stepper's rows → the run log (one process's, or the coordinator's)
  // coordinator → robot i's part: its black box was triggered (a fault, a signal, an operator's
  // request); robot i's part dumps its own box for the same moment (docs/reliability.md).
  std::array<base::TripleBuffer<BlackBoxTrigger>, hal::kMaxRobots> black_box;

  base::WakeEvent tick;            // simulator → robots: the next period
  std::atomic<bool> stop{false};   // simulator → every part: the run ends
  // coordinator → robots' subproblems: its last solve is over (a solve under way when the run
  // ends still needs the robots' answers, so they answer until then, not until `stop`).
  std::atomic<bool> coordinator_done{false};

  // One period's coordination: simulator → coordinator (t), coordinator → simulator (done,
  // with the supervisor's decision about the end of the run).
  base::WakeEvent coordinate;
  std::atomic<std::int64_t> coordinate_t_ns{0};
  base::CompletionCounter coordinated;
  std::atomic<std::int64_t> stop_at_ns{-1};
  std::atomic<bool> stop_requested{false};

  std::atomic<double> payload_x{0.0};  // simulator → the coordinator's progress line

  // The team's run time (--clock wall): the simulator's part writes its host's CLOCK_MONOTONIC
  // at world time 0 (0 until its loop starts); each robot's part tells the coordinator's part
  // that moment on its own clock (port mirror START), and the coordinator's part keeps robot
  // i's value in robot_origin_ns[i] on its own bus (0 until it has arrived). The coordinator
  // converts them to its clock with the forming's offsets (team time) and steps the supervisor
  // from the newest.
  std::atomic<std::int64_t> run_origin_ns{0};
  std::array<std::atomic<std::int64_t>, hal::kMaxRobots> robot_origin_ns{};
  // Robot i's part was asked to stop (SIGINT, SIGTERM: its computer's operator, systemd): the
  // coordinator's part runs the team's stop sequence for it, as for its own signal. On the bus,
  // or carried by robot i's port mirror (START's flag). A latch.
  std::array<std::atomic<bool>, hal::kMaxRobots> robot_stop_asked{};
  // The start-up of parts that share no bus (--mirror-ports; with the CAN HAL the robots' parts
  // too): robot i's part is set up and waits for the team's go (START's flag, robot_set_up[i]);
  // the coordinator's part says go once every robot is set up or started (RUN's flag, team_go),
  // then the team's start on its own clock once every robot's start has come (RUN's
  // team_origin_ns, 0 until then): robot i starts its run time there, moved to its clock by its
  // offset (team time).
  std::array<std::atomic<bool>, hal::kMaxRobots> robot_set_up{};
  std::atomic<bool> team_go{false};
  std::atomic<std::int64_t> team_origin_ns{0};

  // launcher → simulator, coordinator: robot i's process is gone. The simulator stops waiting
  // for its commands (its drivers' watchdog takes over: damping, as on the robot), the
  // coordinator stops waiting for its answers (the team holds: its slices stop coming).
  std::array<std::atomic<bool>, hal::kMaxRobots> robot_lost{};

  // Start-up: each part takes its place (a bit per part: PartBit) when it opens the bus, and
  // arrives once it is set up (threads made, plan source made); once every part has arrived,
  // the robots' parts activate their motors and every part starts its loops. A place taken, or a team already formed, is refused.
  std::atomic<std::uint32_t> parts_joined{0};
  base::CompletionCounter ready;
};

// What crosses the bus is read in another process: plain data, no pointers (a pointer into
// one process's memory means nothing in another). The plan slice holds fixed-size Eigen
// matrices, whose coefficients are stored inline (not trivially copyable to the compiler only
// because Eigen writes its copy constructor).
static_assert(std::is_trivially_copyable_v<ObservedRobot> && std::is_trivially_copyable_v<RobotSafetyInputs> &&
              std::is_trivially_copyable_v<BlackBoxTrigger> &&
              std::is_trivially_copyable_v<sim_hal::RobotTruth> && std::is_trivially_copyable_v<hal::RobotCommand> &&
              std::is_trivially_copyable_v<hal::RobotState>);

// A part's place on the bus: the simulator bit 0, the coordinator bit 1, robot i bit 2 + i.
inline std::uint32_t PartBit(RuntimeRole part, int robot) noexcept {
  switch (part) {
    case RuntimeRole::kSim: return 1u;
    case RuntimeRole::kCoordinator: return 2u;
    case RuntimeRole::kRobot: return 4u << robot;
    case RuntimeRole::kTeam: break;
  }
  return 0u;
}


// A team bus in a POSIX shared-memory object (/dev/shm/NAME).
class TeamBusMapping {
 public:
  // Creates NAME (refused if it exists), constructs the bus for `robots` robots and `parts`
  // processes: the creator (aclm launch) unlinks it in its destructor.
  static std::unique_ptr<TeamBusMapping> Create(const std::string& name, int robots, int parts, std::string* error);
  // Maps an existing bus and takes the place of `part` (robot: which one) on it: refused,
  // naming why, when it is not one (magic), of another build (size), of another team size or
  // of other options, when the place is taken or the team is already formed.
  static std::unique_ptr<TeamBusMapping> Open(const std::string& name, int robots, std::uint64_t options_hash,
                                              RuntimeRole part, int robot, std::string* error);
  ~TeamBusMapping();
  TeamBusMapping(const TeamBusMapping&) = delete;
  TeamBusMapping& operator=(const TeamBusMapping&) = delete;

  TeamBus* bus() const noexcept { return bus_; }
  const std::string& name() const noexcept { return name_; }

 private:
  TeamBusMapping() = default;
  std::string name_;
  TeamBus* bus_ = nullptr;
  bool owner_ = false;
};

}  // namespace aclm::firmware
