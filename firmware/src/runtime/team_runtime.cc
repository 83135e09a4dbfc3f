// The team runtime's composition (team_runtime.h; docs/firmware.md, docs/runtime.md): the
// signals, the RT threads and their start gate, the start of the motors, the monitor and the
// teardown. The set-up of every part is team_runtime_setup.cc, the summary
// team_runtime_summary.cc (the class: team_runtime_impl.h). The loops' work lives in the
// parts: robot_loop, mpc_loop, stepper, team_supervisor, run_log, can_team.
#include "aclm/firmware/runtime/team_runtime.h"

#include "team_runtime_impl.h"

namespace aclm::firmware {
namespace team_runtime_detail {

std::atomic<int> g_signal{0};
std::atomic<int> g_release{0};

}  // namespace team_runtime_detail

namespace {

// ---- signals -------------------------------------------------------------------------------
extern "C" void OnStopSignal(int sig) { team_runtime_detail::g_signal.store(sig, std::memory_order_relaxed); }
// SIGUSR1: the local, explicit release of a latched operator stop.
extern "C" void OnReleaseSignal(int) { team_runtime_detail::g_release.store(1, std::memory_order_relaxed); }

struct SignalScope {
  struct sigaction old_int {}, old_term {}, old_usr1 {};
  SignalScope() {
    team_runtime_detail::g_signal.store(0);
    team_runtime_detail::g_release.store(0);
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

}  // namespace

namespace team_runtime_detail {

// ---- thread plumbing -----------------------------------------------------------------------
void TeamRuntime::Prologue(int thread_index, const base::ThreadRequest& req, base::ThreadGrant* grant) {
  *grant = base::ApplyToCurrentThread(req);
  base::PrefaultStack(256 * 1024);
  ready_.Arrive();
  if (o_.hooks.rt_thread_ready) o_.hooks.rt_thread_ready(o_.hooks.ctx, thread_index);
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
  // The period's thread: the stepper, or in the coordinator's part its coordinator thread
  // (the simulator's periods, or with --hal can --clock wall its own clock) in the same slot.
  const bool period_thread = has_stepper_ || o_.part == RuntimeRole::kCoordinator;
  const int nthreads = robots_ + 1 + (period_thread ? 1 : 0);
  auto cpu_of = [&](int t) { return ncpu > 0 ? cpus[static_cast<std::size_t>(t % ncpu)] : -1; };
  thread_names_.clear();
  for (int i = 0; i < robots_; ++i) thread_names_.push_back("wbc-" + std::to_string(i));
  thread_names_.push_back("mpc");
  if (period_thread) thread_names_.push_back(has_stepper_ ? "stepper" : "coordinator");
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

  // The threads of the parts this process runs (all of them in one process).
  int made = 0;
  for (int i = 0; i < robots_; ++i) made += RunsRobot(i) ? 1 : 0;
  made += RunsMpc() ? 1 : 0;
  made += has_stepper_ && RunsSim() ? 1 : 0;
  made += o_.part == RuntimeRole::kCoordinator ? 1 : 0;
  ready_.Reset(static_cast<std::uint32_t>(made));
  threads_.reserve(static_cast<std::size_t>(made));
  // A thread that cannot be created (std::system_error) ends the start-up cleanly: the
  // threads already made are released through the abort gate and joined by the caller —
  // never std::terminate. No motor is active yet.
  try {
    for (int i = 0; i < robots_; ++i) {
      if (!RunsRobot(i)) continue;
      RobotLoop* L = robot_[static_cast<std::size_t>(i)].get();
      if (o_.hooks.fail_thread_creation == static_cast<int>(threads_.size())) {
        throw std::system_error(std::make_error_code(std::errc::resource_unavailable_try_again), "drill");
      }
      threads_.emplace_back([this, L, i] { WbcThread(L, i); });
    }
    if (o_.hooks.fail_thread_creation == static_cast<int>(threads_.size())) {
      throw std::system_error(std::make_error_code(std::errc::resource_unavailable_try_again), "drill");
    }
    if (RunsMpc()) threads_.emplace_back([this] { MpcThread(robots_); });
    if (o_.part == RuntimeRole::kCoordinator) threads_.emplace_back([this] { CoordinatorThread(robots_ + 1); });
    if (sim_) {
      if (RunsSim()) threads_.emplace_back([this] { StepperThread(robots_ + 1); });
    } else if (lockstep_ && RunsSim()) {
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

// What the OS granted one thread: its line for the summary, and whether every RT setting was.
const char* TeamRuntime::AddGrant(const base::ThreadGrant& g) {
  char line[160];
  base::FormatGrant(g, line, sizeof(line));
  grant_lines_.emplace_back(line);
  all_granted_ = all_granted_ && g.all_granted();
  return grant_lines_.back().c_str();
}

// ---- threads -------------------------------------------------------------------------------
void TeamRuntime::WbcThread(RobotLoop* L, int thread_index) {
  Prologue(thread_index, requests_[static_cast<std::size_t>(thread_index)], &L->grant);
  if (!WaitGate()) return;
  if (o_.hooks.rt_thread_started) o_.hooks.rt_thread_started(o_.hooks.ctx, thread_index);
  if (lockstep_) {
    std::uint32_t seen = bus_->tick.generation();
    hal::can::LockstepCanClock* can_clock = sim_ ? nullptr : can_team_->lockstep_clock(L->config.index);
    while (!bus_->stop.load(std::memory_order_acquire)) {
      // CAN: this robot's clock to the period's run time (the stepper's; its own origin).
      if (can_clock != nullptr) can_clock->AdvanceTo(L->config.origin_ns + bus_->can.t_ns.load(std::memory_order_acquire));
      if (o_.hooks.stall_wbc_after_s >= 0.0 && L->config.index == robots_ - 1 &&
          static_cast<double>(now_ns_.load(std::memory_order_relaxed)) * 1e-9 >= o_.hooks.stall_wbc_after_s) {
        for (;;) pause();  // drill: the cycle never ends (ends with the process)
      }
      RunRobotCycle(L);
      if (!sim_) bus_->can.Sent(L->config.index, seen);  // CAN: the frames are on the wire (the sim HAL counts its own)
      const timespec dl = LockstepDeadline(2.0);
      ACLM_DEMAND(bus_->tick.WaitForChange(seen, &dl) == base::RtStatus::kOk,
                  "lockstep wait timed out: a wbc thread waited too long for the stepper");
      seen = bus_->tick.generation();
    }
  } else {
    base::PeriodicTimer timer(period_ns_);
    timer.Start();
    while (!bus_->stop.load(std::memory_order_acquire) && !local_stop_.load(std::memory_order_acquire)) {
      const base::RtStatus ws = timer.WaitNext();
      (void)ws;
      if (bus_->stop.load(std::memory_order_acquire) || local_stop_.load(std::memory_order_acquire)) break;
      L->hist[kStageWake].Record(timer.last_wake_latency_ns());
      RunRobotCycle(L);
      L->overruns = timer.overruns();
      // CAN in one process: robot 0's thread steps the supervisor (in several processes the
      // coordinator's part does, on its own clock: RunCoordinatorWall).
      if (!sim_ && L->config.index == 0 && !OnePart()) {
        const std::int64_t now = L->state.stamp_ns;
        supervisor_->Step(now);
        if (now >= end_ns_ && end_ns_ > 0) supervisor_->EndByDuration(now);
        if (supervisor_->stop_at_ns() >= 0) bus_->stop.store(true, std::memory_order_release);
      }
    }
  }
  Epilogue(thread_index);
}

void TeamRuntime::MpcThread(int thread_index) {
  // The generation before Prologue says ready: once every thread is ready the gate opens and
  // the stepper may signal `start` at once (read after, a first signal would be missed and
  // the stepper would wait out its lockstep timeout: seen once under a loaded ctest -j2).
  const std::uint32_t gen0 = mpc_->start.generation();
  Prologue(thread_index, requests_[static_cast<std::size_t>(thread_index)], &mpc_->grant);
  if (!WaitGate()) return;
  if (o_.hooks.rt_thread_started) o_.hooks.rt_thread_started(o_.hooks.ctx, thread_index);
  if (lockstep_) {
    RunMpcLockstep(mpc_.get(), gen0, bus_->stop);
  } else {
    RunMpcPeriodic(mpc_.get(), bus_->stop);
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

void TeamRuntime::CoordinatorThread(int thread_index) {
  base::ThreadRequest req = requests_[static_cast<std::size_t>(thread_index)];
  req.name = "coordinator";
  // Before Prologue says ready (as MpcThread's): the simulator's part may ask for the first
  // period as soon as every part is set up, which needs this thread ready.
  const std::uint32_t seen = bus_->coordinate.generation();
  Prologue(thread_index, req, &coordinator_grant_);
  if (!WaitGate()) return;
  if (o_.hooks.rt_thread_started) o_.hooks.rt_thread_started(o_.hooks.ctx, thread_index);
  if (CoordinatorOffBus() || (!lockstep_ && !sim_)) {
    // Its own clock: off the bus (--mirror-ports), or with --hal can --clock wall (no simulator).
    RunCoordinatorWall(&coordinator_, bus_, period_ns_, origin_ns_, end_ns_);
  } else {
    RunCoordinatorPeriods(&coordinator_, bus_, seen, o_.lockstep_timeout_s);  // the simulator's periods
  }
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
// The order is the safety argument: threads made and their grants checked, telemetry (the
// remote stop) up, buses open, plan source made, and only then the motors activated; nothing
// slow between the activation and the release of the loops.
int TeamRuntime::Run(RunResult* result) {
  SignalScope signals;
  int rc = Setup();
  if (rc != kExitOk) return rc;
  const bool locked = base::LockAllMemory() == base::RtStatus::kOk;

  rc = StartThreads();
  if (rc != kExitOk) return AbortStart(rc, /*deactivate=*/false);
  // What the OS granted, per RT thread.
  all_granted_ = locked;
  grant_lines_.clear();
  for (auto& L : robot_) {
    if (RunsRobot(L->config.index)) (void)AddGrant(L->grant);
  }
  if (RunsMpc()) (void)AddGrant(mpc_->grant);
  if (o_.part == RuntimeRole::kCoordinator) (void)AddGrant(coordinator_grant_);
  if (has_stepper_ && RunsSim()) (void)AddGrant(stepper_->grant);
  if (!o_.quiet && RunsMpc()) {
    std::printf("aclm: threads (policy, priority, CPUs as granted):\n");
    for (const std::string& g : grant_lines_) std::printf("  %s\n", g.c_str());
    std::printf("  memory: %s\n", locked ? "mlockall granted, stacks pre-faulted"
                                         : "mlockall REFUSED (pages may fault on deadlines)");
  }
  if (result) {
    result->grants = grant_lines_;
    result->all_rt_granted = all_granted_;
  }
  if (!sim_ && !all_granted_ && !o_.allow_non_rt) {
    std::fprintf(stderr,
                 "aclm: refusing to drive motors: a requested real-time setting was not granted "
                 "(see the lines above); fix it (root, --cpus, ulimit -l) or pass --allow-non-rt\n");
    if (result) result->rt_refused = true;
    return AbortStart(kExitRtRefused, /*deactivate=*/false);
  }

  if ((RunsMpc() || o_.part == RuntimeRole::kRobot) && (rc = StartTelemetry()) != kExitOk) return rc;
  if ((rc = FormTeamFirst()) != kExitOk) return rc;
  if ((rc = StartPortMirror()) != kExitOk) return rc;
  if ((rc = OpenRunLog()) != kExitOk) return rc;
  if ((rc = OpenCanBuses()) != kExitOk) return rc;
  if (!sim_ && (rc = CanStart(true)) != kExitOk) return rc;
  if ((rc = MakeSource()) != kExitOk) return rc;
  if ((rc = StartSubproblem()) != kExitOk) {
    if (result && rc == kExitRtRefused) result->rt_refused = true;
    return rc;
  }
  if (o_.hooks.setup_step) o_.hooks.setup_step(o_.hooks.ctx, "plan source");
  // A part of a team in several processes: every part set up before any motor is activated
  // (a robot's drivers are not left active, with their watchdog running, while it waits).
  if (OnePart() && (rc = CoordinatorOffBus() ? WaitForRobotStarts() : RobotOffBus() ? WaitForGo() : WaitForParts()) !=
                       kExitOk) {
    return rc;
  }
  if ((rc = ActivateMotors()) != kExitOk) return rc;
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
  if (!sim_ && (rc = CanStart(false)) != kExitOk) return rc;

  // Goals: the MPC follows them once it has a plan; the reference source never does.
  slots_->goal_state.store(MpcPlans() ? TelemetrySlots::kGoalsNotYet : TelemetrySlots::kGoalsUnsupported);
  if (!o_.quiet && RunsMpc()) {
    std::printf("aclm: scenario %s, %d robot(s), hal %s, clock %s, %.1f s, WBC %.0f Hz, MPC %.0f Hz (%s%s%s)%s\n",
                scenario_.scenario.name.c_str(), robots_, o_.hal.c_str(), o_.clock.c_str(),
                static_cast<double>(end_ns_) * 1e-9, 1e9 / static_cast<double>(period_ns_),
                1e9 / static_cast<double>(mpc_period_ns_), mpc_->source->name(),
                motion_ != ReferenceMotion::kAuto ? ", motion " : "",
                motion_ != ReferenceMotion::kAuto ? ToString(motion_) : "",
                o_.ground_truth ? ", ground-truth base state" : "");
    std::fflush(stdout);
  }

  if (RunsMpc() && (rc = StartPayloadId()) != kExitOk) return rc;

  // Go.
  if (o_.hooks.setup_step) o_.hooks.setup_step(o_.hooks.ctx, "go");
  gate_.Signal();
  Monitor();
  return Finish(result);
}

// Robot i's part: answers the coordinator's clock probes and takes its offset from its
// announcements (plan/team_forming.h). Off the bus its run time is its own computer's clock:
// the shift the robot loop subtracts moves toward the offset's change since the forming by at
// most kMaxTeamTimeSlew per second (the run time never steps: at 1000 ppm a 2 ms period is
// 2 µs longer or shorter), minus --clock-drift-ppm's injected gain. Monitor thread, not RT.
void TeamRuntime::FollowTeamClock() {
  if (!team_joiner_) return;
  (void)team_joiner_->Follow();
  if (!RobotOffBus() || team_joiner_->drift_from_ns == 0) return;  // on a shared bus: the simulator's clock
  const std::int64_t now = base::MonotonicNowNs();
  const std::int64_t target =
      std::llround((team_joiner_->offset_s() - team_clock_[static_cast<std::size_t>(o_.robot)].offset_s) * 1e9);
  if (team_time_followed_at_ns_ != 0) {
    const std::int64_t step =
        std::max<std::int64_t>(1, std::llround(static_cast<double>(now - team_time_followed_at_ns_) * kMaxTeamTimeSlew));
    team_time_correction_ns_ += std::clamp(target - team_time_correction_ns_, -step, step);
  }
  team_time_followed_at_ns_ = now;
  const std::int64_t from = team_joiner_->drift_from_ns;
  team_time_injected_ns_ =
      now > from ? std::llround(static_cast<double>(now - from) * o_.clock_drift_ppm * 1e-6) : 0;
  team_time_shift_ns_.store(team_time_correction_ns_ - team_time_injected_ns_, std::memory_order_relaxed);
}

// The main thread while the loops run: logs, black-box dumps, progress lines.
void TeamRuntime::Monitor() {
  std::int64_t next_progress_ns = 1'000'000'000;
  std::int64_t next_flush_ns = base::MonotonicNowNs() + 1'000'000'000;
  bool signal_dumped = false;
  while (!bus_->stop.load(std::memory_order_acquire) && !local_stop_.load(std::memory_order_acquire)) {
    const timespec ts{0, 20'000'000};
    nanosleep(&ts, nullptr);
    StopAskedOfThePart();
    FollowTeamClock();
    // The CSV is flushed on every mode change and once a second (a killed run loses at most
    // its last second); a printed transition reaches a piped stdout at once (an operator's
    // script waits for it: tests/vcan/scripts/run_can_reset.sh).
    const std::size_t seen = run_log_.transitions().size();
    run_log_.DrainTransitions();
    run_log_.Drain();
    const bool mode_changed = run_log_.transitions().size() != seen;
    if (mode_changed && !o_.quiet) std::fflush(stdout);
    if (mode_changed || base::MonotonicNowNs() >= next_flush_ns) {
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
      ShareBlackBoxTrigger();
      DumpBlackBox(false);
    }
    // The progress line: the whole team's process, or the coordinator's (it sees every
    // robot's mode and position on the bus, the payload's from the simulator).
    if (o_.part == RuntimeRole::kCoordinator) now_ns_.store(bus_->coordinate_t_ns.load(std::memory_order_relaxed));
    if (CoordinatorOffBus()) DeclareSilentRobotsLost();
    if (team_caller_) {
      // A process that asks to join the formed team (a restarted robot, a second robot I) is
      // refused, naming why (it says so and exits); the team goes on.
      const int n = team_caller_->Serve(0.0);
      if (n > 0 && late_refusals_ == 0) {
        std::printf("aclm[coordinator]: a process asked to join the formed team: refused (the team goes on)\n");
        std::fflush(stdout);
      }
      late_refusals_ += n;
    }
    // --hal can with the coordinator off the bus: no simulator ends the run on the robots'
    // bus; the coordinator's end (its RUN word, which this part's mirror stores) does.
    if (o_.part == RuntimeRole::kRobot && !sim_ && o_.mirror_ports &&
        bus_->stop_at_ns.load(std::memory_order_acquire) >= 0) {
      bus_->stop.store(true, std::memory_order_release);
    }
    // The sequencer stopped resuming carry after holds (operator_requests.h): no transition
    // says so, so the monitor does, once per refusal.
    if (supervisor_ && RunsMpc() && !o_.quiet) {
      const RequestArbiter& a = supervisor_->requests();
      const int refused = a.resumes_refused();
      if (refused > resume_refusals_said_) {
        resume_refusals_said_ = refused;
        std::printf("  [%8.3f s] sequencer: not resuming carry: %s after holds; the team holds in ready until an "
                    "operator's carry\n", static_cast<double>(now_ns_.load(std::memory_order_relaxed)) * 1e-9,
                    ResumeLimitText().c_str());
        std::fflush(stdout);
      }
    }
    // Robot I's part: it began holding on its own (no supervisor said so: robot_loop.h).
    for (auto& L : robot_) {
      if (!RunsRobot(L->config.index) || own_hold_said_) continue;
      const std::int64_t at = L->own_hold_at_ns.load(std::memory_order_acquire);
      if (at < 0) continue;
      own_hold_said_ = true;
      std::printf("  [%8.3f s] robot %d: carry -> ready (its own hold: plan %.3f s old, no supervisor's hold)\n",
                  static_cast<double>(at) * 1e-9, L->config.index,
                  static_cast<double>(L->own_hold_age_ns.load(std::memory_order_relaxed)) * 1e-9);
      std::fflush(stdout);
    }
    const std::int64_t now = now_ns_.load(std::memory_order_relaxed);
    if (!o_.quiet && RunsMpc() && now >= next_progress_ns) {
      next_progress_ns += 1'000'000'000;
      std::printf("  t = %5.1f s", static_cast<double>(now) * 1e-9);
      for (auto& L : robot_) {
        std::printf("  r%d %s x %.2f z %.2f", L->config.index, ToString(static_cast<Mode>(L->io->mode.load())),
                    L->io->progress_x.load(std::memory_order_relaxed), L->io->progress_z.load(std::memory_order_relaxed));
      }
      if (has_payload_ && !CoordinatorOffBus()) {  // (off the bus the simulator's payload is not seen)
        std::printf("  payload x %.2f", OnePart() ? bus_->payload_x.load(std::memory_order_relaxed)
                                                  : stepper_->payload_x.load(std::memory_order_relaxed));
      }
      std::printf("\n");
      std::fflush(stdout);
    }
  }
}

// After the loops: join, logs, motors out of motor mode, outputs, the summary.
int TeamRuntime::Finish(RunResult* result) {
  // The loops have ended: wake anything still waiting, join.
  bus_->tick.Signal();
  mpc_->start.Signal();
  if (o_.part == RuntimeRole::kCoordinator) bus_->coordinate.Signal();
  for (std::thread& t : threads_) t.join();
  // The coordinator's solves are over (its mpc thread is joined): the robots' subproblems end.
  if (o_.part == RuntimeRole::kCoordinator) bus_->coordinator_done.store(true, std::memory_order_release);
  if (CoordinatorOffBus() && port_mirror_) {
    // The robots' parts hear the end only through the mirror (the RUN word): sent now, then
    // re-sent every 20 ms while this waits.
    port_mirror_->Notify();
    const timespec ts{0, 100'000'000};
    nanosleep(&ts, nullptr);
  }
  if (subproblem_thread_.joinable()) subproblem_thread_.join();  // it sees the coordinator's end within 1 ms
  threads_.clear();
  if (payload_id_thread_.joinable()) {  // after the mpc thread: it may wait on this one
    payload_id_->stop.store(true, std::memory_order_release);
    payload_id_->wake.Signal();
    payload_id_thread_.join();
  }
  run_log_.DrainTransitions();
  // A part that logs other processes' rows waits up to 1 s for their last ones (a robot's part
  // on its own clock may push them after this one's end).
  run_log_.DrainAll(OnePart() ? 1'000'000'000 : 0);
  run_log_.Flush();
  if (black_box_) {
    ShareBlackBoxTrigger();  // a trigger of the run's last moments reaches the robots' parts still running
    DumpBlackBox(true);
  }
  if (problems_) {
    std::string error;
    if (!problems_->Write(o_.dump_wbc_problems, &error)) {
      std::fprintf(stderr, "aclm: %s\n", error.c_str());
    } else {
      // Always printed (also with --quiet): the file is what the option was for.
      std::printf("aclm: %zu WBC problems of robot %d written to %s%s\n", problems_->recorded(), problems_->robot(),
                  o_.dump_wbc_problems.c_str(), problems_->dropped() > 0 ? " (some periods did not fit)" : "");
    }
  }

  // Motors: damping was commanded by the stop sequence; now leave motor mode.
  for (auto& L : robot_) {
    if (!RunsRobot(L->config.index)) continue;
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
  if (!o_.render.empty() && sim_ && RunsSim()) {
    sim_hal::RenderOptions ro;
    std::string error;
    if (!sim_hal::RenderToPng(world_->model(), world_->data(), ro, o_.render, &error)) {
      std::fprintf(stderr, "aclm: --render: %s\n", error.c_str());
    } else if (!o_.quiet) {
      std::printf("aclm: rendered %s\n", o_.render.c_str());
    }
  }
  if (!plot_path_.empty()) WriteRunPlot(log_path_, plot_path_, o_.quiet);
  RunResult local;
  RunResult* r = result ? result : &local;
  r->grants = grant_lines_;
  r->all_rt_granted = all_granted_;
  r->stopped_by_signal = supervisor_->stop_requested() && !supervisor_->stopped_on_fault();
  if (OnePart()) {
    SummarizePart(r);
  } else {
    Summarize(r);
  }
  // A run (or a part) that ends with a non-zero status leaves its black box (unless a dump was
  // written).
  if (black_box_ && r->exit_code != kExitOk && black_box_->dumps() == 0) {
    char cause[96];
    std::snprintf(cause, sizeof(cause), "the run ended with exit status %d", r->exit_code);
    black_box_->Trigger(BlackBoxReason::kExit, -1, now_ns_.load(), cause);
    DumpBlackBox(true);
  }
  if (black_box_) r->black_box_dumps = black_box_->dumps();
  return r->exit_code;
}

// A part of a team asked to stop. Robot I's part (SIGINT, SIGTERM: its computer's operator or
// systemd) asks the coordinator's part (TeamBus::robot_stop_asked, on the bus or through its
// mirror's START), which runs the team's stop sequence as for its own signal: every robot damps,
// then the run ends. If the run has not ended 2 s later (no coordinator is left), robot I's
// part damps its own motors for the shutdown damping (--shutdown-damping) and ends its own loops. The
// coordinator's part forwards each robot's ask once. The 2 s and the damping are run time.
// Main thread (Monitor).
void TeamRuntime::StopAskedOfThePart() {
  // Run time (the robot's loop's newest): in lockstep a stop sequence takes run time, however
  // slowly the periods pass.
  const std::int64_t now = now_ns_.load(std::memory_order_relaxed);
  if (o_.part == RuntimeRole::kRobot) {
    if (stop_asked_ns_ < 0 && g_signal.load(std::memory_order_relaxed) != 0) {
      stop_asked_ns_ = now;
      bus_->robot_stop_asked[static_cast<std::size_t>(o_.robot)].store(true, std::memory_order_release);
      if (port_mirror_) port_mirror_->Notify();
      std::printf("aclm[robot %d]: %s: the team is asked to stop (the coordinator's stop sequence)\n", o_.robot,
                  g_signal.load() == SIGINT ? "SIGINT" : "SIGTERM");
      std::fflush(stdout);
    }
    if (stop_asked_ns_ >= 0 && own_damping_ns_ < 0 && now - stop_asked_ns_ > 2'000'000'000) {
      own_damping_ns_ = now;
      for (auto& L : robot_) {
        if (RunsRobot(L->config.index)) L->forced_mode.store(static_cast<std::uint8_t>(Mode::kDamping));
      }
      std::printf("aclm[robot %d]: no stop sequence 2 s after the signal: damping on its own, then it ends\n",
                  o_.robot);
      std::fflush(stdout);
    }
    const auto damping_ns = static_cast<std::int64_t>(o_.shutdown_damping_s * 1e9);
    if (own_damping_ns_ >= 0 && now - own_damping_ns_ >= damping_ns) {
      local_stop_.store(true, std::memory_order_release);
      abort_.store(true, std::memory_order_release);  // its subproblem's thread ends too
    }
    return;
  }
  if (o_.part != RuntimeRole::kCoordinator) return;
  for (int i = 0; i < robots_; ++i) {
    if (stop_forwarded_[static_cast<std::size_t>(i)] ||
        !bus_->robot_stop_asked[static_cast<std::size_t>(i)].load(std::memory_order_acquire)) {
      continue;
    }
    stop_forwarded_[static_cast<std::size_t>(i)] = true;
    int none = 0;
    (void)g_signal.compare_exchange_strong(none, SIGTERM);  // as if this part had the signal
    std::printf("aclm[coordinator]: robot %d's part was asked to stop: the team stops\n", i);
    std::fflush(stdout);
  }
}

// The coordinator's part off the bus (--mirror-ports): a robot whose mirror has sent nothing
// for 10 × [link] silence_after (1 s by default) is lost, for good, as the launcher says of a
// process that ended on one host: the coordinator stops waiting for its answers, and the team
// holds (the link-silence rule has already seen it after silence_after). Main thread.
void TeamRuntime::DeclareSilentRobotsLost() {
  const std::int64_t limit_ns = static_cast<std::int64_t>(10.0 * scenario_.scenario.link.silence_after * 1e9);
  const std::int64_t now = base::MonotonicNowNs();
  for (int i = 0; i < robots_; ++i) {
    const std::int64_t heard = port_mirror_->last_heard_ns(i);
    std::atomic<bool>& lost = bus_->robot_lost[static_cast<std::size_t>(i)];  // its own bus: only this sets it
    if (lost.load(std::memory_order_relaxed) || heard == 0 || now - heard <= limit_ns) continue;
    lost.store(true, std::memory_order_release);
    std::fprintf(stderr, "aclm[coordinator]: robot %d's part has sent nothing for %.2f s (port mirror) at run time "
                 "%.3f s: lost, the team goes on without it\n", i, static_cast<double>(now - heard) * 1e-9,
                 static_cast<double>(now_ns_.load(std::memory_order_relaxed)) * 1e-9);
  }
}

// A team in several processes: the coordinator's part hands its box's trigger (a fault, its
// signal, an operator's request) to every robot's part once; robot I's part triggers its own
// box from it. The robots' own causes (a failed ACLM_DEMAND, a non-zero exit) stay local.
void TeamRuntime::ShareBlackBoxTrigger() {
  if (o_.part == RuntimeRole::kCoordinator) {
    if (!black_box_->pending()) {
      trigger_shared_ = false;
      return;
    }
    if (trigger_shared_) return;
    trigger_shared_ = true;
    const BlackBoxTrigger t = black_box_->pending_trigger();
    for (int i = 0; i < robots_; ++i) bus_->black_box[static_cast<std::size_t>(i)].Write(t);
    if (port_mirror_) port_mirror_->Notify();
  } else if (o_.part == RuntimeRole::kRobot) {
    base::TripleBuffer<BlackBoxTrigger>& in = bus_->black_box[static_cast<std::size_t>(o_.robot)];
    if (!in.Update()) return;
    const BlackBoxTrigger& t = in.Read();
    black_box_->Trigger(static_cast<BlackBoxReason>(t.reason), t.robot, t.t_ns, t.cause);
  }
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

}  // namespace team_runtime_detail


int RunTeam(const RunOptions& options, RunResult* result) {
  using team_runtime_detail::TeamRuntime;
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
  v.push_back({"estimation::StateEstimator (per robot)", r * sizeof(control::estimation::StateEstimator), "+ BaseKf"});
  v.push_back({"estimation::BaseKf (per robot)", r * sizeof(control::estimation::BaseKf), "heap, estimator constructor"});
  v.push_back({"MpcLoop (incl. histograms)", sizeof(MpcLoop), "heap, start-up"});
  v.push_back({"TeamSafety", sizeof(TeamSafety), "heap, start-up"});
  v.push_back({"TelemetrySlots", sizeof(TelemetrySlots), "heap, start-up"});
  v.push_back({"TeamBus (every hand-off between the parts)", sizeof(TeamBus),
               "heap, start-up (aclm launch: /dev/shm); fixed size, for 8 robots"});
  v.push_back({"  of which the run log's rings (8 robots)", sizeof(RunLogPorts), "the rows of about 8 s each"});
  v.push_back({"black-box rings (per robot, with --blackbox)",
               r * BlackBox::CapacityFor(2'000'000) * sizeof(BlackBoxSlot<WbcRecord>), "heap, start-up (10 s at 500 Hz)"});
  v.push_back({"black-box MPC ring (with --blackbox)", BlackBox::CapacityFor(10'000'000) * sizeof(BlackBoxSlot<MpcRecord>),
               "heap, start-up (10 s at 100 Hz)"});
  v.push_back({"hal::can::CanRobotHal (per robot, CAN)", sizeof(hal::can::CanRobotHal), "heap, start-up"});
  return v;
}

}  // namespace aclm::firmware
