// The team runtime's set-up (team_runtime_impl.h): the scenario, the world or the CAN team,
// every robot's loop, the MPC loop, the stepper, the supervisor, telemetry, the log and the
// black box, in that order, before any thread starts.
#include "team_runtime_impl.h"

namespace aclm::firmware {

namespace {
// An option's value given (not NaN) and within its range; ConfigError naming it otherwise.
bool OptionGiven(const char* option, double v, double lo, double hi, bool open_lo = false) {
  if (std::isnan(v)) return false;
  if (!(open_lo ? v > lo : v >= lo) || !(v <= hi)) {
    throw ConfigError(std::string(option) + " " + std::to_string(v) + " is out of range " + (open_lo ? "(" : "[") +
                      std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return true;
}
}  // namespace

void ApplyPayloadOverrides(const RunOptions& o, ResolvedScenario* s) {
  if (OptionGiven("--payload-mass", o.payload_mass, 0.0, 500.0, true)) {
    if (s->payload.name.empty()) throw ConfigError("--payload-mass: the scenario carries no payload");
    const double ratio = o.payload_mass / s->payload.mass;
    s->payload.mass = o.payload_mass;
    for (Vec3& row : s->payload.inertia) {
      for (double& v : row) v *= ratio;
    }
  }
  if (o.identify_payload) s->scenario.identification.enabled = true;
  if (OptionGiven("--model-error-mass", o.model_error_mass, -0.9, 4.0, false)) {
    s->scenario.model_error.payload_mass = o.model_error_mass;
  }
  if (OptionGiven("--model-error-inertia", o.model_error_inertia, -0.9, 4.0, false)) {
    s->scenario.model_error.payload_inertia = o.model_error_inertia;
  }
  if (!o.wrench_mode.empty() && !ParseHandleWrenchMode(o.wrench_mode, &s->scenario.wrench_mode)) {
    throw ConfigError("--wrench-mode '" + o.wrench_mode + "' is not full, force or torque_x");
  }
  ApplyLinkOverrides(o, s);
}

namespace {
// "a:b:c" into up to `n` numbers; false unless exactly n finite numbers.
bool ParseNumbers(const std::string& text, int n, double* out) {
  std::size_t pos = 0;
  for (int i = 0; i < n; ++i) {
    const std::size_t end = i + 1 < n ? text.find(':', pos) : text.size();
    if (end == std::string::npos) return false;
    const std::string part = text.substr(pos, end - pos);
    char* stop = nullptr;
    out[i] = std::strtod(part.c_str(), &stop);
    if (part.empty() || stop != part.c_str() + part.size() || !std::isfinite(out[i])) return false;
    pos = end + 1;
  }
  return true;
}
}  // namespace

void ApplyLinkOverrides(const RunOptions& o, ResolvedScenario* s) {
  LinkConfig& l = s->scenario.link;
  bool faults = false;
  if (OptionGiven("--link-loss", o.link_loss, 0.0, 1.0)) l.loss = o.link_loss, faults = true;
  if (OptionGiven("--link-duplicate", o.link_duplicate, 0.0, 1.0)) l.duplicate = o.link_duplicate, faults = true;
  if (OptionGiven("--link-deadline-ms", o.link_deadline_ms, 0.01, 1000.0)) l.deadline = o.link_deadline_ms * 1e-3;
  if (!o.link_delay_ms.empty()) {
    double v[2];
    if (ParseNumbers(o.link_delay_ms, 2, v)) {
      l.delay_min = v[0] * 1e-3;
      l.delay_max = v[1] * 1e-3;
    } else if (ParseNumbers(o.link_delay_ms, 1, v)) {
      l.delay_min = 0.0;
      l.delay_max = v[0] * 1e-3;
    } else {
      throw ConfigError("--link-delay-ms '" + o.link_delay_ms + "' is not MAX or MIN:MAX (milliseconds)");
    }
    if (!(l.delay_min >= 0.0 && l.delay_max <= 1.0)) {
      throw ConfigError("--link-delay-ms '" + o.link_delay_ms + "' must be within [0, 1000] ms");
    }
    faults = true;
  }
  if (!o.link_partition.empty()) {
    double v[3];
    if (!ParseNumbers(o.link_partition, 3, v) || v[0] != std::floor(v[0]) || v[0] < 0.0 || v[1] < 0.0) {
      throw ConfigError("--link-partition '" + o.link_partition + "' is not ROBOT:FROM:TO (a robot index, seconds)");
    }
    l.partition_robot = static_cast<int>(v[0]);
    l.partition_from = v[1];
    l.partition_to = v[2];
    faults = true;
  }
  if (o.link_seed >= 0) l.seed = static_cast<std::uint64_t>(o.link_seed);
  if (!o.link_transport.empty()) {
    if (o.link_transport != "lcm" && o.link_transport != "in_process") {
      throw ConfigError("--link '" + o.link_transport + "' is not in_process or lcm");
    }
    l.lcm = o.link_transport == "lcm";
  } else if (faults) {
    l.lcm = true;
  }
  const std::string err = LinkConfigError(l, s->scenario.robots);
  if (!err.empty()) throw ConfigError("--link options: " + err);
}

std::string CanonicalRunOptions(const RunOptions& o) {
  std::string out;
  auto add = [&](const char* key, const std::string& v) {
    out += key;
    out += '=';
    out += v;
    out += '\n';
  };
  auto num = [](double v) {
    char b[40];
    std::snprintf(b, sizeof(b), "%.17g", v);
    return std::string(b);
  };
  add("hal", o.hal);
  add("scenario", o.scenario);
  add("config", o.config_file);
  for (const std::string& d : o.config_dirs) add("config-dir", d);
  add("duration", num(o.duration));
  add("planner", o.planner);
  add("motion", o.motion);
  add("clock", o.clock);
  add("ground-truth", o.ground_truth ? "1" : "0");
  add("seed", std::to_string(o.seed));
  add("noise", num(o.noise));
  add("can-config", o.can_config);
  add("can-interfaces", o.can_interfaces);
  add("auto", o.auto_carry ? "1" : "0");
  add("auto-rearm", o.auto_rearm ? "1" : "0");
  add("mpc-stop-after", num(o.mpc_stop_after));
  add("nan-drill-at", num(o.nan_drill_at));
  add("drill-hal-fault-at", num(o.hal_fault_drill_at));
  add("plan-nan-drill-at", num(o.plan_nan_drill_at));
  add("observe-nan-drill-at", num(o.observe_nan_drill_at));
  add("shutdown-damping", num(o.shutdown_damping_s));
  add("record-series", o.record_series ? "1" : "0");
  add("monitor-obstacles", o.monitor_obstacles ? "1" : "0");
  add("stop-on-fault", o.stop_on_fault ? "1" : "0");
  add("payload-mass", num(o.payload_mass));
  add("model-error-mass", num(o.model_error_mass));
  add("model-error-inertia", num(o.model_error_inertia));
  add("wrench-mode", o.wrench_mode);
  add("identify-payload", o.identify_payload ? "1" : "0");
  add("link", o.link_transport);
  add("link-loss", num(o.link_loss));
  add("link-duplicate", num(o.link_duplicate));
  add("link-deadline-ms", num(o.link_deadline_ms));
  add("link-delay-ms", o.link_delay_ms);
  add("link-partition", o.link_partition);
  add("link-seed", std::to_string(o.link_seed));
  if (o.mirror_ports) add("mirror-ports", "1");  // only when set: the other runs' strings are unchanged
  if (o.mirror_loss > 0.0) add("mirror-loss", num(o.mirror_loss));
  return out;
}

}  // namespace aclm::firmware

namespace aclm::firmware::team_runtime_detail {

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
  if (o_.clock_drift_ppm != 0.0 && !(o_.mirror_ports && !sim_ && OnePart())) {
    std::fprintf(stderr, "aclm: --clock-drift-ppm drifts the clock of a robot's part off the bus: it needs a part with "
                         "--mirror-ports and --hal can (on a shared bus the simulator's clock is every robot's)\n");
    return kExitUsage;
  }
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
    ApplyPayloadOverrides(o_, &scenario_);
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
  if (int rc = SetupBus(); rc != kExitOk) return rc;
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
  // --motion programs the reference source; the distributed MPC (a scenario with a payload
  // and --planner mpc) plans its own motion.
  if (!ParseReferenceMotion(o_.motion, &motion_)) {
    std::fprintf(stderr, "aclm: --motion must be auto, stand, trot or walk, got '%s'\n", o_.motion.c_str());
    return kExitUsage;
  }
  if (motion_ != ReferenceMotion::kAuto && MpcPlans()) {
    std::fprintf(stderr, "aclm: --motion %s needs --planner reference (the MPC plans the motion of scenario '%s')\n",
                 o_.motion.c_str(), sc.name.c_str());
    return kExitUsage;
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
  // The WBC's share of the payload's weight comes from the modelled payload, as the planner's
  // (ModelledPayload); the simulator carries the true one (spec_, MakeSceneSpec).
  const double payload_weight = has_payload_ ? ModelledPayload(scenario_).mass * 9.81 : 0.0;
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
    L->config.own_hold_after_ns =
        static_cast<std::int64_t>(std::llround(2.0 * scenario_.scenario.safety.plan_stale_after * 1e9));
    L->config.ground = ground_.get();
    L->links.now_ns = &now_ns_;
    if (RunsRobot(i)) L->links.mirror = port_mirror_.get();  // null without --mirror-ports
    L->io = &bus_->robot[static_cast<std::size_t>(i)];  // the coordinator's own copy with --mirror-ports
    // One model per robot, shared read-only by its WBC and its estimator (each computes with
    // its own RobotModelData in its own thread).
    std::shared_ptr<const control::RobotModel> model = control::RobotModel::Load(model_path, &error);
    if (!model) {
      std::fprintf(stderr, "aclm: robot model: %s\n", error.c_str());
      return kExitFailure;
    }
    robot_mass = model->total_mass();
    L->wbc = std::make_unique<control::Wbc>(model, wbc_settings);
    L->estimator = std::make_unique<est::StateEstimator>(model, est_params);
    L->plan = std::make_unique<control::Plan>();
    L->config.payload_share = payload_weight / robots_;
    L->payload_share = L->config.payload_share;
    L->config.track_hand_torque = scenario_.scenario.wrench_mode != HandleWrenchMode::kForce;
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
      if (RunsSim()) L->io->truth_in.Write(L->truth);  // the truth's one writer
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
  if (o_.monitor_obstacles) {  // one row per solve (ObstacleReport::plan_cbf)
    mpc_->cbf_series.resize(static_cast<std::size_t>(duration / mpc_->period_s) + 16);
  }
  for (auto& L : robot_) {
    mpc_->links.observed_in[static_cast<std::size_t>(L->config.index)] = &L->io->observed_out;
    mpc_->links.plan_out[static_cast<std::size_t>(L->config.index)] = &L->io->plan_in;
  }
  mpc_->links.now_ns = &now_ns_;
  // Payload identification (off by default; [identification] enabled or --identify-payload):
  // the robots estimate their hand wrenches, the payload-id thread (started with the loops)
  // identifies the payload from them, the mpc thread hands its estimate to the planner. The
  // prior is the modelled payload: what the planner would use without it.
  if (sc.identification.enabled && has_payload_ && o_.planner == "mpc") {
    const PayloadConfig model = ModelledPayload(scenario_);
    control::estimation::PayloadInertia prior;
    prior.mass = model.mass;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) prior.inertia_B(a, b) = model.inertia[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)];
    }
    payload_id_ = std::make_unique<PayloadIdLoop>();
    payload_id_->config.lockstep = lockstep_;
    payload_id_->config.lockstep_timeout_s = o_.lockstep_timeout_s;
    payload_id_->identifier = std::make_unique<control::estimation::PayloadIdentifier>(sc.identification.settings, prior);
    mpc_->links.payload_id = payload_id_.get();
    for (auto& L : robot_) L->config.estimate_hand_wrench = true;
  }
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
    links.robot[static_cast<std::size_t>(L->config.index)] = SupervisorRobotLink{&L->io->safety_out, &L->io->mode, &L->io->hal_reset};
  }
  links.plan_stamp_ns = &mpc_->plan_stamp_ns;
  links.mpc_consecutive_overruns = &mpc_->consecutive_overruns;
  links.link_silent_robot = &mpc_->link_silent_robot;
  links.link_silent_ns = &mpc_->link_silent_ns;
  links.link_silence_limit = sc.link.silence_after;
  links.link_degraded_robot = &mpc_->link_degraded_robot;
  links.link_miss_permille = &mpc_->link_miss_permille;
  links.link_miss_limit = sc.link.miss_limit;
  links.slots = slots_.get();
  links.stop_signal = &g_signal;
  links.release_signal = &g_release;
  links.log_transitions = run_log_.transitions_ring();
  // The black box: its rings exist before any loop runs (a dump needs no allocation). A
  // part of a team in several processes records its own loops in its own file (robot I's
  // part robot I's cycles, the coordinator's the MPC's; the simulator's part records none):
  // PATH with the part's name before its extension (core/output_path.h).
  const bool records = o_.part != RuntimeRole::kSim;
  black_box_path_ = !records                ? std::string()
                    : !o_.black_box.empty() ? o_.black_box
                    : sim_                  ? std::string()
                                            : std::string("aclm-blackbox.bin");
  if (!black_box_path_.empty() && o_.part == RuntimeRole::kRobot) {
    black_box_path_ = PartOutputPath(black_box_path_, "robot-" + std::to_string(o_.robot));
  } else if (!black_box_path_.empty() && o_.part == RuntimeRole::kCoordinator) {
    black_box_path_ = PartOutputPath(black_box_path_, "coordinator");
  }
  if (!black_box_path_.empty()) {
    BlackBoxConfig bc;
    bc.robots = o_.part == RuntimeRole::kTeam ? robots_ : o_.part == RuntimeRole::kRobot ? 1 : 0;
    bc.first_robot = o_.part == RuntimeRole::kRobot ? o_.robot : 0;
    bc.mpc = RunsMpc();
    bc.part = static_cast<int>(o_.part);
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
  // With the team in several processes the part that sees every robot's rows writes the log
  // and the plot: the coordinator's on the team bus; with --mirror-ports the simulator's (the
  // robots' rows stay on the bus it shares with them), and with the CAN HAL as well each
  // robot's part its own robot's rows (PATH with "robot-I" before the extension, as its black
  // box). The simulator's part writes the render.
  const std::string none;
  bool writes_log = RunsMpc();  // the one process, or the coordinator's part on the team bus
  if (o_.mirror_ports) writes_log = RobotOffBus() || o_.part == RuntimeRole::kSim;
  const bool own_rows_only = RobotOffBus();
  log_path_ = !writes_log || o_.log.empty() ? std::string()
              : own_rows_only               ? PartOutputPath(o_.log, "robot-" + std::to_string(o_.robot))
                                            : o_.log;
  plot_path_ = log_path_.empty() || o_.plot.empty() ? std::string()
               : own_rows_only                      ? PartOutputPath(o_.plot, "robot-" + std::to_string(o_.robot))
                                                    : o_.plot;
  for (const auto& [flag, path] :
       {std::pair<const char*, const std::string*>{"--render", sim_ && RunsSim() ? &o_.render : &none},
        {"--log", &log_path_}, {"--plot", &plot_path_}, {"--json", &o_.json}, {"--blackbox", &black_box_path_}}) {
    if (!CheckOutputWritable(flag, *path, &error)) {
      std::fprintf(stderr, "aclm: %s (refused before the motors are activated)\n", error.c_str());
      return kExitFailure;
    }
  }
  RunLogConfig& lc = run_log_config_;  // opened once the team is formed (OpenRunLog)
  lc.robots = !writes_log ? 0 : own_rows_only ? 1 : robots_;  // the rows' one consumer (RunLogPorts)
  lc.first_robot = own_rows_only ? o_.robot : 0;
  lc.rows = writes_log ? &bus_->log : nullptr;
  lc.payload = has_payload_ && !own_rows_only;  // (a robot's part off the bus sees no payload)
  lc.payload_ring = sim_;
  lc.lost = OnePart() ? bus_->robot_lost.data() : nullptr;  // a robot's process gone: its rows stop
  lc.csv = log_path_;
  lc.record_series = o_.record_series;
  lc.series_periods = static_cast<std::size_t>(end_ns_ / period_ns_) + 2;
  lc.quiet = o_.quiet;
  for (auto& L : robot_) L->links.log = &bus_->log.robot[static_cast<std::size_t>(L->config.index)];
  if (!o_.dump_wbc_problems.empty()) {
    if (o_.dump_robot < 0 || o_.dump_robot >= robots_) {
      std::fprintf(stderr, "aclm: --dump-robot %d: the team has robots 0..%d\n", o_.dump_robot, robots_ - 1);
      return kExitUsage;
    }
    if (!CheckOutputWritable("--dump-wbc-problems", o_.dump_wbc_problems, &error)) {
      std::fprintf(stderr, "aclm: %s (refused before the motors are activated)\n", error.c_str());
      return kExitFailure;
    }
    problems_ = std::make_unique<WbcProblemRecorder>();
    const double to = o_.dump_to < 0.0 ? static_cast<double>(end_ns_) * 1e-9 : o_.dump_to;
    RobotLoop& L = *robot_[static_cast<std::size_t>(o_.dump_robot)];
    if (!problems_->Open(o_.dump_robot, o_.dump_from, to, static_cast<double>(period_ns_) * 1e-9,
                         L.wbc->settings().hqp, &error)) {
      std::fprintf(stderr, "aclm: %s\n", error.c_str());
      return kExitUsage;
    }
    L.links.problems = problems_.get();
  }
  // The stepper's configuration and hand-offs (every part exists now).
  StepperConfig& stc = stepper_->config;
  stc.robots = robots_;
  stc.lockstep = lockstep_;
  stc.payload = has_payload_;
  stc.period_ns = period_ns_;
  stc.end_ns = end_ns_;
  stc.lockstep_timeout_s = o_.lockstep_timeout_s;
  stc.hal_fault_drill_at = sim_ ? o_.hal_fault_drill_at : -1.0;
  // --mirror-ports: the coordinator's part runs on its own clock, off the bus.
  stc.coordinator_own_clock = o_.part == RuntimeRole::kSim && o_.mirror_ports && !lockstep_;
  StepperLinks& stl = stepper_->links;
  stl.world = world_.get();
  coordinator_.supervisor = supervisor_.get();
  coordinator_.mpc = mpc_.get();
  coordinator_.lockstep = lockstep_;
  stl.coordinator = &coordinator_;
  stl.remote_coordinator = o_.part == RuntimeRole::kSim ? bus_ : nullptr;
  for (auto& L : robot_) stl.truth_out[static_cast<std::size_t>(L->config.index)] = &L->io->truth_in;
  stl.payload_log = sim_ ? &bus_->log.payload : nullptr;
  stl.backpressure = &bus_->log;
  stl.can = &bus_->can;
  stl.tick = &bus_->tick;
  stl.stop = &bus_->stop;
  stl.obstacles = obstacles_.get();
  // The robots' HALs reach the world through the bus (every part's copy of the world points
  // there; the simulator's publishes its readings into it).
  if (sim_) world_->UsePorts(&bus_->sim, RunsSim());
  return kExitOk;
}

// The team bus: this process's own for the whole team, or the one `aclm launch` made for the
// team's processes (checked: the same build, team size and run options).
int TeamRuntime::SetupBus() {
  if (!OnePart()) {
    if (!o_.bus.empty()) {
      std::fprintf(stderr, "aclm: --bus names the bus of a team in several processes; it needs a part "
                           "(aclm sim-serve, aclm coordinate or aclm run --robot I)\n");
      return kExitUsage;
    }
    if (o_.mirror_ports || o_.mirror_loss != 0.0) {
      std::fprintf(stderr, "aclm: --mirror-ports (and --mirror-loss) mirrors the ports between the parts of a team in several "
                           "processes (aclm launch --clock wall)\n");
      return kExitUsage;
    }
    UseOwnBus();
    return kExitOk;
  }
  const char* part = ToString(o_.part);
  if (o_.bus.empty()) {
    std::fprintf(stderr, "aclm: the %s part needs --bus NAME (the team bus aclm launch creates)\n", part);
    return kExitUsage;
  }
  if (o_.part == RuntimeRole::kRobot && (o_.robot < 0 || o_.robot >= robots_)) {
    std::fprintf(stderr, "aclm: --robot %d: scenario '%s' has robots 0-%d\n", o_.robot,
                 scenario_.scenario.name.c_str(), robots_ - 1);
    return kExitUsage;
  }
  if (!o_.json.empty()) {
    std::fprintf(stderr, "aclm: --json is not written by a part of a team in several processes yet (the %s part)\n",
                 part);
    return kExitUsage;
  }
  if (CoordinatorOffBus() || RobotOffBus()) {
    // --mirror-ports: the coordinator's part (and with the CAN HAL each robot's) shares no
    // memory with the others. Everything it exchanges crosses its port mirror; the team forms
    // over UDP (which checks the run options, as the bus would); run time is team time.
    UseOwnBus();
    return SetupPortMirror();
  }
  std::string error;
  shared_bus_ = TeamBusMapping::Open(o_.bus, robots_, TeamFileHash(CanonicalRunOptions(o_)), o_.part, o_.robot, &error);
  if (!shared_bus_) {
    std::fprintf(stderr, "aclm: %s\n", error.c_str());
    return kExitFailure;
  }
  bus_ = shared_bus_->bus();
  return SetupPortMirror();
}

// A bus of this process's own, on the heap: one process's team, or a part off the bus.
void TeamRuntime::UseOwnBus() {
  own_bus_ = std::make_unique<TeamBus>();
  own_bus_->robots = robots_;
  own_bus_->can.Reset(robots_);
  bus_ = own_bus_.get();
}

// --mirror-ports: the coordinator's part puts robot i's ports on a bus of its own and mirrors
// them to robot i's part, whose mirror writes them into its bus (and reads what robot i writes
// there). The simulator's part has no mirrored port.
int TeamRuntime::SetupPortMirror() {
  if (!(o_.mirror_loss >= 0.0 && o_.mirror_loss <= 1.0)) {
    std::fprintf(stderr, "aclm: --mirror-loss %g is not in [0, 1]\n", o_.mirror_loss);
    return kExitUsage;
  }
  if (o_.mirror_loss > 0.0 && !o_.mirror_ports) {
    std::fprintf(stderr, "aclm: --mirror-loss drops the port mirrors' datagrams: it needs --mirror-ports\n");
    return kExitUsage;
  }
  if (!o_.mirror_ports || o_.part == RuntimeRole::kSim) return kExitOk;
  if (lockstep_) {
    std::fprintf(stderr, "aclm: --mirror-ports needs --clock wall: the mirrors carry latest values, and the lockstep "
                         "needs each period's values in that period\n");
    return kExitUsage;
  }
  PortMirrorConfig mc;
  mc.net.ttl = o_.team_ttl;
  // A port of the team's own, next to the ADMM link's (20000 + FNV-1a(bus) mod 20000).
  mc.net.port = 20000 + static_cast<int>((TeamFileHash(o_.bus) + 1) % 20000u);
  mc.robots = robots_;
  // It carries what the subproblems wait for (the window, the receipt): the workers' priority.
  mc.fifo = o_.rt;
  mc.priority = kWorkerPriority;
  mc.copies = 2;  // a lost window or receipt costs the solve: each goes out twice
  mc.faults.drop_share = o_.mirror_loss;
  mc.faults.seed = 0x6d6972726f72ull + static_cast<std::uint64_t>(o_.part == RuntimeRole::kCoordinator ? 0 : 1 + o_.robot);
  std::string error;
  port_mirror_ = PortMirror::Open(mc, bus_,
                                  o_.part == RuntimeRole::kCoordinator ? MirrorEnd::kCoordinator : MirrorEnd::kRobot,
                                  o_.robot, &error);
  if (!port_mirror_) {
    std::fprintf(stderr, "aclm: %s\n", error.c_str());
    return kExitFailure;
  }
  return kExitOk;  // its threads start once the team is formed (StartPortMirror)
}

}  // namespace aclm::firmware::team_runtime_detail
