// The stepper of the runtime (runtime/stepper.h, docs/runtime.md).
#include "aclm/firmware/runtime/stepper.h"

#include <time.h>

#include <algorithm>

#include "aclm/base/check.h"
#include "aclm/base/periodic_timer.h"
#include "aclm/firmware/runtime/lockstep.h"
#include "aclm/firmware/runtime/pose.h"
#include "aclm/sim_hal/obstacle_monitor.h"

namespace aclm::firmware {

void CoordinatePeriod(PeriodCoordinator* c, std::int64_t t_ns, PeriodVerdict* v) noexcept {
  c->supervisor->Step(t_ns);
  if (c->lockstep) LockstepMpcTick(c->mpc, t_ns, &c->mpc_state);
  v->stop_at_ns = c->supervisor->stop_at_ns();
  v->stop_requested = c->supervisor->stop_requested();
}

void RunCoordinatorPeriods(PeriodCoordinator* c, TeamBus* bus, std::uint32_t seen, double timeout_s) noexcept {
  for (;;) {
    const timespec dl = LockstepDeadline(2.0 * timeout_s);  // waits on the stepper: 2×
    ACLM_DEMAND(bus->coordinate.WaitForChange(seen, &dl) == base::RtStatus::kOk,
                "lockstep wait timed out: the coordinator waited too long for the simulator's period");
    seen = bus->coordinate.generation();
    if (bus->stop.load(std::memory_order_acquire)) break;
    PeriodVerdict v;
    CoordinatePeriod(c, bus->coordinate_t_ns.load(std::memory_order_acquire), &v);
    bus->stop_at_ns.store(v.stop_at_ns, std::memory_order_release);
    bus->stop_requested.store(v.stop_requested, std::memory_order_release);
    bus->coordinated.Arrive();
  }
}

void RunCoordinatorWall(PeriodCoordinator* c, TeamBus* bus, std::int64_t period_ns, std::int64_t origin_ns,
                        std::int64_t end_ns) noexcept {
  base::PeriodicTimer timer(period_ns);
  timer.Start();
  while (!bus->stop.load(std::memory_order_acquire)) {
    (void)timer.WaitNext();
    const std::int64_t now = base::MonotonicNowNs() - origin_ns;
    if (now < 0) continue;  // the team's start is still ahead (an origin a little in the future)
    bus->coordinate_t_ns.store(now, std::memory_order_release);
    PeriodVerdict v;
    CoordinatePeriod(c, now, &v);
    if (end_ns > 0 && now + period_ns >= end_ns) c->supervisor->EndByDuration(now);
    bus->stop_at_ns.store(c->supervisor->stop_at_ns(), std::memory_order_release);
    bus->stop_requested.store(c->supervisor->stop_requested(), std::memory_order_release);
    if (c->supervisor->stop_at_ns() >= 0) bus->stop.store(true, std::memory_order_release);
  }
}

namespace {
// The period's decisions: here, or asked of the coordinator's process (or, when that runs on
// its own clock, read from what it last said).
void Coordinate(StepperLoop* S, std::int64_t t_ns, PeriodVerdict* v) noexcept {
  TeamBus* bus = S->links.remote_coordinator;
  if (bus == nullptr) {
    CoordinatePeriod(S->links.coordinator, t_ns, v);
    return;
  }
  if (S->config.coordinator_own_clock) {
    bus->coordinate_t_ns.store(t_ns, std::memory_order_release);  // the launcher's run time
    v->stop_at_ns = bus->stop_at_ns.load(std::memory_order_acquire);
    v->stop_requested = bus->stop_requested.load(std::memory_order_acquire);
    return;
  }
  bus->coordinated.Reset(1);
  bus->coordinate_t_ns.store(t_ns, std::memory_order_release);
  bus->coordinate.Signal();
  const timespec dl = LockstepDeadline(S->config.lockstep_timeout_s);
  ACLM_DEMAND(bus->coordinated.Wait(&dl) == base::RtStatus::kOk,
              "lockstep wait timed out: the simulator waited too long for the coordinator's process");
  v->stop_at_ns = bus->stop_at_ns.load(std::memory_order_acquire);
  v->stop_requested = bus->stop_requested.load(std::memory_order_acquire);
}

// The end of the loops: the mpc thread (here) or the coordinator's process is released.
void ReleaseCoordinator(StepperLoop* S) noexcept {
  if (S->config.coordinator_own_clock) return;  // it ends on its own
  if (S->links.remote_coordinator != nullptr) {
    S->links.remote_coordinator->coordinate.Signal();
  } else if (S->config.lockstep) {
    S->links.coordinator->mpc->start.Signal();
  }
}
}  // namespace

// The log ring the back-pressure watches: the first robot's whose process still runs (a
// lost robot's rows stop; the run log merges on without them). Null when none runs.
static const RobotLogRing* BackpressureRing(const StepperLoop* S) noexcept {
  const TeamBus* bus = S->links.remote_coordinator;
  for (int i = 0; i < S->config.robots; ++i) {
    if (bus != nullptr && bus->robot_lost[static_cast<std::size_t>(i)].load(std::memory_order_acquire)) continue;
    return &S->links.backpressure->robot[static_cast<std::size_t>(i)];
  }
  return nullptr;
}

// Lockstep: until every robot has written its command for the period. A robot whose process
// is gone (TeamBus::robot_lost, with the team in several processes) is counted by the
// stepper itself, once per period: its drivers go on without commands (their watchdog).
static void WaitForCommands(StepperLoop* S, sim_hal::SimWorld* w) noexcept {
  const TeamBus* bus = S->links.remote_coordinator;
  if (bus == nullptr) {
    const timespec dl = LockstepDeadline(S->config.lockstep_timeout_s);
    ACLM_DEMAND(w->WaitForAllCommands(&dl) == base::RtStatus::kOk,
                "lockstep wait timed out: the stepper waited too long for a wbc thread's command");
    return;
  }
  const std::int64_t until = base::MonotonicNowNs() + static_cast<std::int64_t>(S->config.lockstep_timeout_s * 1e9);
  for (;;) {
    for (int i = 0; i < S->config.robots; ++i) {
      if (bus->robot_lost[static_cast<std::size_t>(i)].load(std::memory_order_acquire)) (void)w->ArriveFor(i);
    }
    const timespec dl = LockstepDeadline(0.02);  // a robot may be lost while this waits
    if (w->WaitForAllCommands(&dl) == base::RtStatus::kOk) return;
    ACLM_DEMAND(base::MonotonicNowNs() < until,
                "lockstep wait timed out: the simulator waited too long for a robot's command");
  }
}

void RunSimStepper(StepperLoop* S) noexcept {
  sim_hal::SimWorld& w = *S->links.world;
  base::PeriodicTimer timer(S->config.period_ns);
  if (!S->config.lockstep) {
    timer.Start();
    // World time 0 is the first deadline, one period from now.
    if (S->links.remote_coordinator != nullptr) {
      S->links.remote_coordinator->run_origin_ns.store(base::MonotonicNowNs() + S->config.period_ns,
                                                       std::memory_order_release);
    }
  }
  if (S->config.payload) {
    // The payload's row for the initial state (cycle 0), beside the robots' first rows.
    sim_hal::PayloadTruth pt;
    w.CalcPayloadTruth(&pt);
    S->payload_final = PoseOf(pt.p_W0, YprOfQuat(pt.quat_W0));
    if (S->links.payload_log) {
      PayloadLogRow row;
      row.pose = S->payload_final;
      (void)S->links.payload_log->Push(row);
    }
  }
  for (;;) {
    if (S->config.lockstep) {
      WaitForCommands(S, &w);
    } else {
      (void)timer.WaitNext();
      S->hist[kStepWake].Record(timer.last_wake_latency_ns());
      S->overruns = timer.overruns();
    }
    const std::int64_t t_ns = w.time_ns();
    if (S->config.hal_fault_drill_at >= 0.0 && !S->hal_fault_drilled &&
        static_cast<double>(t_ns) * 1e-9 >= S->config.hal_fault_drill_at) {
      S->hal_fault_drilled = true;
      w.SetLifecycle(0, hal::Lifecycle::kFault);  // drill: robot 0's drivers latch a fault
    }
    PeriodVerdict v;
    Coordinate(S, t_ns, &v);
    // End of the run: the duration, or the end of the stop sequence.
    const bool last = (t_ns + S->config.period_ns >= S->config.end_ns && !v.stop_requested) || v.stop_at_ns >= 0 ||
                      S->sim_fault.load(std::memory_order_relaxed);
    const std::int64_t c0 = base::ThreadCpuNowNs();
    const sim_hal::SimStatus st = w.StepControlPeriod();
    S->hist[kStepPhysics].Record(base::ThreadCpuNowNs() - c0);
    if (st != sim_hal::SimStatus::kOk && S->sim_status == sim_hal::SimStatus::kOk) {
      S->sim_status = st;
      S->sim_fault.store(true, std::memory_order_relaxed);
    }
    if (S->links.obstacles != nullptr) S->links.obstacles->EndPeriod(static_cast<double>(w.time_ns()) * 1e-9);
    for (int i = 0; i < S->config.robots; ++i) {
      base::TripleBuffer<sim_hal::RobotTruth>& out = *S->links.truth_out[static_cast<std::size_t>(i)];
      w.CalcRobotTruth(i, &out.WriteSlot());
      out.Publish();
    }
    if (S->config.payload) {
      sim_hal::PayloadTruth pt;
      w.CalcPayloadTruth(&pt);
      S->payload_final = PoseOf(pt.p_W0, YprOfQuat(pt.quat_W0));
      S->payload_x.store(S->payload_final[0], std::memory_order_relaxed);
      if (S->links.remote_coordinator != nullptr) {
        S->links.remote_coordinator->payload_x.store(S->payload_final[0], std::memory_order_relaxed);
      }
      if (S->links.payload_log) {
        PayloadLogRow row;
        row.cycle = S->cycle + 1;
        row.t = static_cast<double>(w.time_ns()) * 1e-9;
        row.pose = S->payload_final;
        (void)S->links.payload_log->Push(row);
      }
    }
    S->hash = FoldHash(S->hash, w.StateHash());
    ++S->cycle;
    ++S->steps;
    if (last) S->links.stop->store(true, std::memory_order_release);
    // Lockstep back-pressure on the CSV writer: never drop a row of a deterministic run (once a
    // robot's process is gone, on the first robot still running: the merge goes on without
    // the lost one's rows).
    const RobotLogRing* ring = S->config.lockstep && S->links.backpressure ? BackpressureRing(S) : nullptr;
    if (ring != nullptr) {
      while (ring->size() > kLogRingCapacity / 2 && !last) {
        const timespec ts{0, 200'000};
        nanosleep(&ts, nullptr);
      }
    }
    if (S->config.lockstep) S->links.tick->Signal();
    if (last) break;
  }
  ReleaseCoordinator(S);
}

// --hal can --clock sim: the lockstep of real CAN I/O. Each period every wbc-i moves its
// robot's LockstepCanClock to the period's run time (CanLockstepPorts::t_ns), reads the state
// of its last tick, computes and writes (one CAN tick: frames out through the kernel, replies
// waited for in real time while simulated time stands still) and counts itself sent. Once all
// have sent, this thread runs the supervisor and the modelled MPC schedule, publishes the next
// period's run time and releases the WBC threads. There is no physics: the peer (motor
// drivers or the emulator) is whatever answers on the buses. Each robot's clock is its own
// (in its own process with the team in several): the stepper owns only the period.
static void WaitForSent(StepperLoop* S) noexcept {
  CanLockstepPorts& can = *S->links.can;
  const TeamBus* bus = S->links.remote_coordinator;
  const std::int64_t until = base::MonotonicNowNs() + static_cast<std::int64_t>(S->config.lockstep_timeout_s * 1e9);
  for (;;) {
    // A robot whose process is gone is counted here, once per period (as WaitForCommands).
    if (bus != nullptr) {
      const std::uint32_t tick = S->links.tick->generation();
      for (int i = 0; i < S->config.robots; ++i) {
        if (bus->robot_lost[static_cast<std::size_t>(i)].load(std::memory_order_acquire)) can.Sent(i, tick);
      }
    }
    const timespec dl = LockstepDeadline(bus != nullptr ? 0.02 : S->config.lockstep_timeout_s);
    if (can.sent.Wait(&dl) == base::RtStatus::kOk) return;
    ACLM_DEMAND(base::MonotonicNowNs() < until, "lockstep wait timed out: the CAN stepper waited too long for a robot");
  }
}

void RunCanLockstepStepper(StepperLoop* S) noexcept {
  std::int64_t t_ns = 0;  // run time of the ticks the robots have just sent
  for (;;) {
    WaitForSent(S);
    PeriodVerdict v;
    Coordinate(S, t_ns, &v);
    const bool last = (t_ns + S->config.period_ns >= S->config.end_ns && !v.stop_requested) || v.stop_at_ns >= 0;
    t_ns += S->config.period_ns;
    S->links.can->t_ns.store(t_ns, std::memory_order_release);
    ++S->steps;
    if (last) S->links.stop->store(true, std::memory_order_release);
    S->links.can->sent.Reset(static_cast<std::uint32_t>(S->config.robots));
    S->links.tick->Signal();
    if (last) break;
  }
  ReleaseCoordinator(S);
}

}  // namespace aclm::firmware
