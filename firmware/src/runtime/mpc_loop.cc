// The MPC loop of the runtime (runtime/mpc_loop.h, docs/runtime.md).
#include "aclm/firmware/runtime/mpc_loop.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <limits>

#include "aclm/base/check.h"
#include "aclm/base/periodic_timer.h"
#include "aclm/firmware/runtime/lockstep.h"

namespace aclm::firmware {

void MpcObserve(MpcLoop* L) noexcept {
  PlanObservation& obs = L->obs;
  obs.robots = L->config.robots;
  std::int64_t stamp = 0;
  for (int i = 0; i < L->config.robots; ++i) {
    base::TripleBuffer<ObservedRobot>& in = *L->links.observed_in[static_cast<std::size_t>(i)];
    (void)in.Update();
    obs.robot[static_cast<std::size_t>(i)] = in.Read();
    stamp = std::max(stamp, obs.robot[static_cast<std::size_t>(i)].stamp_ns);
  }
  obs.stamp_ns = stamp;
  obs.t = static_cast<double>(stamp) * 1e-9;
  if (L->config.observe_nan_drill_at >= 0.0 && obs.t >= L->config.observe_nan_drill_at && obs.t < L->config.observe_nan_drill_at + 0.1) {
    obs.robot[0].p_WHand[0] = std::numeric_limits<double>::quiet_NaN();  // drill: 0.1 s of NaN hand
  }
}

namespace {
// One black-box record of the solve just finished (or skipped).
void RecordSolve(MpcLoop* L, std::int64_t solve_ns, MpcOutcome outcome) noexcept {
  // Fault counters (published with the telemetry when they change, and after the first solve).
  FaultTelemetry& fc = L->fault_counters;
  const std::int64_t t = L->obs.stamp_ns;
  const std::int64_t overruns_before = fc.number[kMpcFaultOverrun];
  fc.kinds = kMpcFaultKinds;
  fc.t_ns = t;
  char cause[kFaultCauseChars];
  if (outcome == kMpcSolveFailed) {
    std::snprintf(cause, sizeof(cause), "solve_failed: the plan source failed (status %d)", L->info.status);
    CountFault(kMpcFaultSolveFailed, t, L->info.status, cause, &fc);
  } else if (outcome == kMpcRejectedPlan) {
    CountFault(kMpcFaultRejectedPlan, t, -1, "rejected_plan: a number of the plan was not finite", &fc);
  } else if (outcome == kMpcRejectedObservation) {
    CountFault(kMpcFaultRejectedObservation, t, -1, "rejected_observation: the team's observation was not finite", &fc);
  }
  if (L->overruns != overruns_before) {
    fc.number[kMpcFaultOverrun] = L->overruns;  // counted by the periodic runner
    fc.last_t_ns[kMpcFaultOverrun] = t;
  }
  if (L->links.telemetry && (outcome != kMpcPublishable || L->overruns != overruns_before || L->solves == 1)) {
    L->links.telemetry->faults[kMpcLoopId].Write(fc);
  }
  if (!L->links.black_box) return;
  MpcRecord r;
  r.t_ns = L->obs.stamp_ns;
  r.solve = L->solves;
  r.solve_ns = solve_ns;
  const bool solved = outcome != kMpcRejectedObservation;
  r.payload_ns = solved ? L->info.payload_ns : 0;
  r.robots_ns = solved ? L->info.robots_ns : 0;
  r.consensus_ns = solved ? L->info.consensus_ns : 0;
  r.residual = solved ? L->info.residual : std::numeric_limits<double>::quiet_NaN();
  r.admm_iterations = solved ? L->info.admm_iterations : 0;
  r.sqp_iterations = solved ? L->info.sqp_iterations : 0;
  r.status = solved ? L->info.status : 0;
  r.outcome = outcome;
  L->links.black_box->Push(r);
}
}  // namespace

namespace {
// Payload identification, before a solve: the estimate of the samples so far (lockstep: after
// the last one is processed) becomes the source's payload model once its mass is identified.
void TakePayloadModel(MpcLoop* L) noexcept {
  PayloadIdLoop* id = L->links.payload_id;
  if (id == nullptr) return;
  if (L->id_pending) {
    const timespec dl = LockstepDeadline(L->config.lockstep_timeout_s);
    ACLM_DEMAND(id->done.Wait(&dl) == base::RtStatus::kOk,
                "lockstep wait timed out: the mpc thread waited too long for the payload-id thread");
    L->id_pending = false;
  }
  if (!id->estimate_out.Update()) return;
  const control::estimation::PayloadIdEstimate& e = id->estimate_out.Read();
  if (e.mass_identified && L->source->SetPayloadModel(e.bounded.mass, e.bounded.inertia_B)) {
    ++L->id_applied;
    L->id_mass = e.bounded.mass;
  }
}

// After a solve: its payload pose and the hands' wrenches go to the payload-id thread.
void HandPayloadSample(MpcLoop* L) noexcept {
  PayloadIdLoop* id = L->links.payload_id;
  if (id == nullptr) return;
  PayloadIdSampleMsg& s = L->id_sample;
  s.t = L->obs.t;
  s.robots = L->config.robots;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  s.valid = L->source->PayloadPose(&p, &R);
  for (int a = 0; a < 3; ++a) {
    s.p_W0[static_cast<std::size_t>(a)] = p(a);
    for (int b = 0; b < 3; ++b) s.R_W0[static_cast<std::size_t>(3 * a + b)] = R(a, b);
  }
  for (int i = 0; i < L->config.robots; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    const ObservedRobot& r = L->obs.robot[ii];
    s.valid = s.valid && r.wrench_valid;
    s.p_WHand[ii] = r.p_WHand;
    s.wrench_on_robot_W[ii] = r.hand_wrench;
  }
  if (id->config.lockstep) id->done.Reset(1);
  if (id->samples.Push(s) != base::RtStatus::kOk) return;  // full (wall clock): this sample is lost
  L->id_pending = id->config.lockstep;
  id->wake.Signal();
}
}  // namespace

void MpcSolveOnce(MpcLoop* L) noexcept {
  // Validated LCM goals (the command thread is the producer, this thread the one consumer).
  GoalCommand g;
  while (L->links.telemetry->goals.Pop(&g) == base::RtStatus::kOk) {
    const std::array<double, 3> p{g.position[0], g.position[1], g.position[2]};
    if (L->source->SetGoal(p, g.yaw, g.max_speed, L->obs.t)) {
      L->goal = p;
      L->goal_yaw = g.yaw;
      ++L->goals_accepted;
    }
  }
  // A non-finite observation never reaches the plan source (it would poison its filters for
  // every later solve); the solve is skipped and counted, the last good plan keeps aging.
  L->publishable = false;
  if (!ObservationFinite(L->obs)) {
    ++L->solves;
    ++L->failures;
    ++L->rejected_observations;
    RecordSolve(L, 0, kMpcRejectedObservation);
    return;
  }
  const std::int64_t rejected_before = L->rejected_plans;
  TakePayloadModel(L);
  const std::int64_t c0 = base::ThreadCpuNowNs();
  PlanSourceStatus st = L->source->Compute(L->obs, L->plan.get(), &L->payload, &L->info);
  const std::int64_t c1 = base::ThreadCpuNowNs();
  HandPayloadSample(L);
  // Robots whose slices stay in their own processes: their receipts said finite (Compute).
  const std::uint32_t own = st == PlanSourceStatus::kOk ? L->info.own_slices : 0u;
  bool drilled_nan = false;
  if (L->config.plan_nan_drill_at >= 0.0 && L->obs.t >= L->config.plan_nan_drill_at && L->plan->nodes > 1) {
    // drill: a NaN mid-plan (in robot 0's slice; held by robot 0's process: as if its receipt
    // had said so)
    if ((own & 1u) != 0) {
      drilled_nan = true;
    } else {
      L->plan->robot[0].x[1](0) = std::numeric_limits<double>::quiet_NaN();
    }
  }
  // Published only when the solve succeeded and every number is finite: a plan whose stamp
  // was written before a NaN was found must not reset the stale-plan clock.
  L->publishable = st == PlanSourceStatus::kOk && PlanFinite(*L->plan, L->payload, own) && !drilled_nan;
  if (st == PlanSourceStatus::kOk && !L->publishable) {
    st = PlanSourceStatus::kFailed;
    ++L->rejected_plans;
  }
  L->solve_stamp_ns = L->obs.stamp_ns;
  L->couplings_missed += L->info.couplings_missed;
  L->iterates_missed += L->info.iterates_missed;
  L->link_delay_max_ns = std::max(L->link_delay_max_ns, L->info.link_delay_ns);
  L->link_silent_ns.store(static_cast<std::int64_t>(L->info.link_silent_s * 1e9), std::memory_order_relaxed);
  L->link_silent_robot.store(L->info.link_silent_robot, std::memory_order_release);
  L->link_miss_permille.store(static_cast<int>(std::lround(L->info.link_miss_share * 1000.0)), std::memory_order_relaxed);
  L->link_degraded_robot.store(L->info.link_degraded_robot, std::memory_order_release);
  L->hist[kMpcSolve].Record(c1 - c0);
  if (L->info.payload_ns > 0) L->hist[kMpcPayload].Record(L->info.payload_ns);
  if (L->info.robots_ns > 0) L->hist[kMpcRobots].Record(L->info.robots_ns);
  if (L->info.consensus_ns > 0) L->hist[kMpcConsensus].Record(L->info.consensus_ns);
  const bool rejected_plan = rejected_before != L->rejected_plans;
  if (st == PlanSourceStatus::kOk && std::isfinite(std::min(L->info.cbf_min_robot, L->info.cbf_min_payload))) {
    const bool robot = L->info.cbf_min_robot < kCbfActiveArgument;
    const bool payload = L->info.cbf_min_payload < kCbfActiveArgument;
    ++L->cbf_solves;
    L->cbf_active += robot || payload ? 1 : 0;
    L->cbf_active_robot += robot ? 1 : 0;
    L->cbf_active_payload += payload ? 1 : 0;
    L->cbf_min_robot = std::min(L->cbf_min_robot, L->info.cbf_min_robot);
    L->cbf_min_payload = std::min(L->cbf_min_payload, L->info.cbf_min_payload);
    if (L->cbf_series_rows < L->cbf_series.size()) {
      auto& row = L->cbf_series[L->cbf_series_rows++];
      row[0] = static_cast<double>(L->obs.stamp_ns) * 1e-9;
      row[1] = L->info.cbf_min_payload;
      for (int i = 0; i < L->config.robots; ++i) {
        row[static_cast<std::size_t>(2 + i)] = L->info.cbf_min_each_robot[static_cast<std::size_t>(i)];
      }
    }
  }
  ++L->solves;
  if (st != PlanSourceStatus::kOk) ++L->failures;
  RecordSolve(L, c1 - c0, L->publishable ? kMpcPublishable : rejected_plan ? kMpcRejectedPlan : kMpcSolveFailed);
  LoopTelemetry& lt = L->links.telemetry->loop[kMpcLoopId].WriteSlot();
  lt.t_ns = L->obs.stamp_ns;
  lt.iterations = L->solves;
  lt.overruns = L->overruns;
  lt.period_us = static_cast<double>(L->config.period_ns) * 1e-3;
  lt.wake_latency_us_max = static_cast<double>(L->hist[kMpcWake].max_ns()) * 1e-3;
  lt.compute_us_last = static_cast<double>(c1 - c0) * 1e-3;
  lt.compute_us_max = static_cast<double>(L->hist[kMpcSolve].max_ns()) * 1e-3;
  L->links.telemetry->loop[kMpcLoopId].Publish();
}

void MpcPublishPlan(MpcLoop* L) noexcept {
  const control::Plan& p = *L->plan;
  if (p.nodes <= 0 || !L->publishable) return;
  const std::int64_t index = L->plans_published.load(std::memory_order_relaxed) + 1;
  for (int i = 0; i < L->config.robots; ++i) {
    base::TripleBuffer<RobotPlanMsg>& out = *L->links.plan_out[static_cast<std::size_t>(i)];
    RobotPlanMsg& m = out.WriteSlot();
    m.stamp_ns = p.stamp_ns;
    m.solve_index = index;
    m.t0 = p.t0;
    m.nodes = p.nodes;
    m.t = p.t;
    m.payload = L->payload;
    // A robot whose slice is its own is told which one; the others get theirs (54 kB).
    m.own_slice = ((L->info.own_slices >> i) & 1u) != 0;
    m.slice_solve = L->info.slice_solve;
    m.slice_iteration = L->info.slice_iteration;
    if (!m.own_slice) m.robot = p.robot[static_cast<std::size_t>(i)];
    m.payload_share = std::isfinite(L->id_mass) ? L->id_mass * 9.81 / L->config.robots
                                                : std::numeric_limits<double>::quiet_NaN();
    out.Publish();
  }
  PlanTelemetry& pt = L->links.telemetry->plan.WriteSlot();
  pt.t_ns = L->links.now_ns->load(std::memory_order_relaxed);
  pt.plan_t0_ns = static_cast<std::int64_t>(std::llround(p.t0 * 1e9));
  pt.state_ns = p.stamp_ns;
  pt.solve_index = static_cast<std::int32_t>(index);
  pt.robots = static_cast<std::int8_t>(L->config.robots);
  pt.admm_iterations = static_cast<std::int8_t>(L->info.admm_iterations);
  pt.sqp_iterations = static_cast<std::int8_t>(L->info.sqp_iterations);
  pt.status = static_cast<std::int8_t>(L->info.status);
  pt.residual = L->info.residual;
  const LatencyStats s = L->hist[kMpcSolve].Stats();
  pt.solve_ms = s.max_us * 1e-3;
  pt.critical_path_ms = static_cast<double>(L->info.payload_ns + L->info.robots_ns) * 1e-6;
  if (L->payload.nodes > 0) {
    const std::array<double, 6>& q = L->payload.pose[0];
    pt.payload_position = {q[0], q[1], q[2]};
    pt.payload_rpy = {q[5], q[4], q[3]};
  }
  pt.goal_position = L->goal;
  pt.goal_yaw = L->goal_yaw;
  L->links.telemetry->plan.Publish();
  L->plan_stamp_ns.store(p.stamp_ns, std::memory_order_release);
  L->plans_published.store(index, std::memory_order_release);
  int not_yet = TelemetrySlots::kGoalsNotYet;  // the first plan: goals are acted on from now
  (void)L->links.telemetry->goal_state.compare_exchange_strong(not_yet, TelemetrySlots::kGoalsReady, std::memory_order_acq_rel);
}

void RunMpcLockstep(MpcLoop* L, std::uint32_t gen0, const std::atomic<bool>& stop) noexcept {
  std::uint32_t seen = gen0;
  for (;;) {
    const timespec dl = LockstepDeadline(2.0 * L->config.lockstep_timeout_s);  // waits on the stepper: 2×
    ACLM_DEMAND(L->start.WaitForChange(seen, &dl) == base::RtStatus::kOk,
                "lockstep wait timed out: the mpc thread waited too long for the stepper");
    seen = L->start.generation();
    if (stop.load(std::memory_order_acquire)) break;
    MpcObserve(L);
    L->observed.Arrive();
    MpcSolveOnce(L);
    if (L->config.stall_after_s >= 0.0 && L->obs.t >= L->config.stall_after_s) {
      for (;;) pause();  // drill: the solve never returns (ends with the process)
    }
    L->done.Arrive();
  }
}

void RunMpcPeriodic(MpcLoop* L, const std::atomic<bool>& stop) noexcept {
  base::PeriodicTimer timer(L->config.period_ns);
  timer.Start();
  std::int64_t prev_overruns = 0;
  int consecutive = 0;
  while (!stop.load(std::memory_order_acquire)) {
    (void)timer.WaitNext();
    if (stop.load(std::memory_order_acquire)) break;
    L->hist[kMpcWake].Record(timer.last_wake_latency_ns());
    const std::int64_t ov = timer.overruns();
    consecutive = ov > prev_overruns ? consecutive + 1 : 0;
    prev_overruns = ov;
    L->overruns = ov;
    L->consecutive_overruns.store(consecutive, std::memory_order_relaxed);
    MpcObserve(L);
    const bool stopped = L->config.stop_ns >= 0 && L->obs.stamp_ns >= L->config.stop_ns;
    if (stopped) continue;
    MpcSolveOnce(L);
    MpcPublishPlan(L);
  }
}

// MPC in simulated time: observe at t, release at t + latency (the stepper's thread).
void LockstepMpcTick(MpcLoop* L, std::int64_t t_ns, LockstepMpcState* s) noexcept {
  if (t_ns >= s->next_mpc_ns) {
    s->next_mpc_ns += L->config.period_ns;
    const bool stopped = L->config.stop_ns >= 0 && t_ns >= L->config.stop_ns;
    if (!s->pending && !stopped) {
      L->observed.Reset(1);
      L->done.Reset(1);
      L->start.Signal();
      const timespec dl = LockstepDeadline(L->config.lockstep_timeout_s);
      ACLM_DEMAND(L->observed.Wait(&dl) == base::RtStatus::kOk,
                  "lockstep wait timed out: the stepper waited too long for the mpc thread's observation");
      s->pending = true;
      s->solved = false;
      s->release_ns = t_ns + L->config.latency_ns;
    }
  }
  if (s->pending && t_ns + L->config.control_period_ns >= s->release_ns) {
    if (!s->solved) {
      const timespec dl = LockstepDeadline(L->config.lockstep_timeout_s);
      ACLM_DEMAND(L->done.Wait(&dl) == base::RtStatus::kOk,
                  "lockstep wait timed out: the stepper waited too long for the MPC solve");
      s->solved = true;
      s->release_ns += L->info.link_delay_ns;  // the exchanges' network time (0: in place)
    }
    if (t_ns + L->config.control_period_ns >= s->release_ns) {
      MpcPublishPlan(L);
      s->pending = false;
    }
  }
}

}  // namespace aclm::firmware
