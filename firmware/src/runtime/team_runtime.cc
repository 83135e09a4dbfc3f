// The team runtime's composition (team_runtime.h; docs/firmware.md, docs/runtime.md): set-up
// of every part (runtime/*.h), the RT threads and their start gate, the start of the motors,
// the monitor, teardown and the summary. The loops' work lives in the parts: robot_loop,
// mpc_loop, stepper, team_supervisor, run_log, can_team.
#include "aclm/firmware/team_runtime.h"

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
#include "aclm/firmware/ground_truth.h"
#include "aclm/firmware/command_policy.h"
#include "aclm/firmware/mpc_plan_source.h"
#include "aclm/firmware/operator_requests.h"
#include "aclm/firmware/output_path.h"
#include "aclm/firmware/plan_source.h"
#include "aclm/firmware/config/planner_setup.h"
#include "aclm/firmware/runtime/black_box.h"
#include "aclm/firmware/runtime/can_team.h"
#include "aclm/firmware/runtime/lockstep.h"
#include "aclm/sim_hal/obstacle_monitor.h"
#include "aclm/firmware/runtime/mpc_loop.h"
#include "aclm/firmware/runtime/pose.h"
#include "aclm/firmware/runtime/robot_loop.h"
#include "aclm/firmware/runtime/run_log.h"
#include "aclm/firmware/runtime/stepper.h"
#include "aclm/firmware/runtime/team_supervisor.h"
#include "aclm/firmware/config/scene_setup.h"
#include "aclm/firmware/telemetry.h"
#include "aclm/hal/can/can_backend.h"
#include "aclm/hal/can/can_clock.h"
#include "aclm/sim_hal/render.h"
#include "aclm/sim_hal/sim_robot_hal.h"
#include "aclm/sim_hal/sim_world.h"

namespace aclm::firmware {

namespace {


namespace est = control::estimation;

// ---- signals -------------------------------------------------------------------------------
std::atomic<int> g_signal{0};
extern "C" void OnStopSignal(int sig) { g_signal.store(sig, std::memory_order_relaxed); }
// SIGUSR1: the local, explicit release of a latched operator stop.
std::atomic<int> g_release{0};
extern "C" void OnReleaseSignal(int) { g_release.store(1, std::memory_order_relaxed); }

struct SignalScope {
  struct sigaction old_int {}, old_term {}, old_usr1 {};
  SignalScope() {
    g_signal.store(0);
    g_release.store(0);
    struct sigaction sa {};
    sa.sa_handler = OnStopSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
    struct sigaction ra {};
    ra.sa_handler = OnReleaseSignal;
    sigemptyset(&ra.sa_mask);
    sigaction(SIGUSR1, &ra, &old_usr1);
  }
  ~SignalScope() {
    sigaction(SIGINT, &old_int, nullptr);
    sigaction(SIGTERM, &old_term, nullptr);
    sigaction(SIGUSR1, &old_usr1, nullptr);
  }
};

// ---- records between threads ---------------------------------------------------------------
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
  void Teardown();
  void Summarize(RunResult* r);

  // Thread bodies.
  void WbcThread(RobotLoop* L, int thread_index);
  void MpcThread(int thread_index);
  void StepperThread(int thread_index);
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
  std::int64_t origin_ns_ = 0;  // run time = HAL stamp − origin (CAN: the newest first reading)
  base::CompletionCounter cycle_done_;  // CAN lockstep: every wbc-i has written → stepper
  std::vector<std::unique_ptr<RobotLoop>> robot_;
  std::unique_ptr<MpcLoop> mpc_;
  std::unique_ptr<StepperLoop> stepper_;
  std::unique_ptr<TeamSupervisor> supervisor_;  // the safety machine, requests, the stop sequence
  control::PlanSampleSettings sample_;
  // The scenario's ground (the planner's height map and foothold regions, built from the
  // same terrain geometry as the simulated one): the estimator's foot-height rows and the
  // WBC's contact normals read it. Constant after Setup(), shared read-only by the loops.
  std::unique_ptr<planning::Terrain> ground_;
  std::array<double, 3> goal_{};  // the scenario's goal (set-up); MpcLoop::goal is the live one
  double goal_yaw_ = 0.0;
  bool has_payload_ = false;

  std::unique_ptr<TelemetrySlots> slots_;
  std::vector<int> cpu_list_;  // --cpus, parsed once by StartThreads (the loops, then mpc-robot-<i>)
  int cpu_count_ = 0;
  std::unique_ptr<TelemetryService> telemetry_;
  RunLog run_log_;  // main-thread owned; the loops push into its rings
  std::unique_ptr<BlackBox> black_box_;  // the loops push; main (or the demand path) dumps
  std::string black_box_path_;
  void DumpBlackBox(bool force);  // main thread: writes a pending dump (runtime/black_box.h) and says so

  // Threads and their hand-off.
  std::vector<std::thread> threads_;
  std::vector<base::ThreadRequest> requests_;
  std::vector<std::string> thread_names_;
  base::CompletionCounter ready_;       // threads finished their set-up
  base::WakeEvent gate_;                // main → threads: go (or abort)
  std::atomic<bool> abort_{false};
  std::atomic<bool> stop_{false};       // loops end
  base::WakeEvent tick_;                // lockstep tick of the runtime (after truth, plan)
  std::atomic<std::int64_t> now_ns_{0};  // newest run time (for the monitor)
};

// ---- set-up --------------------------------------------------------------------------------
int TeamRuntime::Setup() {
  if (o_.hal != "sim" && o_.hal != "can") {
    std::fprintf(stderr, "aclm: --hal must be 'sim' or 'can', got '%s'\n", o_.hal.c_str());
    return kExitUsage;
  }
  if (o_.clock != "sim" && o_.clock != "wall") {
    std::fprintf(stderr, "aclm: --clock must be 'sim' or 'wall', got '%s'\n", o_.clock.c_str());
    return kExitUsage;
  }
  sim_ = o_.hal == "sim";
  if (!sim_ && o_.ground_truth) {
    std::fprintf(stderr, "aclm: --ground-truth needs --hal sim\n");
    return kExitUsage;
  }
  lockstep_ = o_.clock == "sim";
  has_stepper_ = sim_ || lockstep_;
  if (o_.duration < 0.0 || !std::isfinite(o_.duration)) {
    std::fprintf(stderr, "aclm: --duration must be ≥ 0 s, got %g\n", o_.duration);
    return kExitUsage;
  }
  try {
    const ConfigSearchPath search = ConfigSearchPath::ForThisProcess(o_.config_dirs);
    scenario_ = o_.config_file.empty() ? ResolveScenario(search, o_.scenario)
                                       : ResolveScenarioFile(search, o_.config_file);
    spec_ = MakeSceneSpec(scenario_, 0.001);
    ground_ = MakePlannerTerrain(scenario_.terrain, ScenarioExtent(scenario_, 4.0));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "aclm: %s\n", e.what());
    return kExitFailure;
  }
  const ScenarioConfig& sc = scenario_.scenario;
  robots_ = static_cast<int>(spec_.robots.size());
  const double duration = o_.duration > 0.0 ? o_.duration : sc.duration;
  // Run times are int64 ns: a duration that does not fit (with room for the loops' sums) is
  // refused, never wrapped (llround of 1e19 ns overflows).
  if (!(duration <= kMaxRunSeconds)) {
    std::fprintf(stderr, "aclm: --duration %g s cannot be represented (at most %g s, about 31 years)\n", duration,
                 kMaxRunSeconds);
    return kExitUsage;
  }
  if (!(o_.mpc_stop_after <= kMaxRunSeconds)) {
    std::fprintf(stderr, "aclm: --mpc-stop-after %g s cannot be represented (at most %g s)\n", o_.mpc_stop_after,
                 kMaxRunSeconds);
    return kExitUsage;
  }
  end_ns_ = static_cast<std::int64_t>(std::llround(duration * 1e9));
  mpc_period_ns_ = static_cast<std::int64_t>(std::llround(1e9 / sc.mpc.rate_hz));
  mpc_latency_ns_ = static_cast<std::int64_t>(std::llround(sc.mpc.latency * 1e9));
  if (mpc_latency_ns_ < 0 || mpc_latency_ns_ >= mpc_period_ns_) {
    std::fprintf(stderr, "aclm: scenario mpc.latency %g s must be in [0, 1/mpc.rate_hz)\n", sc.mpc.latency);
    return kExitUsage;
  }
  mpc_stop_ns_ = o_.mpc_stop_after >= 0.0 ? static_cast<std::int64_t>(std::llround(o_.mpc_stop_after * 1e9)) : -1;
  has_payload_ = !scenario_.payload.name.empty() && sim_;
  if (!sc.waypoints.empty()) {
    goal_ = sc.waypoints.back().position;
    goal_yaw_ = sc.waypoints.back().yaw;
  } else {
    goal_ = sc.start_position;
    goal_yaw_ = sc.start_yaw;
  }

  std::string error;
  if (sim_) {
    sim_hal::SimParams params;
    params.seed = o_.seed;
    params.noise_q = 1e-4 * o_.noise;
    params.noise_dq = 1e-3 * o_.noise;
    params.noise_gyro = 1e-3 * o_.noise;
    params.noise_accel = 1e-2 * o_.noise;
    world_ = sim_hal::SimWorld::Create(spec_, params, &error);
    if (!world_) {
      std::fprintf(stderr, "aclm: scenario '%s': %s\n", sc.name.c_str(), error.c_str());
      return kExitFailure;
    }
    period_ns_ = static_cast<std::int64_t>(std::llround(world_->control_period() * 1e9));
    damping_kd_ = params.fault_damping_kd;
    if (o_.monitor_obstacles) {
      obstacles_ = std::make_unique<sim_hal::ObstacleMonitor>();
      const auto periods = static_cast<std::size_t>(duration / world_->control_period()) + 16;
      if (!obstacles_->Build(world_->model(), world_->index(), periods, &error)) {
        std::fprintf(stderr, "aclm: scenario '%s': obstacle monitor: %s\n", sc.name.c_str(), error.c_str());
        return kExitFailure;
      }
      world_->SetStepObserver(
          [](void* ctx, const mjModel* m, const mjData* d) { static_cast<sim_hal::ObstacleMonitor*>(ctx)->Observe(m, d); },
          obstacles_.get());
    }
  }
  std::string model_path;
  try {
    model_path = ResolveModelPath(scenario_.robot);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "aclm: %s\n", e.what());
    return kExitFailure;
  }

  if (!sim_) {
    std::string can_error;
    std::vector<hal::can::CanBackendConfig> can_configs;
    if (!LoadTeamCanConfigs(CanTeamConfig{o_.can_config, o_.can_interfaces, o_.config_dirs}, robots_, &can_configs,
                            &can_error)) {
      std::fprintf(stderr, "aclm: %s\n", can_error.c_str());
      return kExitFailure;
    }
    // The runtime owns the stop sequence (damping first, then exit frames: CanTeam turns the
    // backends' own exit-on-signal off). The damping command of the state machine uses robot
    // 0's setting (one value for the team).
    can_team_ = std::make_unique<CanTeam>(std::move(can_configs));
    damping_kd_ = can_team_->config(0).damping_kd;
    // The WBC period is the buses' control rate; one rate for the team (one lockstep).
    const double rate = can_team_->config(0).map.control_rate_hz;
    for (int i = 1; i < can_team_->robots(); ++i) {
      if (can_team_->config(i).map.control_rate_hz != rate) {
        std::fprintf(stderr, "aclm: --can-config: robot %d's control_rate_hz %g differs from robot 0's %g\n", i,
                     can_team_->config(i).map.control_rate_hz, rate);
        return kExitFailure;
      }
    }
    period_ns_ = static_cast<std::int64_t>(std::llround(1e9 / rate));
  }

  // Per-robot workspaces.
  const double payload_weight = has_payload_ ? scenario_.payload.mass * 9.81 : 0.0;
  double robot_mass = scenario_.robot.mass;
  control::WbcSettings wbc_settings = scenario_.scenario.tuning.wbc;  // the scenario's [wbc]
  wbc_settings.control_period = static_cast<double>(period_ns_) * 1e-9;
  est::StateEstimatorParams est_params;
  est_params.nominal_dt = wbc_settings.control_period;
  for (int i = 0; i < robots_; ++i) {
    auto L = std::make_unique<RobotLoop>();
    L->config.index = i;
    L->config.robots = robots_;
    L->config.sim = sim_;
    L->config.ground_truth = o_.ground_truth;
    L->config.nan_drill_at = o_.nan_drill_at;
    L->config.damping_kd = damping_kd_;
    L->config.period_ns = period_ns_;
    L->config.ground = ground_.get();
    L->links.now_ns = &now_ns_;
    auto wbc_model = control::RobotModel::Load(model_path, &error);
    auto est_model = wbc_model ? control::RobotModel::Load(model_path, &error) : nullptr;
    if (!wbc_model || !est_model) {
      std::fprintf(stderr, "aclm: robot model: %s\n", error.c_str());
      return kExitFailure;
    }
    robot_mass = wbc_model->total_mass();
    L->wbc = std::make_unique<control::Wbc>(std::move(wbc_model), wbc_settings);
    L->estimator = std::make_unique<est::StateEstimator>(std::move(est_model), est_params);
    L->plan = std::make_unique<control::Plan>();
    L->config.payload_share = payload_weight / robots_;
    if (sim_) {
      L->sim_hal = std::make_unique<sim_hal::SimRobotHal>(world_.get(), i);
      L->hal = L->sim_hal.get();
    }
    robot_.push_back(std::move(L));
  }
  sample_.mass = robot_mass;
  for (auto& L : robot_) L->config.sample = sample_;
  if (o_.record_series) {
    if (!sim_ || o_.log.empty()) {
      std::fprintf(stderr, "aclm: record_series needs --hal sim and a --log file (the series come from its rows)\n");
      return kExitUsage;
    }
  }

  // Initial state: estimator initialised at the scenario placement; nominal poses for the
  // reference from the WBC's kinematics at that state.
  if (sim_) {
    for (auto& L : robot_) {
      (void)L->hal->Read(&L->state);
      world_->CalcRobotTruth(L->config.index, &L->truth);
      const sim_hal::RobotPlacement& pl = spec_.robots[static_cast<std::size_t>(L->config.index)];
      if (L->estimator->Initialize(L->state, pl.x, pl.y, pl.ground_z + 0.04) != est::EstimatorStatus::kOk) {
        std::fprintf(stderr, "aclm: robot %d: estimator initialisation failed\n", L->config.index);
        return kExitFailure;
      }
      L->estimate = L->estimator->estimate();
      if (o_.ground_truth) {
        BaseFromTruth(L->truth, &L->base);
      } else {
        est::ToBaseState(L->estimate, &L->base);
      }
      L->truth_in.Write(L->truth);
    }
  }
  mpc_ = std::make_unique<MpcLoop>();
  mpc_->plan = std::make_unique<control::Plan>();
  mpc_->period_s = static_cast<double>(mpc_period_ns_) * 1e-9;
  mpc_->config.robots = robots_;
  mpc_->config.period_ns = mpc_period_ns_;
  mpc_->config.latency_ns = mpc_latency_ns_;
  mpc_->config.stop_ns = mpc_stop_ns_;
  mpc_->config.control_period_ns = period_ns_;
  mpc_->config.observe_nan_drill_at = o_.observe_nan_drill_at;
  mpc_->config.plan_nan_drill_at = o_.plan_nan_drill_at;
  mpc_->config.stall_after_s = o_.hooks.stall_mpc_after_s;
  mpc_->config.lockstep_timeout_s = o_.lockstep_timeout_s;
  for (auto& L : robot_) {
    mpc_->links.observed_in[static_cast<std::size_t>(L->config.index)] = &L->observed_out;
    mpc_->links.plan_out[static_cast<std::size_t>(L->config.index)] = &L->plan_in;
  }
  mpc_->links.now_ns = &now_ns_;
  mpc_->goal = goal_;
  mpc_->goal_yaw = goal_yaw_;
  stepper_ = std::make_unique<StepperLoop>();
  slots_ = std::make_unique<TelemetrySlots>();
  for (auto& L : robot_) L->links.telemetry = slots_.get();
  mpc_->links.telemetry = slots_.get();
  TeamSupervisorConfig sup;
  sup.robots = robots_;
  sup.safety = sc.safety;  // the scenario's [safety] table, as read
  sup.requests = RequestArbiterSettings{o_.auto_carry, o_.auto_rearm};
  sup.stop_on_fault = o_.stop_on_fault;
  sup.shutdown_damping_s = o_.shutdown_damping_s;
  SupervisorLinks links;
  for (auto& L : robot_) {
    links.robot[static_cast<std::size_t>(L->config.index)] = SupervisorRobotLink{&L->safety_out, &L->mode, &L->hal_reset};
  }
  links.plan_stamp_ns = &mpc_->plan_stamp_ns;
  links.mpc_consecutive_overruns = &mpc_->consecutive_overruns;
  links.slots = slots_.get();
  links.stop_signal = &g_signal;
  links.release_signal = &g_release;
  links.log_transitions = run_log_.transitions_ring();
  // The black box: its rings exist before any loop runs (a dump needs no allocation).
  black_box_path_ = !o_.black_box.empty() ? o_.black_box : (sim_ ? std::string() : std::string("aclm-blackbox.bin"));
  if (!black_box_path_.empty()) {
    BlackBoxConfig bc;
    bc.robots = robots_;
    bc.period_ns = period_ns_;
    bc.mpc_period_ns = mpc_period_ns_;
    bc.path = black_box_path_;
    black_box_ = std::make_unique<BlackBox>(bc);
    for (auto& L : robot_) L->links.black_box = black_box_->wbc(L->config.index);
    mpc_->links.black_box = black_box_->mpc();
    links.black_box = black_box_.get();
  }
  supervisor_ = std::make_unique<TeamSupervisor>(sup, links);
  slots_->transitions = supervisor_->telemetry_transitions();

  // Outputs: refused now, before any thread starts or any motor is activated.
  // (--render is written only with the simulated HAL, --plot only from a --log.)
  const std::string none;
  for (const auto& [flag, path] : {std::pair<const char*, const std::string*>{"--render", sim_ ? &o_.render : &none},
                                   {"--plot", o_.log.empty() ? &none : &o_.plot}, {"--json", &o_.json},
                                   {"--blackbox", &black_box_path_}}) {
    if (!CheckOutputWritable(flag, *path, &error)) {
      std::fprintf(stderr, "aclm: %s (refused before the motors are activated)\n", error.c_str());
      return kExitFailure;
    }
  }
  RunLogConfig lc;
  lc.robots = robots_;
  lc.payload = has_payload_;
  lc.payload_ring = sim_;
  lc.csv = o_.log;
  lc.record_series = o_.record_series;
  lc.series_periods = static_cast<std::size_t>(end_ns_ / period_ns_) + 2;
  lc.quiet = o_.quiet;
  if (!run_log_.Open(lc, &error)) {
    std::fprintf(stderr, "aclm: %s (refused before the motors are activated)\n", error.c_str());
    return kExitFailure;
  }
  for (auto& L : robot_) L->links.log = run_log_.robot_rows(L->config.index);
  // The stepper's configuration and hand-offs (every part exists now).
  StepperConfig& stc = stepper_->config;
  stc.robots = robots_;
  stc.lockstep = lockstep_;
  stc.payload = has_payload_;
  stc.period_ns = period_ns_;
  stc.end_ns = end_ns_;
  stc.lockstep_timeout_s = o_.lockstep_timeout_s;
  stc.hal_fault_drill_at = sim_ ? o_.hal_fault_drill_at : -1.0;
  StepperLinks& stl = stepper_->links;
  stl.world = world_.get();
  stl.can_team = can_team_.get();
  stl.supervisor = supervisor_.get();
  stl.mpc = mpc_.get();
  for (auto& L : robot_) stl.truth_out[static_cast<std::size_t>(L->config.index)] = &L->truth_in;
  stl.payload_log = run_log_.payload_rows();
  stl.backpressure = robot_[0]->links.log;
  stl.cycle_done = &cycle_done_;
  stl.tick = &tick_;
  stl.stop = &stop_;
  stl.obstacles = obstacles_.get();
  return kExitOk;
}

// ---- thread plumbing -----------------------------------------------------------------------
void TeamRuntime::Prologue(int thread_index, const base::ThreadRequest& req, base::ThreadGrant* grant) {
  *grant = base::ApplyToCurrentThread(req);
  base::PrefaultStack(256 * 1024);
  (void)thread_index;
  ready_.Arrive();
}

bool TeamRuntime::WaitGate() {
  (void)gate_.WaitForChange(0);
  return !abort_.load(std::memory_order_acquire);
}

void TeamRuntime::Epilogue(int thread_index) {
  if (o_.hooks.rt_thread_finished) o_.hooks.rt_thread_finished(o_.hooks.ctx, thread_index);
}

int TeamRuntime::StartThreads() {
  // The --cpus order: wbc-0 … wbc-R−1, mpc, stepper (sim HAL, or CAN lockstep), then the
  // plan source's mpc-robot-<i> workers (assigned where the plan source is made); the list wraps.
  std::vector<int>& cpus = cpu_list_;
  cpus.assign(64, -1);
  int& ncpu = cpu_count_;
  ncpu = 0;
  if (!o_.cpus.empty()) {
    ncpu = base::ParseCpuList(o_.cpus.c_str(), cpus.data(), 64);
    if (ncpu <= 0) {
      std::fprintf(stderr, "aclm: --cpus '%s' is not a CPU list such as 0,1 or 0-3\n", o_.cpus.c_str());
      return kExitUsage;
    }
  }
  const int nthreads = robots_ + 1 + (has_stepper_ ? 1 : 0);
  auto cpu_of = [&](int t) { return ncpu > 0 ? cpus[static_cast<std::size_t>(t % ncpu)] : -1; };
  thread_names_.clear();
  for (int i = 0; i < robots_; ++i) thread_names_.push_back("wbc-" + std::to_string(i));
  thread_names_.push_back("mpc");
  if (has_stepper_) thread_names_.push_back("stepper");
  requests_.assign(static_cast<std::size_t>(nthreads), base::ThreadRequest{});
  for (int t = 0; t < nthreads; ++t) {
    base::ThreadRequest& r = requests_[static_cast<std::size_t>(t)];
    r.name = thread_names_[static_cast<std::size_t>(t)].c_str();
    r.cpu = cpu_of(t);
    r.fifo = o_.rt;
    r.priority = t < robots_ ? 80 : (t == robots_ ? 60 : 85);
  }
  for (auto& L : robot_) L->cpu = cpu_of(L->config.index);
  mpc_->cpu = cpu_of(robots_);
  stepper_->cpu = has_stepper_ ? cpu_of(robots_ + 1) : -1;

  ready_.Reset(static_cast<std::uint32_t>(nthreads));
  threads_.reserve(static_cast<std::size_t>(nthreads));
  // A thread that cannot be created (std::system_error) ends the start-up cleanly: the
  // threads already made are released through the abort gate and joined by the caller —
  // never std::terminate. No motor is active yet.
  try {
    for (int i = 0; i < robots_; ++i) {
      RobotLoop* L = robot_[static_cast<std::size_t>(i)].get();
      if (o_.hooks.fail_thread_creation == static_cast<int>(threads_.size())) {
        throw std::system_error(std::make_error_code(std::errc::resource_unavailable_try_again), "drill");
      }
      threads_.emplace_back([this, L, i] { WbcThread(L, i); });
    }
    if (o_.hooks.fail_thread_creation == static_cast<int>(threads_.size())) {
      throw std::system_error(std::make_error_code(std::errc::resource_unavailable_try_again), "drill");
    }
    threads_.emplace_back([this] { MpcThread(robots_); });
    if (sim_) {
      threads_.emplace_back([this] { StepperThread(robots_ + 1); });
    } else if (lockstep_) {
      cycle_done_.Reset(static_cast<std::uint32_t>(robots_));
      threads_.emplace_back([this] { CanStepperThread(robots_ + 1); });
    }
  } catch (const std::system_error& e) {
    std::fprintf(stderr, "aclm: cannot create RT thread %s: %s\n",
                 thread_names_[threads_.size()].c_str(), e.what());
    return kExitFailure;  // Run() aborts the gate and joins what was created
  }
  (void)ready_.Wait();
  return kExitOk;
}

// ---- threads -------------------------------------------------------------------------------
void TeamRuntime::WbcThread(RobotLoop* L, int thread_index) {
  Prologue(thread_index, requests_[static_cast<std::size_t>(thread_index)], &L->grant);
  if (!WaitGate()) return;
  if (o_.hooks.rt_thread_started) o_.hooks.rt_thread_started(o_.hooks.ctx, thread_index);
  if (lockstep_) {
    std::uint32_t seen = tick_.generation();
    while (!stop_.load(std::memory_order_acquire)) {
      if (o_.hooks.stall_wbc_after_s >= 0.0 && L->config.index == robots_ - 1 &&
          static_cast<double>(now_ns_.load(std::memory_order_relaxed)) * 1e-9 >= o_.hooks.stall_wbc_after_s) {
        for (;;) pause();  // drill: the cycle never ends (ends with the process)
      }
      RunRobotCycle(L);
      if (!sim_) cycle_done_.Arrive();  // CAN: the commands are on the wire (the sim HAL counts its own)
      const timespec dl = LockstepDeadline(2.0);
      ACLM_DEMAND(tick_.WaitForChange(seen, &dl) == base::RtStatus::kOk,
                  "lockstep wait timed out: a wbc thread waited too long for the stepper");
      seen = tick_.generation();
    }
  } else {
    base::PeriodicTimer timer(period_ns_);
    timer.Start();
    while (!stop_.load(std::memory_order_acquire)) {
      const base::RtStatus ws = timer.WaitNext();
      (void)ws;
      if (stop_.load(std::memory_order_acquire)) break;
      L->hist[kStageWake].Record(timer.last_wake_latency_ns());
      RunRobotCycle(L);
      L->overruns = timer.overruns();
      if (!sim_ && L->config.index == 0) {
        const std::int64_t now = L->state.stamp_ns;
        supervisor_->Step(now);
        if (now >= end_ns_ && end_ns_ > 0) supervisor_->EndByDuration(now);
        if (supervisor_->stop_at_ns() >= 0) stop_.store(true, std::memory_order_release);
      }
    }
  }
  Epilogue(thread_index);
}

void TeamRuntime::MpcThread(int thread_index) {
  Prologue(thread_index, requests_[static_cast<std::size_t>(thread_index)], &mpc_->grant);
  const std::uint32_t gen0 = mpc_->start.generation();
  if (!WaitGate()) return;
  if (o_.hooks.rt_thread_started) o_.hooks.rt_thread_started(o_.hooks.ctx, thread_index);
  if (lockstep_) {
    RunMpcLockstep(mpc_.get(), gen0, stop_);
  } else {
    RunMpcPeriodic(mpc_.get(), stop_);
  }
  Epilogue(thread_index);
}

void TeamRuntime::StepperThread(int thread_index) {
  Prologue(thread_index, requests_[static_cast<std::size_t>(thread_index)], &stepper_->grant);
  if (!WaitGate()) return;
  if (o_.hooks.rt_thread_started) o_.hooks.rt_thread_started(o_.hooks.ctx, thread_index);
  RunSimStepper(stepper_.get());
  Epilogue(thread_index);
}

void TeamRuntime::CanStepperThread(int thread_index) {
  Prologue(thread_index, requests_[static_cast<std::size_t>(thread_index)], &stepper_->grant);
  if (!WaitGate()) return;
  if (o_.hooks.rt_thread_started) o_.hooks.rt_thread_started(o_.hooks.ctx, thread_index);
  RunCanLockstepStepper(stepper_.get());
  Epilogue(thread_index);
}

// ---- the run -------------------------------------------------------------------------------
int TeamRuntime::Run(RunResult* result) {
  SignalScope signals;
  int rc = Setup();
  if (rc != kExitOk) return rc;
  const bool locked = base::LockAllMemory() == base::RtStatus::kOk;

  rc = StartThreads();
  if (rc != kExitOk) {
    abort_.store(true);
    gate_.Signal();
    for (std::thread& t : threads_) t.join();
    return rc;
  }
  // What the OS granted, per RT thread.
  bool all_granted = locked;
  std::vector<std::string> grant_lines;
  auto add_grant = [&](const base::ThreadGrant& g) {
    char line[160];
    base::FormatGrant(g, line, sizeof(line));
    grant_lines.emplace_back(line);
    all_granted = all_granted && g.all_granted();
  };
  for (auto& L : robot_) add_grant(L->grant);
  add_grant(mpc_->grant);
  if (has_stepper_) add_grant(stepper_->grant);
  if (!o_.quiet) {
    std::printf("aclm: threads (policy, priority, CPUs as granted):\n");
    for (const std::string& g : grant_lines) std::printf("  %s\n", g.c_str());
    std::printf("  memory: %s\n", locked ? "mlockall granted, stacks pre-faulted"
                                         : "mlockall REFUSED (pages may fault on deadlines)");
  }
  if (result) {
    result->grants = grant_lines;
    result->all_rt_granted = all_granted;
  }
  if (!sim_ && !all_granted && !o_.allow_non_rt) {
    std::fprintf(stderr,
                 "aclm: refusing to drive motors: a requested real-time setting was not granted "
                 "(see the lines above); fix it (root, --cpus, ulimit -l) or pass --allow-non-rt\n");
    if (result) result->rt_refused = true;
    abort_.store(true);
    gate_.Signal();
    for (std::thread& t : threads_) t.join();
    return kExitRtRefused;
  }

  // Telemetry and commands (non-RT threads), before any motor is activated. With the
  // simulated HAL a failure only disables them; with --hal can the robots would run with no
  // command channel (no remote stop), so it is refused.
  if (o_.telemetry) {
    TelemetryConfig tc;
    // --lcm-url wins over the scenario's [telemetry] lcm_url; the rate is the scenario's.
    tc.lcm_url = o_.lcm_url.empty() ? scenario_.scenario.telemetry.lcm_url : o_.lcm_url;
    tc.rate_hz = scenario_.scenario.telemetry.rate_hz;
    tc.robots = robots_;  // the command validator's team size (a stop for robot R−1 is valid)
    tc.loops = static_cast<int>(kMpcLoopId) + 1;
    ApplyCommandPolicy(scenario_.scenario.commands, !sim_, o_.insecure_commands, &tc);
    telemetry_ = std::make_unique<TelemetryService>(tc, slots_.get());
    std::string error;
    if (!telemetry_->Start(&error)) {
      telemetry_.reset();
      if (!sim_) {
        std::fprintf(stderr, "aclm: --hal can: LCM failed to start (%s): refusing to drive motors without a "
                     "command channel (fix the route, see aclm doctor, or pass --no-telemetry deliberately)\n",
                     error.c_str());
        abort_.store(true);
        gate_.Signal();
        for (std::thread& t : threads_) t.join();
        return kExitFailure;
      }
      std::fprintf(stderr, "aclm: telemetry disabled: %s\n", error.c_str());
    }
  }

  // CAN: open the buses and hand the motors over (motor mode) only now.
  if (!sim_) {
    std::string error;
    if (!can_team_->Open(lockstep_, CanLockstepSettings{}, &error)) {
      std::fprintf(stderr, "aclm: --hal can: %s\n", error.c_str());
      abort_.store(true);
      gate_.Signal();
      for (std::thread& t : threads_) t.join();
      return kExitFailure;
    }
    for (auto& L : robot_) {
      L->can_hal = can_team_->hal(L->config.index);
      L->hal = L->can_hal;
    }
  }
  // CAN: the common start, the newest reading (lockstep: every robot's clock moves there).
  // Taken twice: from a zero-gain poll before the motors are activated (the nominal pose the
  // plan source is made from), then from the activation handshake's replies.
  auto can_start = [&](bool poll) {
    std::int64_t start = std::numeric_limits<std::int64_t>::min();
    for (auto& L : robot_) {
      if (poll) (void)L->can_hal->Poll();
      (void)L->hal->Read(&L->state);
      start = std::max(start, L->state.stamp_ns);
      if (hal::can::LockstepCanClock* c = can_team_->lockstep_clock(L->config.index)) start = std::max(start, c->NowNs());
    }
    origin_ns_ = start;
    for (auto& L : robot_) L->config.origin_ns = start;
    stepper_->config.origin_ns = start;
    for (auto& L : robot_) {
      if (hal::can::LockstepCanClock* c = can_team_->lockstep_clock(L->config.index)) c->AdvanceTo(start);
      L->state.stamp_ns = 0;
      const sim_hal::RobotPlacement& pl = spec_.robots[static_cast<std::size_t>(L->config.index)];
      (void)L->estimator->Initialize(L->state, pl.x, pl.y, pl.ground_z + 0.04);
      L->estimate = L->estimator->estimate();
      est::ToBaseState(L->estimate, &L->base);
    }
  };
  if (!sim_) can_start(true);
  // Plan source (the one line that picks the MPC).
  std::vector<control::RobotNominal> nominal;
  for (auto& L : robot_) {
    ComputeNominal(L.get());
    nominal.push_back(L->nominal);
    StandReference(*L, sample_.mass, L->nominal.p_com, &L->hold);
    L->ref = L->hold;
  }
  {
    ReferenceSourceSettings rs;
    const ScenarioConfig& sc = scenario_.scenario;
    rs.reference.mass = sample_.mass;
    rs.reference.payload_share = robot_[0]->config.payload_share;
    rs.reference.nodes = std::min(control::kPlanMaxNodes, static_cast<int>(std::llround(sc.mpc.horizon / sc.mpc.dt)));
    rs.reference.node_dt = sc.mpc.dt;
    rs.reference.walk_speed = sc.speed;
    rs.reference.swing_s = sc.gait.swing;
    rs.reference.double_support_s = std::max(0.0, 0.5 * sc.gait.cycle - sc.gait.swing);
    rs.reference.swing_apex = sc.gait.swing_apex;
    rs.reference.trot_in_place_s = 1.0;
    const Eigen::Vector3d d(goal_[0] - sc.start_position[0], goal_[1] - sc.start_position[1], 0.0);
    rs.reference.walk_distance = d.norm();
    rs.reference.enable_walk = d.norm() > 1e-3;
    rs.reference.enable_trot = sc.gait.type == "trot";
    if (d.norm() > 1e-3) rs.reference.walk_direction = d.normalized();
    rs.payload_start = sc.start_position;
    rs.payload_yaw = sc.start_yaw;
    if (o_.planner == "mpc" && !scenario_.payload.name.empty()) {
      PlannerScene scene;
      std::string error;
      try {
        scene = MakePlannerScene(scenario_, planning::SolverKind::kDistributed);
      } catch (const ConfigError& e) {
        error = e.what();
      }
      // mpc-robot-<i> follow wbc-0..R−1, mpc, stepper in the --cpus order (the list wraps);
      // with --rt they run SCHED_FIFO at the mpc thread's priority (it waits on them).
      const int first = robots_ + 1 + (has_stepper_ ? 1 : 0);
      for (int i = 0; i < robots_; ++i) {
        scene.setup.cpus[static_cast<std::size_t>(i)] =
            cpu_count_ > 0 ? cpu_list_[static_cast<std::size_t>((first + i) % cpu_count_)] : -1;
      }
      scene.setup.worker_fifo = o_.rt;
      scene.setup.worker_priority = 60;
      if (error.empty()) {
        try {  // its mpc-robot-<i> workers: a thread that cannot be created is an error here
          mpc_->source = MakeMpcPlanSource(std::move(scene), MpcSourceSettings{}, nominal.data(), robots_, &error);
        } catch (const std::system_error& e) {
          error = std::string("cannot create the MPC worker threads: ") + e.what();
        }
      }
      if (!mpc_->source) {
        std::fprintf(stderr, "aclm: planner: %s\n", error.c_str());
        abort_.store(true);
        gate_.Signal();
        for (std::thread& t : threads_) t.join();
        return kExitFailure;
      }
      // The workers' grants, as for the loops above.
      std::array<base::ThreadGrant, planning::kMaxRobots> wg{};
      const int n = mpc_->source->WorkerGrants(wg.data(), static_cast<int>(wg.size()));
      for (int i = 0; i < n; ++i) {
        char line[160];
        base::FormatGrant(wg[static_cast<std::size_t>(i)], line, sizeof(line));
        if (!o_.quiet) std::printf("  %s\n", line);
        grant_lines.emplace_back(line);
        all_granted = all_granted && wg[static_cast<std::size_t>(i)].all_granted();
      }
    } else {
      mpc_->source = MakeReferencePlanSource(rs, nominal.data(), robots_);
    }
  }

  if (o_.hooks.setup_step) o_.hooks.setup_step(o_.hooks.ctx, "plan source");
  // The motors are activated only now, once the plan source exists: between the handshake
  // and the first loop tick nothing slow runs (the drivers' watchdog is ≈ 25 ms).
  for (auto& L : robot_) {
    const hal::HalStatus a = L->hal->Activate();
    if (a != hal::HalStatus::kOk) {
      std::fprintf(stderr, "aclm: robot %d: HAL activation failed: %s\n", L->config.index, hal::ToString(a));
      abort_.store(true);
      gate_.Signal();
      for (std::thread& t : threads_) t.join();
      for (auto& R : robot_) (void)R->hal->Deactivate();
      return kExitFailure;
    }
  }
  if (o_.hooks.setup_step) o_.hooks.setup_step(o_.hooks.ctx, "motors active");
  // A failed ACLM_DEMAND from now on damps every CAN motor before the process ends (the
  // registration is undone when Run returns, before the backends are destroyed).
  struct SafeStopScope {
    CanTeam* team;
    ~SafeStopScope() {
      if (team) team->ReleaseSafeStop();
    }
  } safe_stop{can_team_.get()};
  if (can_team_) can_team_->InstallSafeStop();
  // A failed ACLM_DEMAND writes the black box after the safe stop's damping.
  struct DemandRecorderScope {
    BlackBox* box;
    ~DemandRecorderScope() {
      if (box) box->ReleaseDemandRecorder();
    }
  } demand_recorder{black_box_.get()};
  if (black_box_) black_box_->InstallDemandRecorder();
  if (!sim_) can_start(false);

  // Goals: the MPC follows them once it has a plan; the reference source never does.
  slots_->goal_state.store(o_.planner == "mpc" && !scenario_.payload.name.empty() ? TelemetrySlots::kGoalsNotYet
                                                                                  : TelemetrySlots::kGoalsUnsupported);
  if (!o_.quiet) {
    std::printf("aclm: scenario %s, %d robot(s), hal %s, clock %s, %.1f s, WBC %.0f Hz, MPC %.0f Hz (%s)%s\n",
                scenario_.scenario.name.c_str(), robots_, o_.hal.c_str(), o_.clock.c_str(),
                static_cast<double>(end_ns_) * 1e-9, 1e9 / static_cast<double>(period_ns_),
                1e9 / static_cast<double>(mpc_period_ns_), mpc_->source->name(),
                o_.ground_truth ? ", ground-truth base state" : "");
    std::fflush(stdout);
  }

  // Go.
  if (o_.hooks.setup_step) o_.hooks.setup_step(o_.hooks.ctx, "go");
  gate_.Signal();
  std::int64_t next_progress_ns = 1'000'000'000;
  std::int64_t next_flush_ns = base::MonotonicNowNs() + 1'000'000'000;
  bool signal_dumped = false;
  while (!stop_.load(std::memory_order_acquire)) {
    const timespec ts{0, 20'000'000};
    nanosleep(&ts, nullptr);
    // The CSV is flushed on every mode change and once a second (a killed run loses at most
    // its last second).
    const std::size_t seen = run_log_.transitions().size();
    run_log_.DrainTransitions();
    run_log_.Drain();
    if (run_log_.transitions().size() != seen || base::MonotonicNowNs() >= next_flush_ns) {
      run_log_.Flush();
      next_flush_ns = base::MonotonicNowNs() + 1'000'000'000;
    }
    if (black_box_) {
      if (!signal_dumped && g_signal.load(std::memory_order_relaxed) != 0) {
        signal_dumped = true;
        black_box_->Trigger(BlackBoxReason::kSignal, -1, now_ns_.load(std::memory_order_relaxed),
                            g_signal.load() == SIGINT ? "SIGINT" : "SIGTERM");
      }
      if (slots_->black_box_requested.exchange(false, std::memory_order_acq_rel)) {
        black_box_->Trigger(BlackBoxReason::kRequest, -1, now_ns_.load(std::memory_order_relaxed),
                            "operator request over LCM (lcmt_mode_request 7)");
      }
      DumpBlackBox(false);
    }
    const std::int64_t now = now_ns_.load(std::memory_order_relaxed);
    if (!o_.quiet && now >= next_progress_ns) {
      next_progress_ns += 1'000'000'000;
      std::printf("  t = %5.1f s", static_cast<double>(now) * 1e-9);
      for (auto& L : robot_) {
        std::printf("  r%d %s x %.2f z %.2f", L->config.index, ToString(static_cast<Mode>(L->mode.load())),
                    L->progress_x.load(std::memory_order_relaxed), L->progress_z.load(std::memory_order_relaxed));
      }
      if (has_payload_) std::printf("  payload x %.2f", stepper_->payload_x.load(std::memory_order_relaxed));
      std::printf("\n");
      std::fflush(stdout);
    }
  }
  // The loops have ended: wake anything still waiting, join.
  tick_.Signal();
  mpc_->start.Signal();
  for (std::thread& t : threads_) t.join();
  threads_.clear();
  run_log_.DrainTransitions();
  run_log_.Drain();
  run_log_.Flush();
  if (black_box_) DumpBlackBox(true);

  // Motors: damping was commanded by the stop sequence; now leave motor mode.
  for (auto& L : robot_) {
    const hal::HalStatus d = L->hal->Deactivate();
    if (!o_.quiet) {
      std::printf("aclm: robot %d: motors deactivated (exit motor mode): %s\n", L->config.index, hal::ToString(d));
    }
  }
  if (telemetry_) {
    telemetry_->PublishOnce(now_ns_.load());
    telemetry_->Stop();
  }
  run_log_.CloseCsv();
  if (!o_.render.empty() && sim_) {
    sim_hal::RenderOptions ro;
    std::string error;
    if (!sim_hal::RenderToPng(world_->model(), world_->data(), ro, o_.render, &error)) {
      std::fprintf(stderr, "aclm: --render: %s\n", error.c_str());
    } else if (!o_.quiet) {
      std::printf("aclm: rendered %s\n", o_.render.c_str());
    }
  }
  if (!o_.plot.empty() && !o_.log.empty()) WriteRunPlot(o_.log, o_.plot, o_.quiet);
  RunResult local;
  RunResult* r = result ? result : &local;
  r->grants = grant_lines;
  r->all_rt_granted = all_granted;
  r->stopped_by_signal = supervisor_->stop_requested() && !supervisor_->stopped_on_fault();
  Summarize(r);
  // A run that ends with a non-zero status leaves its black box (unless a dump was written).
  if (black_box_ && r->exit_code != kExitOk && black_box_->dumps() == 0) {
    char cause[96];
    std::snprintf(cause, sizeof(cause), "the run ended with exit status %d", r->exit_code);
    black_box_->Trigger(BlackBoxReason::kExit, -1, now_ns_.load(), cause);
    DumpBlackBox(true);
  }
  if (black_box_) r->black_box_dumps = black_box_->dumps();
  return r->exit_code;
}

void TeamRuntime::DumpBlackBox(bool force) {
  std::string error;
  const std::string path = black_box_->DumpPending(now_ns_.load(std::memory_order_relaxed), force, &error);
  if (!error.empty()) std::fprintf(stderr, "aclm: %s\n", error.c_str());
  if (!path.empty()) {
    // Always printed (also with --quiet): an operator must find the file.
    std::printf("aclm: black box written: %s\n", path.c_str());
    std::fflush(stdout);
  }
}

void TeamRuntime::Summarize(RunResult* r) {
  r->robots = robots_;
  r->sim_time = static_cast<double>(now_ns_.load()) * 1e-9;
  r->mpc_solves = mpc_->solves;
  r->mpc_failures = mpc_->failures;
  r->mpc_rejected_observations = mpc_->rejected_observations;
  r->mpc_rejected_plans = mpc_->rejected_plans;
  r->plans_published = mpc_->plans_published.load();
  r->stepper_steps = stepper_->steps;
  r->trace_hash = stepper_->hash;
  r->transitions = run_log_.transitions();
  bool any_fault = false;
  for (auto& L : robot_) {
    RobotSummary s = L->summary;
    s.base_err_mean = L->base_err_n > 0 ? L->base_err_sum / static_cast<double>(L->base_err_n) : 0.0;
    s.final_mode = supervisor_->safety().mode(L->config.index);
    if (can_team_) s.can = can_team_->Summary(L->config.index);
    for (const Transition& tr : run_log_.transitions()) {
      if (tr.robot == L->config.index && (tr.to == Mode::kFault || tr.why == Trigger::kTeammateFault)) {
        s.last_fault = tr.reason.data();
      }
    }
    any_fault = any_fault || s.final_mode == Mode::kFault;
    r->robot[static_cast<std::size_t>(L->config.index)] = s;
    r->wbc_iterations[static_cast<std::size_t>(L->config.index)] = L->iterations;
  }
  if (has_payload_) {
    const double dx = stepper_->payload_final[0] - mpc_->goal[0], dy = stepper_->payload_final[1] - mpc_->goal[1];
    r->goal_pos_err = std::sqrt(dx * dx + dy * dy);
    r->goal_yaw_err = std::abs(WrapPi(stepper_->payload_final[5] - mpc_->goal_yaw));
  }
  r->goal = mpc_->goal;
  r->goal_yaw = mpc_->goal_yaw;
  r->payload_track_pos_max = run_log_.stats().payload_track_pos_max;
  if (o_.record_series) r->series = run_log_.TakeSeries();
  r->payload_track_ang_max = run_log_.stats().payload_track_ang_max;
  r->joint_margin_min = run_log_.stats().joint_margin_min;
  r->payload_final = stepper_->payload_final;
  if (obstacles_) {
    ObstacleReport& q = r->obstacles;
    const sim_hal::ObstacleMonitor& mon = *obstacles_;
    q.monitored = true;
    q.robots = mon.robots();
    q.payload = mon.has_payload();
    q.obstacles.clear();
    for (const sim_hal::TerrainCylinder& c : spec_.terrain.cylinders) q.obstacles.push_back({c.x, c.y, c.radius});
    q.clearance.assign(static_cast<std::size_t>(mon.bodies()), {});
    q.clearance_t.assign(static_cast<std::size_t>(mon.bodies()), {});
    q.clearance_geom.assign(static_cast<std::size_t>(mon.bodies()), {});
    q.contact_steps.clear();
    q.first_contact_t.clear();
    for (int b = 0; b < mon.bodies(); ++b) {
      for (int o = 0; o < mon.obstacles(); ++o) {
        q.clearance[static_cast<std::size_t>(b)].push_back(mon.clearance(b, o).min);
        q.clearance_t[static_cast<std::size_t>(b)].push_back(mon.clearance(b, o).t_min);
        const int g = mon.clearance(b, o).geom;
        const char* body = g >= 0 ? mj_id2name(world_->model(), mjOBJ_BODY, world_->model()->geom_bodyid[g]) : nullptr;
        q.clearance_geom[static_cast<std::size_t>(b)].push_back(body != nullptr ? body : "");
      }
      q.contact_steps.push_back(mon.contact_steps(b));
      q.first_contact_t.push_back(mon.first_contact_t(b));
    }
    q.physics_steps = mon.steps();
    q.t = mon.series_t();
    q.robots_min = mon.series_robots();
    q.payload_min = mon.series_payload();
    q.cbf_solves = mpc_->cbf_solves;
    q.cbf_active = mpc_->cbf_active;
    q.cbf_active_robot = mpc_->cbf_active_robot;
    q.cbf_active_payload = mpc_->cbf_active_payload;
    q.cbf_min_robot = mpc_->cbf_min_robot;
    q.cbf_min_payload = mpc_->cbf_min_payload;
    q.cbf_active_argument = kCbfActiveArgument;
  }
  if (telemetry_) {
    r->telemetry_published = static_cast<std::int64_t>(telemetry_->counters().published.load());
    r->telemetry_failures = static_cast<std::int64_t>(telemetry_->counters().publish_failures.load());
  }
  // Loop profiles.
  r->loops.clear();
  for (auto& L : robot_) {
    LoopProfile lp;
    lp.name = "wbc-" + std::to_string(L->config.index);
    lp.period_s = static_cast<double>(period_ns_) * 1e-9;
    lp.iterations = L->iterations;
    lp.overruns = L->overruns;
    for (int s = 0; s < kWbcStages; ++s) {
      if (L->hist[static_cast<std::size_t>(s)].count() == 0) continue;
      lp.stages.push_back(StageProfile{kWbcStageNames[s], "us", L->hist[static_cast<std::size_t>(s)]});
    }
    r->loops.push_back(std::move(lp));
  }
  {
    LoopProfile lp;
    lp.name = "mpc";
    lp.period_s = mpc_->period_s;
    lp.iterations = mpc_->solves;
    lp.overruns = mpc_->overruns;
    for (int s = 0; s < kMpcStages; ++s) {
      if (mpc_->hist[static_cast<std::size_t>(s)].count() == 0) continue;
      lp.stages.push_back(StageProfile{kMpcStageNames[s], "us", mpc_->hist[static_cast<std::size_t>(s)]});
    }
    r->loops.push_back(std::move(lp));
  }
  if (has_stepper_) {
    LoopProfile lp;
    lp.name = "stepper";
    lp.period_s = static_cast<double>(period_ns_) * 1e-9;
    lp.iterations = stepper_->steps;
    lp.overruns = stepper_->overruns;
    for (int s = 0; s < kStepStages; ++s) {
      if (stepper_->hist[static_cast<std::size_t>(s)].count() == 0) continue;
      lp.stages.push_back(StageProfile{kStepStageNames[s], "us", stepper_->hist[static_cast<std::size_t>(s)]});
    }
    r->loops.push_back(std::move(lp));
  }
  r->exit_code = kExitOk;
  if (stepper_->sim_status != sim_hal::SimStatus::kOk) r->exit_code = kExitFailure;
  else if (any_fault) r->exit_code = kExitRobotFault;

  if (o_.quiet) return;
  std::printf("aclm: summary after %.2f s (%lld control periods, %lld plans, source %s)%s\n", r->sim_time,
              static_cast<long long>(r->wbc_iterations[0]), static_cast<long long>(r->plans_published),
              mpc_->source ? mpc_->source->name() : "-", r->stopped_by_signal ? ", stopped by signal" : "");
  if (stepper_->sim_status != sim_hal::SimStatus::kOk) std::printf("  simulator fault: %s\n", sim_hal::ToString(stepper_->sim_status));
  if (sim_) std::printf("  state hash: %016llx\n", static_cast<unsigned long long>(r->trace_hash));
  if (has_payload_) {
    std::printf("  goal: payload at (%.3f, %.3f, %.3f) yaw %.3f; goal error %.3f m, %.2f deg\n", stepper_->payload_final[0],
                stepper_->payload_final[1], stepper_->payload_final[2], stepper_->payload_final[5], r->goal_pos_err, r->goal_yaw_err * 180.0 / M_PI);
    if (!o_.log.empty()) {
      std::printf("  payload tracking vs plan: max %.3f m, %.2f deg\n", r->payload_track_pos_max,
                  r->payload_track_ang_max * 180.0 / M_PI);
    }
  }
  for (int i = 0; i < robots_; ++i) {
    const RobotSummary& s = r->robot[static_cast<std::size_t>(i)];
    std::printf("  robot %d: final mode %s; base err mean %.3f max %.3f m, foot max %.3f m, hand max %.3f m;"
                " estimate err max %.3f m %.3f rad; WBC fallbacks %lld, estimator faults %lld, NaN commands %lld\n",
                i, ToString(s.final_mode), s.base_err_mean, s.base_err_max, s.foot_err_max, s.hand_err_max,
                s.est_pos_err_max, s.est_att_err_max, static_cast<long long>(s.wbc_fallbacks),
                static_cast<long long>(s.estimator_faults), static_cast<long long>(s.nan_commands));
    if (!s.last_fault.empty()) std::printf("  robot %d: fault: %s\n", i, s.last_fault.c_str());
  }
  for (int i = 0; i < robots_; ++i) {
    const CanRobotSummary& c = r->robot[static_cast<std::size_t>(i)].can;
    if (!c.valid) continue;
    // key=value, one line per robot (tests/vcan/scripts/run_can_sim.sh reads it).
    std::printf("  can robot %d: motors=%d buses=%d ticks=%llu tx=%llu tx_failures=%llu rx=%llu replies=%llu "
                "missing=%llu late=%llu duplicate=%llu wrong_length=%llu unknown_id=%llu bad_frame=%llu "
                "deadline_misses=%llu error_frames=%llu bus_off=%llu damping_entries=%llu handshakes=%llu "
                "handshake_timeouts=%llu invalid_commands=%llu imu_samples=%llu imu_missing=%llu "
                "grace_expiries=%llu fault_motor=%d fault_reason=%s\n",
                i, c.motors, c.buses, static_cast<unsigned long long>(c.ticks),
                static_cast<unsigned long long>(c.tx_frames), static_cast<unsigned long long>(c.tx_failures),
                static_cast<unsigned long long>(c.rx_frames), static_cast<unsigned long long>(c.replies),
                static_cast<unsigned long long>(c.missing), static_cast<unsigned long long>(c.late),
                static_cast<unsigned long long>(c.duplicate), static_cast<unsigned long long>(c.wrong_length),
                static_cast<unsigned long long>(c.unknown_id), static_cast<unsigned long long>(c.bad_frame),
                static_cast<unsigned long long>(c.deadline_misses), static_cast<unsigned long long>(c.error_frames),
                static_cast<unsigned long long>(c.bus_off), static_cast<unsigned long long>(c.damping_entries),
                static_cast<unsigned long long>(c.handshakes), static_cast<unsigned long long>(c.handshake_timeouts),
                static_cast<unsigned long long>(c.invalid_commands), static_cast<unsigned long long>(c.imu_samples),
                static_cast<unsigned long long>(c.imu_missing), static_cast<unsigned long long>(c.grace_expiries),
                c.fault_motor, c.fault_reason.empty() ? "none" : c.fault_reason.c_str());
  }
  for (const LoopProfile& lp : r->loops) {
    std::printf("  %-8s %8lld iterations, %lld deadline misses", lp.name.c_str(), static_cast<long long>(lp.iterations),
                static_cast<long long>(lp.overruns));
    for (const StageProfile& sp : lp.stages) {
      const LatencyStats st = sp.hist.Stats();
      std::printf("; %s p50 %.0f max %.0f us", sp.name.c_str(), st.p50_us, st.max_us);
    }
    std::printf("\n");
  }
  if (o_.print_histograms) {
    for (const LoopProfile& lp : r->loops) {
      std::printf("%s:\n", lp.name.c_str());
      for (const StageProfile& sp : lp.stages) sp.hist.Print(stdout, sp.name.c_str());
    }
  }
  if (telemetry_) {
    std::printf("  telemetry: %lld messages published, %lld failures\n", static_cast<long long>(r->telemetry_published),
                static_cast<long long>(r->telemetry_failures));
  }
  std::fflush(stdout);
}

}  // namespace

int RunTeam(const RunOptions& options, RunResult* result) {
  auto runtime = std::make_unique<TeamRuntime>(options);
  return runtime->Run(result);
}

std::vector<MemoryItem> MemoryBudget(int robots) {
  std::vector<MemoryItem> v;
  const std::size_t r = static_cast<std::size_t>(robots);
  v.push_back({"control::Plan (mpc output, one)", sizeof(control::Plan), "heap, start-up"});
  v.push_back({"control::Plan (per robot, WBC's slice)", r * sizeof(control::Plan), "heap, start-up"});
  v.push_back({"  of which plan triple buffers", r * sizeof(base::TripleBuffer<RobotPlanMsg>), "3 x RobotPlanMsg"});
  v.push_back({"RobotLoop (per robot, incl. histograms)", r * sizeof(RobotLoop), "heap, start-up"});
  v.push_back({"  of which latency histograms", r * kWbcStages * sizeof(LatencyHistogram), ""});
  v.push_back({"control::Wbc object (per robot)", r * sizeof(control::Wbc), "+ HQP problem/workspace"});
  v.push_back({"control::HqpProblem (per robot)", r * sizeof(control::HqpProblem), "heap, WBC constructor"});
  v.push_back({"control::HqpWorkspace (per robot)", r * sizeof(control::HqpWorkspace), "heap, WBC constructor"});
  v.push_back({"control::HqpSolution (per robot)", r * sizeof(control::HqpSolution), "heap, WBC constructor"});
  v.push_back({"estimation::StateEstimator (per robot)", r * sizeof(est::StateEstimator), "+ BaseKf"});
  v.push_back({"estimation::BaseKf (per robot)", r * sizeof(est::BaseKf), "heap, estimator constructor"});
  v.push_back({"MpcLoop (incl. histograms)", sizeof(MpcLoop), "heap, start-up"});
  v.push_back({"TeamSafety", sizeof(TeamSafety), "heap, start-up"});
  v.push_back({"TelemetrySlots", sizeof(TelemetrySlots), "heap, start-up"});
  v.push_back({"CSV log ring (per robot, with --log)", r * sizeof(base::SpscRing<RobotLogRow, kLogRingCapacity>),
               "heap, start-up"});
  v.push_back({"CSV payload ring (with --log)", sizeof(base::SpscRing<PayloadLogRow, kLogRingCapacity>), "heap"});
  v.push_back({"black-box rings (per robot, with --blackbox)",
               r * BlackBox::CapacityFor(2'000'000) * sizeof(BlackBoxSlot<WbcRecord>), "heap, start-up (10 s at 500 Hz)"});
  v.push_back({"black-box MPC ring (with --blackbox)", BlackBox::CapacityFor(10'000'000) * sizeof(BlackBoxSlot<MpcRecord>),
               "heap, start-up (10 s at 100 Hz)"});
  v.push_back({"hal::can::CanRobotHal (per robot, CAN)", sizeof(hal::can::CanRobotHal), "heap, start-up"});
  return v;
}

}  // namespace aclm::firmware
