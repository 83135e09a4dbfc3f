// The team runtime's start-up between the threads' creation and the release of the loops
// (team_runtime_impl.h): telemetry, the CAN buses, the plan source, the motors' activation and
// the payload-id thread. Each step that fails ends the start through AbortStart (the threads
// made so far released through the abort gate and joined; motors deactivated once active).
#include "team_runtime_impl.h"

namespace aclm::firmware::team_runtime_detail {

int TeamRuntime::AbortStart(int rc, bool deactivate) {
  abort_.store(true);
  gate_.Signal();
  for (std::thread& t : threads_) t.join();
  if (subproblem_thread_.joinable()) subproblem_thread_.join();
  if (deactivate) {
    for (auto& R : robot_) {
      if (RunsRobot(R->config.index)) (void)R->hal->Deactivate();
    }
  }
  return rc;
}

int TeamRuntime::StartTelemetry() {
  // Telemetry and commands (non-RT threads), before any motor is activated. With the
  // simulated HAL a failure only disables them; with --hal can the robots would run with no
  // command channel (no remote stop), so it is refused. Robot I's part of a team in several
  // processes publishes only (its robot's state, its loops' timing and fault counters): the
  // commands, the plan and the transitions are the coordinator's part's; it has no command
  // channel to lose (a stop reaches the coordinator), so a failure only disables it there.
  if (!o_.telemetry) return kExitOk;
  const bool publish_only = o_.part == RuntimeRole::kRobot;
  {
    TelemetryServiceOptions tc;
    // --lcm-url wins over the scenario's [telemetry] lcm_url; the rate is the scenario's.
    tc.telemetry = scenario_.scenario.telemetry;
    if (!o_.lcm_url.empty()) tc.telemetry.lcm_url = o_.lcm_url;
    tc.robots = robots_;  // the command validator's team size (a stop for robot R−1 is valid)
    tc.loops = static_cast<int>(kMpcLoopId) + 1;
    if (!publish_only) ApplyCommandPolicy(scenario_.scenario.commands, !sim_, o_.insecure_commands, &tc);
    tc.publish_only = publish_only;
    telemetry_ = std::make_unique<TelemetryService>(tc, slots_.get());
    std::string error;
    if (!telemetry_->Start(&error)) {
      telemetry_.reset();
      if (!sim_ && !publish_only) {
        std::fprintf(stderr, "aclm: --hal can: LCM failed to start (%s): refusing to drive motors without a "
                     "command channel (fix the route, see aclm doctor, or pass --no-telemetry deliberately)\n",
                     error.c_str());
        return AbortStart(kExitFailure, /*deactivate=*/false);
      }
      std::fprintf(stderr, "aclm: telemetry disabled: %s\n", error.c_str());
    }
  }

  return kExitOk;
}

int TeamRuntime::OpenCanBuses() {
  // CAN: open the buses and hand the motors over (motor mode) only now. A part of a team in
  // several processes opens only its own robot's (the simulator's and the coordinator's
  // parts none).
  if (sim_) return kExitOk;
  if (OnePart() && o_.part != RuntimeRole::kRobot) return kExitOk;
  {
    std::string error;
    if (!can_team_->Open(lockstep_, CanLockstepSettings{}, &error, OnePart() ? o_.robot : -1)) {
      std::fprintf(stderr, "aclm: --hal can: %s\n", error.c_str());
      return AbortStart(kExitFailure, /*deactivate=*/false);
    }
    for (auto& L : robot_) {
      if (!RunsRobot(L->config.index)) continue;
      L->can_hal = can_team_->hal(L->config.index);
      L->hal = L->can_hal;
    }
  }
  return kExitOk;
}

// CAN: the common start, the newest reading (lockstep: every robot's clock moves there).
// Taken twice: from a zero-gain poll before the motors are activated (the nominal pose the
// plan source is made from), then from the activation handshake's replies. With the team in
// several processes each robot's process takes its own robot's start (its clock is its own),
// and the first readings cross the team bus: every part initialises every robot's estimator
// from them, as one process does, for the nominal poses the plan source is made from.
int TeamRuntime::CanStart(bool poll) {
  // The coordinator's part off the bus drives no motor: its run time starts from the robots'
  // START ports (WaitForRobotStarts), and it takes their first readings from their INITIAL.
  if (CoordinatorOffBus() && !poll) return kExitOk;
  std::int64_t start = std::numeric_limits<std::int64_t>::min();
  for (auto& L : robot_) {
    if (!RunsRobot(L->config.index)) continue;
    if (poll) (void)L->can_hal->Poll();
    (void)L->hal->Read(&L->state);
    start = std::max(start, L->state.stamp_ns);
    if (hal::can::LockstepCanClock* c = can_team_->lockstep_clock(L->config.index)) start = std::max(start, c->NowNs());
  }
  if (start == std::numeric_limits<std::int64_t>::min()) start = 0;  // a part without robots
  if (!poll && OnePart() && !lockstep_ && !CoordinatorOffBus() && !RobotOffBus()) {
    // --clock wall in several processes: one run time for the team. Each robot's part puts
    // its first reading since its motors are active on the bus; every part starts the run at
    // the newest (the one process's rule), on this host's clock.
    for (auto& L : robot_) {
      if (!RunsRobot(L->config.index)) continue;
      bus_->can.active_ns[static_cast<std::size_t>(L->config.index)] = L->state.stamp_ns;
      bus_->can.activated.Arrive();
    }
    const timespec dl = LockstepDeadline();  // the lockstep timeout (it was that times itself)
    if (bus_->can.activated.Wait(&dl) != base::RtStatus::kOk) {
      std::fprintf(stderr, "aclm: the %s part waited %.0f s for the robots' first readings with their motors "
                   "active on bus '%s' (%u robot(s) not started)\n", ToString(o_.part), o_.lockstep_timeout_s,
                   o_.bus.c_str(), bus_->can.activated.remaining());
      return AbortStart(kExitFailure, /*deactivate=*/true);
    }
    start = std::numeric_limits<std::int64_t>::min();
    for (int i = 0; i < robots_; ++i) start = std::max(start, bus_->can.active_ns[static_cast<std::size_t>(i)]);
  }
  // Robot i's part with the coordinator off the bus: its run time 0, on this host's clock (the
  // CAN HAL's stamps), for its mirror's START (with the simulated HAL the simulator writes it).
  if (!poll && o_.part == RuntimeRole::kRobot && o_.mirror_ports) bus_->run_origin_ns.store(start, std::memory_order_release);
  if (!poll && RobotOffBus()) {
    // Off the bus the robots share no start: the coordinator's part takes the newest of theirs
    // in team time and says it (RUN); robot i's run time starts there, on its own clock.
    if (port_mirror_) port_mirror_->Notify();
    const std::int64_t until = base::MonotonicNowNs() + static_cast<std::int64_t>(o_.lockstep_timeout_s * 1e9);
    std::int64_t team = 0;
    while ((team = bus_->team_origin_ns.load(std::memory_order_acquire)) == 0) {
      if (base::MonotonicNowNs() >= until) {
        std::fprintf(stderr, "aclm: robot %d's part waited %.0f s for the team's start from the coordinator's part\n",
                     o_.robot, o_.lockstep_timeout_s);
        return AbortStart(kExitFailure, /*deactivate=*/true);
      }
      const timespec ts{0, 200'000};
      nanosleep(&ts, nullptr);
    }
    const double offset_s = team_clock_[static_cast<std::size_t>(o_.robot)].offset_s;
    start = team + static_cast<std::int64_t>(std::llround(offset_s * 1e9));  // coordinator clock → this one
    // From now on the run time follows the coordinator's clock (team time): the monitor slews
    // it by the offset's change since the forming (FollowTeamClock).
    for (auto& L : robot_) {
      if (RunsRobot(L->config.index)) L->links.time_shift_ns = &team_time_shift_ns_;
    }
    if (team_joiner_) team_joiner_->drift_from_ns = start;
    if (!o_.quiet) {
      std::printf("aclm[robot %d]: the team's start, in team time: %+.3f ms from its own\n", o_.robot,
                  static_cast<double>(start - bus_->run_origin_ns.load()) * 1e-6);
      std::fflush(stdout);
    }
  }
  origin_ns_ = start;
  for (auto& L : robot_) {
    if (!RunsRobot(L->config.index)) continue;
    L->config.origin_ns = start;
    if (hal::can::LockstepCanClock* c = can_team_->lockstep_clock(L->config.index)) c->AdvanceTo(start);
    L->state.stamp_ns = 0;
    if (poll && OnePart()) {
      bus_->can.start[static_cast<std::size_t>(L->config.index)] = L->state;
      bus_->can.start_ready[static_cast<std::size_t>(L->config.index)].store(true, std::memory_order_release);
      bus_->can.started.Arrive();
    }
  }
  if (poll && OnePart()) {
    const timespec dl = LockstepDeadline();  // the lockstep timeout (it was that times itself)
    if (bus_->can.started.Wait(&dl) != base::RtStatus::kOk) {
      std::fprintf(stderr, "aclm: the %s part waited %.0f s for the robots' first CAN readings on bus '%s' "
                   "(%u robot(s) not started)\n", ToString(o_.part), o_.lockstep_timeout_s, o_.bus.c_str(),
                   bus_->can.started.remaining());
      return AbortStart(kExitFailure, /*deactivate=*/false);
    }
    for (auto& L : robot_) {
      if (!RunsRobot(L->config.index)) L->state = bus_->can.start[static_cast<std::size_t>(L->config.index)];
    }
  }
  for (auto& L : robot_) {
    if (!poll && !RunsRobot(L->config.index)) continue;
    const sim_hal::RobotPlacement& pl = spec_.robots[static_cast<std::size_t>(L->config.index)];
    (void)L->estimator->Initialize(L->state, pl.x, pl.y, pl.ground_z + 0.04);
    L->estimate = L->estimator->estimate();
    est::ToBaseState(L->estimate, &L->base);
  }
  return kExitOk;
}

int TeamRuntime::MakeSource() {
  // Every robot's nominal pose and standing reference (its loop's), then the plan source
  // (the one line that picks the MPC).
  std::vector<control::RobotNominal> nominal;
  for (auto& L : robot_) {
    ComputeNominal(L.get());
    nominal.push_back(L->nominal);
    StandReference(*L, sample_.mass, L->nominal.p_com, &L->hold);
    L->ref = L->hold;
  }
  const bool robot_part = o_.part == RuntimeRole::kRobot;
  if (!RunsMpc() && !(robot_part && MpcPlans())) return kExitOk;  // the nominals only
  {
    ReferenceSourceSettings rs;
    const ScenarioConfig& sc = scenario_.scenario;
    rs.reference.mass = sample_.mass;
    rs.reference.payload_share = robot_[0]->config.payload_share;
    rs.reference.nodes = std::min(control::kPlanMaxNodes, static_cast<int>(std::llround(sc.mpc.horizon / sc.mpc.dt)));
    rs.reference.node_dt = sc.mpc.dt;
    rs.reference.walk_speed = sc.speed;
    rs.reference.swing_s = sc.gait.swing_duration;
    rs.reference.double_support_s = std::max(0.0, 0.5 * sc.gait.cycle - sc.gait.swing_duration);
    rs.reference.swing_apex = sc.gait.swing_clearance;
    rs.reference.trot_in_place_s = 1.0;
    const Eigen::Vector3d d(goal_[0] - sc.start_position[0], goal_[1] - sc.start_position[1], 0.0);
    rs.reference.walk_distance = d.norm();
    rs.reference.enable_walk = d.norm() > 1e-3;
    rs.reference.enable_trot = sc.gait.type == planning::GaitType::kTrot;
    if (d.norm() > 1e-3) rs.reference.walk_direction = d.normalized();
    ApplyReferenceMotion(motion_, static_cast<double>(end_ns_) * 1e-9, &rs.reference);
    rs.payload_start = sc.start_position;
    rs.payload_yaw = sc.start_yaw;
    if (MpcPlans()) {
      PlannerScene scene;
      std::string error;
      try {
        scene = MakePlannerScene(scenario_, planning::SolverKind::kDistributed);
      } catch (const ConfigError& e) {
        error = e.what();
      }
      // The mpc-robot-<i> workers (WorkerCpu, kWorkerPriority).
      for (int i = 0; i < robots_; ++i) scene.setup.cpus[static_cast<std::size_t>(i)] = WorkerCpu(i);
      scene.setup.worker_fifo = o_.rt;
      scene.setup.worker_priority = kWorkerPriority;
      // The team in several processes: the ADMM messages over UDP on this host, on a port of
      // the bus's own (teams on other buses do not hear each other); every robot's
      // subproblem in its own process. The coordinator waits for the robots' answers as long
      // as for any lockstep partner (the run stays deterministic).
      MpcSourceSettings ms;
      if (OnePart() && error.empty()) {
        // The [link] faults over UDP: loss only (a seeded draw per message, a marker instead
        // of the message: the lockstep stays deterministic); the simulated network itself is
        // replaced by the real one.
        const LinkConfig& lc = scene.link;
        if (lc.delay_max > 0.0 || lc.duplicate > 0.0 || lc.partition_robot >= 0) {
          error = "the team in several processes injects only loss into its UDP link (--link-loss); "
                  "delay, duplicates and partitions are the simulated network's (aclm run --link lcm)";
        }
        scene.link.lcm = false;
        UdpLinkConfig uc = TeamLinkConfig();
        uc.deadline = std::min(o_.lockstep_timeout_s, 10.0);  // UdpLink takes at most 10 s
        // With mirrored ports (wall clock only) the window can be lost on the way: a robot that
        // missed it sends no warm start, and the coordinator must not wait for one longer than
        // the MPC period (the slice's bound below); it plans with the robot's previous iterate.
        if (o_.mirror_ports) uc.deadline = static_cast<double>(mpc_period_ns_) * 1e-9;
        uc.loss = lc.loss;
        uc.loss_seed = lc.seed;
        uc.miss_limit = lc.miss_limit;
        if (error.empty()) {
          udp_link_ = UdpLink::Open(uc, robot_part ? UdpLinkRole::kRobot : UdpLinkRole::kCoordinator,
                                    robot_part ? o_.robot : 0, robots_, scene.setup.nodes, &error);
        }
        if (udp_link_ && !robot_part) {
          // A slice is waited for: in lockstep up to the lockstep timeout (a hung robot), on the
          // wall clock up to one MPC period (a later one could not be used).
          const double slice_timeout_s = lockstep_ ? o_.lockstep_timeout_s : static_cast<double>(mpc_period_ns_) * 1e-9;
          remote_robots_ = std::make_unique<BusRemoteRobots>(bus_, robots_, slice_timeout_s,
                                                             scenario_.scenario.link.silence_after, bus_,
                                                             port_mirror_.get());
          udp_link_->SetGiveUp(&BusRemoteRobots::Lost, remote_robots_.get());
          ms.remote = remote_robots_.get();
          ms.link = udp_link_.get();
        }
      }
      if (error.empty()) {
        try {  // its mpc-robot-<i> workers: a thread that cannot be created is an error here
          mpc_->source = MakeMpcPlanSource(std::move(scene), ms, nominal.data(), robots_, &error);
        } catch (const std::system_error& e) {
          error = std::string("cannot create the MPC worker threads: ") + e.what();
        }
      }
      if (!mpc_->source) {
        std::fprintf(stderr, "aclm: planner: %s\n", error.c_str());
        return AbortStart(kExitFailure, /*deactivate=*/false);
      }
      // The workers' grants, as for the loops above.
      std::array<base::ThreadGrant, planning::kMaxRobots> wg{};
      const int n = mpc_->source->WorkerGrants(wg.data(), static_cast<int>(wg.size()));
      for (int i = 0; i < n; ++i) {
        const char* line = AddGrant(wg[static_cast<std::size_t>(i)]);
        if (!o_.quiet && RunsMpc()) std::printf("  %s\n", line);
      }
    } else {
      mpc_->source = MakeReferencePlanSource(rs, nominal.data(), robots_);
    }
  }

  return kExitOk;
}

int TeamRuntime::ActivateMotors() {
  // The motors are activated only now, once the plan source exists: between the handshake
  // and the first loop tick nothing slow runs (the drivers' watchdog is ≈ 25 ms).
  for (auto& L : robot_) {
    if (!RunsRobot(L->config.index)) continue;  // another process's robot
    const hal::HalStatus a = L->hal->Activate();
    if (a != hal::HalStatus::kOk) {
      std::fprintf(stderr, "aclm: robot %d: HAL activation failed: %s\n", L->config.index, hal::ToString(a));
      return AbortStart(kExitFailure, /*deactivate=*/true);
    }
  }
  return kExitOk;
}

// Robot i's part with the MPC: its subproblem's thread (not RT-pinned yet: default policy;
// it waits on its socket and the bus). It starts now and idles until the coordinator opens
// the first window, after every part is up.
int TeamRuntime::StartSubproblem() {
  if (o_.part != RuntimeRole::kRobot || !udp_link_ || !mpc_->source || mpc_->source->robot_side() == nullptr) {
    return kExitOk;
  }
  subproblem_ = std::make_unique<RemoteSubproblemLoop>();
  RemoteSubproblemLoop& L = *subproblem_;
  L.bus = bus_;
  L.robot = o_.robot;
  L.side = mpc_->source->robot_side();
  L.link = udp_link_.get();
  L.mirror = port_mirror_.get();
  L.stop = &bus_->coordinator_done;
  L.abort = &abort_;
  L.run_over = &bus_->stop;
  // Once the run is over, how long it waits for a coordinator that has said nothing: in
  // lockstep a last solve may still need its answers (the lockstep's limit); on the wall clock
  // a solve takes one MPC period, so 1 s of silence after the end is a coordinator that is gone.
  L.idle_timeout_s = lockstep_ ? o_.lockstep_timeout_s : 1.0;
  L.window_seen = bus_->subproblem[static_cast<std::size_t>(o_.robot)].window_event.generation();
  // Robot i's own slices: written by this thread, read by its wbc thread (the coordinator's
  // plans name them; set before the gate opens the loops).
  own_slices_ = std::make_unique<RobotSliceStore>();
  L.slices = own_slices_.get();
  for (auto& R : robot_) {
    if (!RunsRobot(R->config.index)) continue;
    R->slice_in = std::make_unique<control::RobotPlan>();
    R->links.own_slices = own_slices_.get();
  }
  // The thread of robot i's subproblem is its mpc-robot-<i> worker of one process: the same
  // CPU of the --cpus order, SCHED_FIFO at the mpc thread's priority with --rt (the
  // coordinator waits on it).
  base::CompletionCounter applied;
  applied.Reset(1);
  try {
    subproblem_thread_ = std::thread([this, &applied] {
      base::ThreadRequest req;
      req.name = "subproblem";
      req.cpu = WorkerCpu(o_.robot);
      req.fifo = o_.rt;
      req.priority = kWorkerPriority;
      subproblem_->grant = base::ApplyToCurrentThread(req);
      applied.Arrive();
      RunRemoteSubproblem(subproblem_.get());
    });
  } catch (const std::system_error& e) {
    std::fprintf(stderr, "aclm: cannot create the subproblem thread: %s\n", e.what());
    return AbortStart(kExitFailure, /*deactivate=*/false);
  }
  (void)applied.Wait();
  const char* line = AddGrant(subproblem_->grant);
  if (!sim_ && !subproblem_->grant.all_granted() && !o_.allow_non_rt) {
    std::fprintf(stderr, "aclm: refusing to drive motors: a requested real-time setting was not granted to the "
                 "subproblem thread (%s); fix it (root, --cpus, ulimit -l) or pass --allow-non-rt\n", line);
    return AbortStart(kExitRtRefused, /*deactivate=*/false);
  }
  return kExitOk;
}

// The ADMM link's group and port: the bus's own (teams on other buses do not hear each
// other), the team's TTL (--team-ttl). The forming and the iterates share them.
UdpLinkConfig TeamRuntime::TeamLinkConfig() const {
  UdpLinkConfig uc;
  uc.net.port = 20000 + static_cast<int>(TeamFileHash(o_.bus) % 20000u);
  uc.net.ttl = o_.team_ttl;
  return uc;
}

// The coordinator's and the robots' parts of a team that plans with the MPC form the team
// first, before any CAN bus is opened: a process the formed team refuses (a restarted robot,
// a second robot I) is told so at once and ends without touching its drivers.
int TeamRuntime::FormTeamFirst() {
  if (!OnePart() || o_.part == RuntimeRole::kSim || !MpcPlans()) return kExitOk;
  std::string error;
  if (!FormTeam(TeamLinkConfig(), &error)) {
    std::fprintf(stderr, "aclm: forming the team: %s\n", error.c_str());
    return AbortStart(kExitFailure, /*deactivate=*/false);
  }
  return kExitOk;
}

// The run log, once the team is formed: a process the team refused never truncates the CSV its
// robot's live part writes (the same --log; the path was checked writable in set-up).
int TeamRuntime::OpenRunLog() {
  std::string error;
  if (!run_log_.Open(run_log_config_, &error)) {
    std::fprintf(stderr, "aclm: %s (refused before the motors are activated)\n", error.c_str());
    return AbortStart(kExitFailure, /*deactivate=*/false);
  }
  return kExitOk;
}

// The port mirror's threads, once the team is formed: a process the team refused never sends
// on the team's ports (the coordinator's mirror takes each port from its first sender).
int TeamRuntime::StartPortMirror() {
  if (!port_mirror_) return kExitOk;
  std::string error;
  if (!port_mirror_->Start(&error)) {
    std::fprintf(stderr, "aclm: %s\n", error.c_str());
    return AbortStart(kExitFailure, /*deactivate=*/false);
  }
  return kExitOk;
}

// A part of a team in several processes: it has set up (threads, plan source, motors); the
// loops start once every part has. A part that does not come is named by the time waited.
// The team in several processes forms over the ADMM link's multicast group before its
// first solve (plan/team_forming.h, docs/deployment.md "Forming a team"): the coordinator
// calls until every robot's process has answered with the same run options (their hash, as
// the team bus checks on one host), and measures each robot computer's clock offset; each
// robot's process answers until the team is announced with it in it. Start-up, not RT.
bool TeamRuntime::FormTeam(const UdpLinkConfig& uc, std::string* error) {
  TeamFormingConfig tc;
  tc.net = uc.net;
  tc.channel_prefix = uc.channel_prefix;
  tc.robots = robots_;
  tc.team_hash = TeamFileHash(CanonicalRunOptions(o_));
  const std::int64_t t0 = base::MonotonicNowNs();
  if (o_.part == RuntimeRole::kCoordinator) {
    std::unique_ptr<TeamCaller> caller = TeamCaller::Open(tc, error);
    if (!caller || !caller->Form(o_.lockstep_timeout_s, error)) return false;
    for (int i = 0; i < robots_; ++i) team_clock_[static_cast<std::size_t>(i)] = caller->robot(i);
    team_caller_ = std::move(caller);
  } else {
    std::unique_ptr<TeamJoiner> joiner = TeamJoiner::Open(tc, o_.robot, error);
    if (joiner) joiner->drift_ppm = o_.clock_drift_ppm;  // from the run's start on (CanStart)
    if (!joiner || !joiner->Join(o_.lockstep_timeout_s, error)) return false;
    team_clock_[static_cast<std::size_t>(o_.robot)].joined = true;
    team_clock_[static_cast<std::size_t>(o_.robot)].offset_s = joiner->offset_s();
    team_joiner_ = std::move(joiner);
  }
  team_formed_s_ = static_cast<double>(base::MonotonicNowNs() - t0) * 1e-9;
  if (o_.part == RuntimeRole::kCoordinator && !o_.quiet) {
    std::printf("aclm[coordinator]: team formed over UDP in %.2f s; clock offsets:", team_formed_s_);
    for (int i = 0; i < robots_; ++i) {
      const RobotClock& c = team_clock_[static_cast<std::size_t>(i)];
      std::printf(" robot %d %+.3f ms (round trip %.3f ms)", i, c.offset_s * 1e3, c.round_trip_s * 1e3);
    }
    std::printf("\n");
    std::fflush(stdout);
  }
  return true;
}

int TeamRuntime::WaitForParts() {
  bus_->ready.Arrive();
  const timespec dl = LockstepDeadline();
  if (bus_->ready.Wait(&dl) != base::RtStatus::kOk) {
    std::fprintf(stderr,
                 "aclm: the %s part waited %.0f s for the team's other parts on bus '%s' (%u not set up): "
                 "start them with aclm launch\n",
                 ToString(o_.part), o_.lockstep_timeout_s, o_.bus.c_str(), bus_->ready.remaining());
    return AbortStart(kExitFailure, /*deactivate=*/false);
  }
  return kExitOk;
}

// The coordinator's part off the bus (--mirror-ports): instead of the bus's `ready`, it waits
// for every robot's START (its run-time origin on its own clock, which robot i's part sends
// once its loops run: with the simulated HAL, the world's start). Each is moved to this host's
// clock with the offset the forming measured (team time: robot clock − offset), and the team's
// run time starts at the newest, as the CAN start's rule. Start-up, not RT.
int TeamRuntime::WaitForRobotStarts() {
  const std::int64_t until = base::MonotonicNowNs() + static_cast<std::int64_t>(o_.lockstep_timeout_s * 1e9);
  // First the go: once every robot's part is set up (off the bus: START's flag) or has started
  // (on a bus it shares with the simulator, whose start it sends), the robots off the bus
  // activate their motors (the bus's `ready` does that on one host).
  for (;;) {
    int waiting = 0;
    for (int i = 0; i < robots_; ++i) {
      const auto k = static_cast<std::size_t>(i);
      waiting += bus_->robot_set_up[k].load(std::memory_order_acquire) ||
                         bus_->robot_origin_ns[k].load(std::memory_order_acquire) != 0
                     ? 0
                     : 1;
    }
    if (waiting == 0) break;
    if (base::MonotonicNowNs() >= until) {
      std::fprintf(stderr, "aclm: the coordinator's part waited %.0f s for the robots' parts to be set up over the port "
                   "mirror (%d robot(s) not heard)\n", o_.lockstep_timeout_s, waiting);
      return AbortStart(kExitFailure, /*deactivate=*/false);
    }
    const timespec ts{0, 1'000'000};
    nanosleep(&ts, nullptr);
  }
  bus_->team_go.store(true, std::memory_order_release);
  if (port_mirror_) port_mirror_->Notify();
  for (;;) {
    int missing = 0;
    for (int i = 0; i < robots_; ++i) {
      missing += bus_->robot_origin_ns[static_cast<std::size_t>(i)].load(std::memory_order_acquire) == 0 ? 1 : 0;
    }
    if (missing == 0) break;
    if (base::MonotonicNowNs() >= until) {
      std::fprintf(stderr, "aclm: the coordinator's part waited %.0f s for the robots' starts over the port mirror "
                   "(%d robot(s) not heard): start them with aclm launch --mirror-ports\n", o_.lockstep_timeout_s,
                   missing);
      return AbortStart(kExitFailure, /*deactivate=*/false);
    }
    const timespec ts{0, 1'000'000};
    nanosleep(&ts, nullptr);
  }
  std::int64_t origin = std::numeric_limits<std::int64_t>::min();
  std::int64_t first = std::numeric_limits<std::int64_t>::max();
  for (int i = 0; i < robots_; ++i) {
    const double offset_s = team_clock_[static_cast<std::size_t>(i)].offset_s;
    const std::int64_t o = bus_->robot_origin_ns[static_cast<std::size_t>(i)].load(std::memory_order_acquire) -
                           static_cast<std::int64_t>(std::llround(offset_s * 1e9));
    origin = std::max(origin, o);
    first = std::min(first, o);
  }
  origin_ns_ = origin;
  bus_->team_origin_ns.store(origin, std::memory_order_release);  // robots off the bus start there (RUN)
  if (port_mirror_) port_mirror_->Notify();
  if (!o_.quiet) {
    std::printf("aclm[coordinator]: no team bus (--mirror-ports): every robot's start heard; the team's run time is "
                "%+.3f ms on this host's clock (the robots' starts, in team time, agree within %.3f ms)\n",
                static_cast<double>(base::MonotonicNowNs() - origin) * 1e-6, static_cast<double>(origin - first) * 1e-6);
    std::fflush(stdout);
  }
  return kExitOk;
}

// Robot i's part off the bus: it is set up (its mirror's START says so) and waits for the
// coordinator's go before its motors are activated, as the bus's `ready` would make it wait.
int TeamRuntime::WaitForGo() {
  bus_->robot_set_up[static_cast<std::size_t>(o_.robot)].store(true, std::memory_order_release);
  if (port_mirror_) port_mirror_->Notify();
  const std::int64_t until = base::MonotonicNowNs() + static_cast<std::int64_t>(o_.lockstep_timeout_s * 1e9);
  while (!bus_->team_go.load(std::memory_order_acquire)) {
    if (base::MonotonicNowNs() >= until) {
      std::fprintf(stderr, "aclm: robot %d's part waited %.0f s for the coordinator's go over the port mirror\n", o_.robot,
                   o_.lockstep_timeout_s);
      return AbortStart(kExitFailure, /*deactivate=*/false);
    }
    const timespec ts{0, 500'000};
    nanosleep(&ts, nullptr);
  }
  return kExitOk;
}

int TeamRuntime::StartPayloadId() {
  // The payload-id thread (not RT: default policy, no CPU, never waited on by a loop except
  // through the lockstep hand-off of payload_id_loop.h).
  if (payload_id_) {
    try {
      payload_id_thread_ = std::thread([this] {
        base::ThreadRequest req;
        req.name = "payload-id";
        (void)base::ApplyToCurrentThread(req);
        RunPayloadId(payload_id_.get());
      });
    } catch (const std::system_error& e) {
      std::fprintf(stderr, "aclm: cannot create the payload-id thread: %s\n", e.what());
      return AbortStart(kExitFailure, /*deactivate=*/true);
    }
  }

  return kExitOk;
}

}  // namespace aclm::firmware::team_runtime_detail
