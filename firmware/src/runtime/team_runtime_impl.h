#pragma once
// The team runtime's composition, private to firmware/src/runtime: the TeamRuntime class that
// team_runtime.cc (threads, the run, teardown), team_runtime_setup.cc (the set-up of every
// part) and team_runtime_summary.cc (the run's summary) define. The public entry point is
// RunTeam (aclm/firmware/runtime/team_runtime.h).
#include <signal.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "aclm/base/check.h"
#include "aclm/base/install_dirs.h"
#include "aclm/base/memory_lock.h"
#include "aclm/base/periodic_timer.h"
#include "aclm/base/spsc_ring.h"
#include "aclm/base/thread_setup.h"
#include "aclm/base/triple_buffer.h"
#include "aclm/base/wake_event.h"
#include "aclm/control/estimation/state_estimator.h"
#include "aclm/control/plan.h"
#include "aclm/control/reference.h"
#include "aclm/control/robot_model.h"
#include "aclm/control/wbc.h"
#include "aclm/firmware/config/can_config.h"
#include "aclm/firmware/config/config.h"
#include "aclm/firmware/runtime/ground_truth.h"
#include "aclm/firmware/core/command_policy.h"
#include "aclm/firmware/plan/mpc_plan_source.h"
#include "aclm/firmware/core/operator_requests.h"
#include "aclm/firmware/core/output_path.h"
#include "aclm/firmware/plan/plan_source.h"
#include "aclm/firmware/plan/reference_motion.h"
#include "aclm/firmware/config/planner_setup.h"
#include "aclm/firmware/runtime/black_box.h"
#include "aclm/firmware/runtime/can_team.h"
#include "aclm/firmware/runtime/lockstep.h"
#include "aclm/firmware/runtime/port_mirror.h"
#include "aclm/sim_hal/obstacle_monitor.h"
#include "aclm/firmware/runtime/mpc_loop.h"
#include "aclm/firmware/runtime/payload_id_loop.h"
#include "aclm/firmware/runtime/pose.h"
#include "aclm/firmware/runtime/robot_loop.h"
#include "aclm/firmware/runtime/run_log.h"
#include "aclm/firmware/runtime/stepper.h"
#include "aclm/firmware/runtime/remote_subproblem.h"
#include "aclm/firmware/plan/team_forming.h"
#include "aclm/firmware/runtime/team_bus.h"
#include "aclm/firmware/runtime/team_supervisor.h"
#include "aclm/firmware/runtime/wbc_problem_recorder.h"
#include "aclm/firmware/config/scene_setup.h"
#include "aclm/firmware/core/telemetry.h"
#include "aclm/hal/can/can_backend.h"
#include "aclm/hal/can/can_clock.h"
#include "aclm/sim_hal/render.h"
#include "aclm/sim_hal/sim_robot_hal.h"
#include "aclm/sim_hal/sim_world.h"

namespace aclm::firmware::team_runtime_detail {

namespace est = control::estimation;

// SIGINT/SIGTERM (stop) and SIGUSR1 (the local, explicit release of a latched operator stop),
// set by the handlers team_runtime.cc installs; the supervisor reads them.
extern std::atomic<int> g_signal;
extern std::atomic<int> g_release;

// ---- per-loop state (heap, created once before the loops) ----------------------------------
// The longest run: 1e9 s (about 31 years) is 1e18 ns, an int64 with room for t + period.
constexpr double kMaxRunSeconds = 1e9;

// ---- the runtime ---------------------------------------------------------------------------
class TeamRuntime {
 public:
  explicit TeamRuntime(const RunOptions& o) : o_(o) {}
  ~TeamRuntime() = default;
  TeamRuntime(const TeamRuntime&) = delete;
  TeamRuntime& operator=(const TeamRuntime&) = delete;
  int Run(RunResult* result);

 private:
  int Setup();
  int StartThreads();
  // Run's steps (team_runtime_start.cc), in order; each returns an exit code.
  int AbortStart(int rc, bool deactivate);  // release and join the threads made (and deactivate)
  int StartTelemetry();
  int OpenCanBuses();
  // The plan source's worker of robot i (mpc-robot-<i>; robot i's subproblem thread in its
  // own process): its CPU follows wbc-0..R−1, mpc, stepper in the --cpus order (the list
  // wraps), at the mpc thread's priority with --rt (it waits on them).
  static constexpr int kWorkerPriority = 60;
  int WorkerCpu(int i) const noexcept {
    const int first = robots_ + 1 + (has_stepper_ ? 1 : 0);
    return cpu_count_ > 0 ? cpu_list_[static_cast<std::size_t>((first + i) % cpu_count_)] : -1;
  }
  int CanStart(bool poll);
  // Records what the OS granted one thread (grant_lines_, all_granted_); returns its line.
  const char* AddGrant(const base::ThreadGrant& g);  // CAN: the run's origin, the estimators from the first readings
  int MakeSource();
  // The distributed MPC plans (--planner mpc and a payload to carry); otherwise the
  // simple reference source does.
  bool MpcPlans() const { return o_.planner == "mpc" && !scenario_.payload.name.empty(); }
  int ActivateMotors();
  int StartPayloadId();
  void Monitor();
  int Finish(RunResult* result);
  void Teardown();
  void Summarize(RunResult* r);

  // Thread bodies.
  void WbcThread(RobotLoop* L, int thread_index);
  void MpcThread(int thread_index);
  void StepperThread(int thread_index);
  void CoordinatorThread(int thread_index);  // part kCoordinator: the simulator's period requests
  // The parts of the team this process runs (RunOptions::part).
  bool RunsRobot(int i) const noexcept {
    return o_.part == RuntimeRole::kTeam || (o_.part == RuntimeRole::kRobot && o_.robot == i);
  }
  bool RunsMpc() const noexcept { return o_.part == RuntimeRole::kTeam || o_.part == RuntimeRole::kCoordinator; }
  bool RunsSim() const noexcept { return o_.part == RuntimeRole::kTeam || o_.part == RuntimeRole::kSim; }
  bool OnePart() const noexcept { return o_.part != RuntimeRole::kTeam; }
  int SetupBus();       // the team bus: its own (kTeam) or the shared one (--bus)
  void UseOwnBus();     // bus_ = a heap bus of this process's own
  int SetupPortMirror();  // --mirror-ports: robot i's ports on this part's own bus, mirrored over UDP
  // --mirror-ports (--clock wall): the coordinator's part has a bus of its own and maps none.
  bool CoordinatorOffBus() const noexcept { return o_.part == RuntimeRole::kCoordinator && o_.mirror_ports; }
  // --mirror-ports with the CAN HAL: robot i's part has a bus of its own too (nothing of the
  // world to share); it forms, starts and ends with the team over UDP only.
  bool RobotOffBus() const noexcept { return o_.part == RuntimeRole::kRobot && o_.mirror_ports && !sim_; }
  int WaitForGo();  // robot i's part off the bus: set up; waits for the coordinator's go
  int WaitForRobotStarts();  // that part: the team's start from the robots' START ports (origin_ns_)
  void DeclareSilentRobotsLost();  // that part's monitor: robot_lost from the mirror's silence
  int WaitForParts();   // part of a team in several processes: every part set up
  void SummarizePart(RunResult* r);
  std::vector<LoopProfile> LoopProfiles() const;  // the loops this process runs (the summary's)
  void CanStepperThread(int thread_index);
  void Prologue(int thread_index, const base::ThreadRequest& req, base::ThreadGrant* grant);
  bool WaitGate();
  // The waits on the stepper take `factor` 2: the stepper waits for the others with the plain
  // limit, so a hung loop is named by the wait that depends on it, not by a loop waiting for
  // the stepper.
  timespec LockstepDeadline(double factor = 1.0) const noexcept {
    return firmware::LockstepDeadline(factor * o_.lockstep_timeout_s);
  }
  void Epilogue(int thread_index);

  RunOptions o_;
  bool sim_ = true;
  bool lockstep_ = true;
  bool has_stepper_ = true;  // sim HAL, or the CAN HAL in lockstep (--clock sim)
  int robots_ = 0;
  std::int64_t period_ns_ = 2'000'000;
  std::int64_t end_ns_ = 0;
  std::int64_t mpc_period_ns_ = 10'000'000;
  std::int64_t mpc_latency_ns_ = 5'000'000;
  std::int64_t mpc_stop_ns_ = -1;
  double damping_kd_ = 5.0;

  ResolvedScenario scenario_;
  sim_hal::SceneSpec spec_;
  std::unique_ptr<sim_hal::SimWorld> world_;
  std::unique_ptr<sim_hal::ObstacleMonitor> obstacles_;  // RunOptions::monitor_obstacles
  std::unique_ptr<CanTeam> can_team_;  // --hal can: every robot's buses and clocks
  // The team in several processes: the ADMM messages' UDP end (the coordinator's or robot
  // i's), the coordinator's view of the robots' subproblems, robot i's subproblem loop and
  // its thread. Before mpc_: the plan source holds pointers to the first two.
  std::unique_ptr<UdpLink> udp_link_;
  // The team formed over the link (FormTeam): every robot's clock as the coordinator measured
  // it (robot i's part: its own offset), and how long forming took.
  bool FormTeam(const UdpLinkConfig& uc, std::string* error);
  int FormTeamFirst();                    // FormTeam before the buses open (Run's order)
  int StartPortMirror();                  // its threads, once formed
  int OpenRunLog();                       // run_log_config_'s CSV, once formed
  std::string SequencerLine() const;      // the summary's line on the sequencer's resumes
  std::string ResumeLimitText() const;    // "3 resumes within 10 s"
  RunLogConfig run_log_config_;           // Setup's
  UdpLinkConfig TeamLinkConfig() const;  // the link's group, port and TTL
  std::array<RobotClock, hal::kMaxRobots> team_clock_{};
  // The coordinator's part: the forming's caller, kept after the team formed so that its
  // monitor refuses every later process that asks to join (TeamCaller::Serve), naming why.
  std::unique_ptr<TeamCaller> team_caller_;
  // Robot i's part: the forming's joiner, kept to answer the coordinator's clock probes and take
  // its offset from them (FollowTeamClock, the monitor). Off the bus, the run time follows it:
  // team_time_shift_ns_ (the robot loop's links.time_shift_ns) moves toward the offset's change
  // since the forming by at most kMaxTeamTimeSlew; with --clock-drift-ppm it also takes the
  // injected drift.
  std::unique_ptr<TeamJoiner> team_joiner_;
  // --log and --plot as this part writes them ("": it writes none; Setup's outputs).
  std::string log_path_, plot_path_;
  static constexpr double kMaxTeamTimeSlew = 1e-3;  // s per s (1000 ppm: 20× a free crystal's drift)
  std::atomic<std::int64_t> team_time_shift_ns_{0};
  std::int64_t team_time_correction_ns_ = 0;  // the slewed part of the shift
  std::int64_t team_time_followed_at_ns_ = 0;
  std::int64_t team_time_injected_ns_ = 0;    // --clock-drift-ppm's, at the last follow
  void FollowTeamClock();
  int late_refusals_ = 0;
  double team_formed_s_ = -1.0;
  std::unique_ptr<BusRemoteRobots> remote_robots_;
  std::unique_ptr<RemoteSubproblemLoop> subproblem_;
  std::thread subproblem_thread_;
  int StartSubproblem();  // robot i's part: its subproblem's thread
  std::int64_t origin_ns_ = 0;  // run time = HAL stamp − origin (CAN: the newest first reading)
  std::vector<std::unique_ptr<RobotLoop>> robot_;
  std::unique_ptr<MpcLoop> mpc_;
  std::unique_ptr<PayloadIdLoop> payload_id_;  // [identification] enabled: the payload-id thread's loop
  std::thread payload_id_thread_;
  std::unique_ptr<StepperLoop> stepper_;
  std::unique_ptr<TeamSupervisor> supervisor_;  // the safety machine, requests, the stop sequence
  control::PlanSampleSettings sample_;
  // The scenario's ground (the planner's height map and foothold regions, built from the
  // same terrain geometry as the simulated one): the estimator's foot-height rows and the
  // WBC's contact normals read it. Constant after Setup(), shared read-only by the loops.
  std::unique_ptr<planning::Terrain> ground_;
  std::array<double, 3> goal_{};  // the scenario's goal (set-up); MpcLoop::goal is the live one
  double goal_yaw_ = 0.0;
  ReferenceMotion motion_ = ReferenceMotion::kAuto;  // --motion (the reference source's program)
  bool has_payload_ = false;

  std::unique_ptr<TelemetrySlots> slots_;
  std::vector<int> cpu_list_;  // --cpus, parsed once by StartThreads (the loops, then mpc-robot-<i>)
  int cpu_count_ = 0;
  std::unique_ptr<TelemetryService> telemetry_;
  RunLog run_log_;  // main-thread owned; the loops push into its rings
  std::unique_ptr<BlackBox> black_box_;  // the loops push; main (or the demand path) dumps
  std::string black_box_path_;
  bool trigger_shared_ = false;
  std::unique_ptr<RobotSliceStore> own_slices_;  // robot I's part: its slices (subproblem thread → wbc-I)  // the coordinator's part: the pending trigger went to the robots' parts
  std::unique_ptr<WbcProblemRecorder> problems_;  // --dump-wbc-problems; written by Finish
  void DumpBlackBox(bool force);  // main thread: writes a pending dump (runtime/black_box.h) and says so
  void ShareBlackBoxTrigger();    // a team in several processes: the coordinator's trigger → the robots' parts

  // Threads and their hand-off.
  std::vector<std::thread> threads_;
  std::vector<base::ThreadRequest> requests_;
  std::vector<std::string> thread_names_;
  std::vector<std::string> grant_lines_;  // FormatGrant lines: the loops', then the MPC workers'
  bool all_granted_ = false;
  base::CompletionCounter ready_;       // threads finished their set-up
  base::WakeEvent gate_;                // main → threads: go (or abort)
  std::atomic<bool> abort_{false};
  // The team bus (team_bus.h): the hand-offs between the parts — robot i's ports, the world's
  // ports, the lockstep tick of the runtime (after truth, plan), the end of the loops. This
  // process's own (one process), or the one shared with the team's other processes.
  std::unique_ptr<TeamBus> own_bus_;
  std::unique_ptr<TeamBusMapping> shared_bus_;
  TeamBus* bus_ = nullptr;
  // --mirror-ports: robot i's ports on bus_ (the part's own, or the shared mapping) mirrored
  // to and from the other parts (runtime/port_mirror.h).
  std::unique_ptr<PortMirror> port_mirror_;
  bool own_hold_said_ = false;  // the monitor printed a robot's own hold (once per run)
  int resume_refusals_said_ = 0;  // the sequencer's refusals to resume the monitor printed
  // A part of a team asked to stop (team_runtime.cc, StopAskedOfThePart): robot I's part tells
  // the coordinator's, which stops the team; with no answer it damps on its own, then ends.
  void StopAskedOfThePart();
  std::int64_t stop_asked_ns_ = -1;    // robot I's part: the run time its signal came at
  std::int64_t own_damping_ns_ = -1;   // robot I's part: the run time it began damping on its own
  std::atomic<bool> local_stop_{false};  // robot I's part: its own loops end (not the team's)
  std::array<bool, hal::kMaxRobots> stop_forwarded_{};  // the coordinator's part: per robot  // the coordinator off the bus: robots declared lost
  PeriodCoordinator coordinator_;       // each period's supervisor step and MPC schedule
  base::ThreadGrant coordinator_grant_{};
  std::atomic<std::int64_t> now_ns_{0};  // newest run time (for the monitor)
};

}  // namespace aclm::firmware::team_runtime_detail
