// The robot loop of the runtime (runtime/robot_loop.h, docs/runtime.md).
#include "aclm/firmware/runtime/robot_loop.h"

#include "aclm/firmware/runtime/port_mirror.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "aclm/base/periodic_timer.h"
#include "aclm/firmware/runtime/ground_truth.h"
#include "aclm/firmware/runtime/pose.h"

namespace aclm::firmware {

namespace est = control::estimation;

void ComputeNominal(RobotLoop* L) {
  if (L->wbc->UpdateModel(L->state, L->base) != control::ModelStatus::kOk) return;
  const control::RobotKinematics& k = L->wbc->kinematics();
  control::RobotNominal& n = L->nominal;
  n.p_com = k.p_com;
  n.yaw = control::RotationToYawPitchRoll(k.R_trunk)(0);
  for (int f = 0; f < hal::kFeet; ++f) n.p_foot[static_cast<std::size_t>(f)] = k.p_foot[static_cast<std::size_t>(f)];
  n.p_hand = k.p_hand;
  n.R_hand = k.R_hand;
  n.q_gripper = L->state.joints[hal::kGripperJoint].q;
}

void StandReference(const RobotLoop& L, double mass, const Eigen::Vector3d& com, control::WbcReference* r) {
  const control::RobotNominal& n = L.nominal;
  *r = control::WbcReference{};
  r->r = com;
  r->ypr = Eigen::Vector3d(n.yaw, 0.0, 0.0);
  const double fz = (mass * 9.81 + L.payload_share) / hal::kFeet;
  for (int f = 0; f < hal::kFeet; ++f) {
    const auto k = static_cast<std::size_t>(f);
    r->stance[k] = true;
    r->p_foot[k] = n.p_foot[k];
    r->v_foot[k].setZero();
    r->a_foot[k].setZero();
    r->f_foot[k] = Eigen::Vector3d(0.0, 0.0, fz);
  }
  r->hand_pose_task = true;
  r->p_hand = n.p_hand;
  r->R_hand = n.R_hand;
  r->f_hand = Eigen::Vector3d(0.0, 0.0, -L.payload_share);
  r->tau_hand.setZero();
  r->q_gripper = n.q_gripper;
}

namespace {

bool AllFinite(const hal::RobotState& s) {
  for (const hal::JointState& j : s.joints) {
    if (!std::isfinite(j.q) || !std::isfinite(j.dq) || !std::isfinite(j.tau_est)) return false;
  }
  for (double v : s.imu.quat_wxyz) if (!std::isfinite(v)) return false;
  for (double v : s.imu.gyro) if (!std::isfinite(v)) return false;
  for (double v : s.imu.accel) if (!std::isfinite(v)) return false;
  return true;
}
bool BaseFinite(const control::BaseState& b) {
  return b.p_WB.allFinite() && b.v_WB.allFinite() && b.w_B.allFinite() &&
         std::isfinite(b.quat_WB[0]) && std::isfinite(b.quat_WB[1]) &&
         std::isfinite(b.quat_WB[2]) && std::isfinite(b.quat_WB[3]);
}

// The ground a foot at p (sphere centre, world) stands on: the plane of the nearest foothold
// region within kNear of it whose height best matches the foot's (at a step's edge both the
// upper and the lower region are near), else the height map's cell. No allocation.
GroundSupport GroundUnder(const planning::Terrain& t, const Eigen::Vector3d& p, double foot_radius) {
  constexpr double kNear = 0.08;  // m: the regions are eroded 0.04 m off every edge
  GroundSupport g;
  int best = -1;
  double best_dz = std::numeric_limits<double>::infinity();
  const planning::Vec2 q(p.x(), p.y());
  for (int r = 0; r < t.region_count(); ++r) {
    const planning::ConvexRegion& reg = t.region(r);
    if (reg.Distance(q) > kNear) continue;
    const double dz = std::abs(reg.HeightAt(p.x(), p.y()) - (p.z() - foot_radius));
    if (dz < best_dz) {
      best_dz = dz;
      best = r;
    }
  }
  if (best >= 0) {
    const planning::ConvexRegion& reg = t.region(best);
    g.z = reg.HeightAt(p.x(), p.y());
    g.n = reg.normal;
  } else {
    g.z = t.Height(p.x(), p.y());
    g.n = t.Normal(p.x(), p.y());
  }
  if (!std::isfinite(g.z) || !g.n.allFinite()) g = GroundSupport{};
  return g;
}

// The WBC reference for the mode (mode entry fixes what the mode holds).
void RobotReference(RobotLoop* L, Mode m, std::int64_t now_ns) noexcept {
  const double t = static_cast<double>(now_ns) * 1e-9;
  const double mass = L->config.sample.mass;
  if (m != L->last_mode) {
    // Mode entry: fix what the new mode holds.
    if (m == Mode::kStandUp) {
      L->standup_from = L->wbc->kinematics().p_com;
      if (!L->standup_from.allFinite()) L->standup_from = L->nominal.p_com;
    } else if (m == Mode::kReady) {
      if (L->last_mode == Mode::kCarry) {
        // Hold the last carry reference at rest; a foot in swing finishes its step down.
        L->hold = L->ref;
        L->hold.dr.setZero();
        L->hold.ddr.setZero();
        L->hold.w.setZero();
        L->hold.dw.setZero();
        L->hold.v_hand.setZero();
        L->hold.a_hand.setZero();
        L->hold.w_hand.setZero();
        for (int f = 0; f < hal::kFeet; ++f) {
          const auto k = static_cast<std::size_t>(f);
          L->hold.v_foot[k].setZero();
          L->hold.a_foot[k].setZero();
          L->hold_stance[k] = L->ref.stance[k];
          // A swing foot comes down onto the ground under it (not the start pose's floor).
          if (!L->hold_stance[k]) L->hold.p_foot[k].z() = L->ground[k].z + L->estimator->params().foot_radius;
        }
      } else {
        StandReference(*L, mass, L->nominal.p_com, &L->hold);
        L->hold_stance = {true, true, true, true};
      }
    }
    if (m == Mode::kCarry && !std::isfinite(L->arm_posture[0])) {
      for (int j = 0; j < hal::kArmJoints; ++j) {
        L->arm_posture[static_cast<std::size_t>(j)] = L->state.joints[static_cast<std::size_t>(hal::kLegJoints + j)].q;
      }
    }
    L->last_mode = m;
    L->mode_since_ns = now_ns;
  }
  const double since = static_cast<double>(now_ns - L->mode_since_ns) * 1e-9;
  switch (m) {
    case Mode::kStandUp: {
      constexpr double kStandUpS = 0.5;
      const double s = std::min(1.0, since / kStandUpS);
      const double w = s * s * (3.0 - 2.0 * s);
      const Eigen::Vector3d com = (1.0 - w) * L->standup_from + w * L->nominal.p_com;
      StandReference(*L, mass, com, &L->ref);
      break;
    }
    case Mode::kReady: {
      // Feet still in swing touch down where they are (their height reached the ground).
      const control::RobotKinematics& k = L->wbc->kinematics();
      int n_stance = 0;
      for (int f = 0; f < hal::kFeet; ++f) {
        const auto fi = static_cast<std::size_t>(f);
        if (!L->hold_stance[fi] &&
            k.p_foot[fi].z() <= L->ground[fi].z + L->estimator->params().foot_radius + 0.01) {
          L->hold_stance[fi] = true;
          L->hold.p_foot[fi] = k.p_foot[fi];
        }
        n_stance += L->hold_stance[fi] ? 1 : 0;
      }
      L->ref = L->hold;
      const double fz = n_stance > 0 ? (mass * 9.81 + L->payload_share) / n_stance : 0.0;
      for (int f = 0; f < hal::kFeet; ++f) {
        const auto fi = static_cast<std::size_t>(f);
        L->ref.stance[fi] = L->hold_stance[fi];
        L->ref.f_foot[fi] = L->hold_stance[fi] ? Eigen::Vector3d(0.0, 0.0, fz) : Eigen::Vector3d::Zero();
      }
      break;
    }
    case Mode::kCarry:
      if (!L->have_plan ||
          control::SampleRobotPlan(*L->plan, L->config.index, t, L->config.sample, &L->ref) == control::PlanStatus::kInvalid) {
        L->ref = L->hold;
      }
      break;
    default:
      break;
  }
}

// One black-box record of this cycle (the command as sent: damping where a NaN was found).
void RecordBlackBox(const RobotLoop& L, Mode m, control::WbcStatus ws, est::EstimatorStatus es, hal::HalStatus hs,
                    hal::HalStatus ws_hal, std::uint32_t faults) noexcept {
  WbcRecord r;
  r.t_ns = L.state.stamp_ns;
  r.cycle = L.iterations;
  r.plan_stamp_ns = L.have_plan ? L.plan->stamp_ns : -1;
  r.mode = static_cast<std::int32_t>(m);
  r.faults = faults;
  r.wbc_status = static_cast<std::int16_t>(ws);
  r.est_status = static_cast<std::int16_t>(es);
  r.hal_read = static_cast<std::int16_t>(hs);
  r.hal_write = static_cast<std::int16_t>(ws_hal);
  const double rpy[3] = {L.estimate.ypr(2), L.estimate.ypr(1), L.estimate.ypr(0)};
  FillWbcRecord(L.state, L.estimate.p_WB.data(), L.estimate.v_WB.data(), rpy, L.cmd, &r);
  L.links.black_box->Push(r);
}

}  // namespace

void RunRobotCycle(RobotLoop* L) noexcept {
  const std::int64_t c0 = base::ThreadCpuNowNs();
  if (L->io->hal_reset.exchange(false, std::memory_order_acq_rel)) {
    // The operator's reset of a HAL fault: clear it and hand the motors back (CAN: exit frames,
    // then the enter-motor-mode handshake — a few periods; the robot is in fault, damping).
    ++L->summary.hal_resets;
    const hal::HalStatus r = L->hal->ResetFault();
    if (r != hal::HalStatus::kOk || L->hal->Activate() != hal::HalStatus::kOk) ++L->summary.hal_errors;
  }
  const hal::HalStatus hs = L->hal->Read(&L->state);
  if (hs != hal::HalStatus::kOk && hs != hal::HalStatus::kStale) ++L->summary.hal_errors;
  // CAN: a reading older than the common start (a robot's last handshake tick) counts as 0.
  const std::int64_t shift = L->links.time_shift_ns != nullptr ? L->links.time_shift_ns->load(std::memory_order_relaxed) : 0;
  L->state.stamp_ns = std::max<std::int64_t>(0, L->state.stamp_ns - L->config.origin_ns - shift);
  const std::int64_t now_ns = L->state.stamp_ns;
  const std::int64_t c1 = base::ThreadCpuNowNs();

  // Plan: a fresh one replaces this robot's slice.
  // In a team of several processes this robot's slice is its own (RobotPlanMsg::own_slice):
  // taken from its store, and a plan whose slice is not there is not taken (counted).
  if (L->io->plan_in.Update()) {
    const RobotPlanMsg& m = L->io->plan_in.Read();
    control::Plan& p = *L->plan;
    const bool slice = !m.own_slice || (L->links.own_slices != nullptr && L->slice_in != nullptr &&
                                        L->links.own_slices->Take(m.slice_solve, m.slice_iteration, L->slice_in.get()));
    if (slice) {
      p.stamp_ns = m.stamp_ns;
      p.t0 = m.t0;
      p.nodes = m.nodes;
      p.t = m.t;
      p.robots = L->config.robots;
      p.robot[static_cast<std::size_t>(L->config.index)] = m.own_slice ? *L->slice_in : m.robot;
      L->payload_plan = m.payload;
      if (std::isfinite(m.payload_share)) L->payload_share = m.payload_share;
      L->have_plan = true;
    } else {
      ++L->summary.slices_missing;
    }
  }
  if (L->config.sim) {
    (void)L->io->truth_in.Update();
    L->truth = L->io->truth_in.Read();
  }

  // Estimate (or the simulator's state with --ground-truth).
  est::GaitHint hint;
  Mode m = static_cast<Mode>(L->io->mode.load(std::memory_order_acquire));
  // Its own hold: carrying on a plan that no longer comes. The supervisor's stale-plan rule
  // holds the whole team first; this is for when no supervisor is left to say so.
  if (m != Mode::kCarry) {
    L->own_hold = false;  // the supervisor's mode has replaced it
  } else if (!L->own_hold && L->config.own_hold_after_ns > 0 && L->have_plan &&
             now_ns - L->plan->stamp_ns > L->config.own_hold_after_ns) {
    L->own_hold = true;
    ++L->summary.own_holds;
    L->own_hold_age_ns.store(now_ns - L->plan->stamp_ns, std::memory_order_relaxed);
    L->own_hold_at_ns.store(now_ns, std::memory_order_release);
  }
  if (L->own_hold) m = Mode::kReady;
  if (const std::uint8_t f = L->forced_mode.load(std::memory_order_acquire); f != RobotLoop::kNoForcedMode) {
    m = static_cast<Mode>(f);
  }
  if (m == Mode::kCarry && L->have_plan) {
    hint.valid = true;
    hint.planned_contact = L->ref.stance;
  }
  // The ground under each foot (at last cycle's foot positions): the estimator's stance-foot
  // height rows use it instead of a flat floor — on a slope or a step a flat floor makes the
  // estimate sink by the terrain's height and the WBC lifts the body until a knee is straight.
  {
    const control::RobotKinematics& k = L->wbc->kinematics();
    for (int f = 0; f < hal::kFeet; ++f) {
      const auto fi = static_cast<std::size_t>(f);
      L->ground[fi] = GroundUnder(*L->config.ground, k.p_foot[fi], L->estimator->params().foot_radius);
      hint.terrain_z[fi] = L->ground[fi].z;
    }
  }
  const est::EstimatorStatus es = L->estimator->Update(L->state, hint, &L->estimate);
  // A repeated reading (wall clock: the WBC ran before the next state) is not a fault.
  if (es != est::EstimatorStatus::kOk && es != est::EstimatorStatus::kStaleInput) ++L->summary.estimator_faults;
  if (L->config.ground_truth) {
    BaseFromTruth(L->truth, &L->base);
  } else {
    est::ToBaseState(L->estimate, &L->base);
  }
  const std::int64_t c2 = base::ThreadCpuNowNs();

  // Command: the state machine's own command, or the WBC's.
  RobotReference(L, m, now_ns);
  if (!L->config.track_hand_torque) L->ref.tau_hand.setZero();
  for (int f = 0; f < hal::kFeet; ++f) L->ref.n_foot[static_cast<std::size_t>(f)] = L->ground[static_cast<std::size_t>(f)].n;
  L->ref.arm_posture = L->arm_posture;
  control::WbcStatus ws = control::WbcStatus::kOk;
  const bool state_finite = AllFinite(L->state) && BaseFinite(L->base);
  // The modes the WBC commands (and in which the robot holds the payload).
  const bool commanded = m == Mode::kStandUp || m == Mode::kReady || m == Mode::kCarry;
  bool wrench_valid = false, wbc_stepped = false;
  Eigen::Matrix<double, 6, 1> wrench = Eigen::Matrix<double, 6, 1>::Zero();
  if (!SafetyCommand(m, L->config.damping_kd, &L->cmd)) {
    if (state_finite) {
      wbc_stepped = true;
      ws = L->wbc->Step(L->state, L->base, L->ref, &L->cmd);
      if (ws != control::WbcStatus::kOk) ++L->summary.wbc_fallbacks;
      if (L->links.problems != nullptr) {
        int mask = 0;
        for (int f = 0; f < hal::kFeet; ++f) mask |= L->ref.stance[static_cast<std::size_t>(f)] ? (1 << f) : 0;
        L->links.problems->Record(static_cast<double>(now_ns) * 1e-9, *L->wbc, ws,
                                  ws != control::WbcStatus::kModelFault && ws != control::WbcStatus::kBuildError, mask);
      }
      // The payload's wrench on the hand from this reading's arm torques, at the state the
      // WBC's model was just evaluated at (held modes only: the robot grasps the payload).
      if (L->config.estimate_hand_wrench) {
        const est::HandWrenchStatus hw =
            L->hand_wrench.Update(L->wbc->kinematics(), L->wbc->qvel(), L->state,
                                  static_cast<double>(L->config.period_ns) * 1e-9, &wrench);
        wrench_valid = commanded && ws == control::WbcStatus::kOk && hw == est::HandWrenchStatus::kOk;
      }
    } else {
      L->cmd = hal::DampingCommand(L->config.damping_kd);
    }
  }
  if (L->config.nan_drill_at >= 0.0 && L->config.index == 0 &&
      static_cast<double>(now_ns) * 1e-9 >= L->config.nan_drill_at) {
    L->cmd.joints[0].tau_ff = std::numeric_limits<double>::quiet_NaN();
  }
  if (!wbc_stepped) L->hand_wrench.Reset();  // its velocity difference would span the gap
  // A NaN anywhere is a fault, never a command.
  const bool cmd_ok = hal::IsSendable(L->cmd);
  if (!cmd_ok) {
    ++L->summary.nan_commands;
    L->cmd = hal::DampingCommand(L->config.damping_kd);
  }
  L->cmd.stamp_ns = now_ns;
  const std::int64_t c3 = base::ThreadCpuNowNs();

  // Safety inputs and the observation, published before Write: in lockstep the stepper
  // reads them after every robot has written.
  RobotSafetyInputs& si = L->io->safety_out.WriteSlot();
  si.hal_active = L->hal->lifecycle() == hal::Lifecycle::kActive;
  si.hal_fault = L->hal->lifecycle() == hal::Lifecycle::kFault;
  // The CAN fault ladder latched damping (the backend is in its fault state); the reason
  // names its rung (CanCounters::fault_detail).
  si.can_damping = L->can_hal != nullptr && L->can_hal->lifecycle() == hal::Lifecycle::kFault;
  si.hal_detail[0] = '\0';
  if (si.can_damping) {
    std::snprintf(si.hal_detail.data(), si.hal_detail.size(), "%s", L->can_hal->counters().fault_detail.data());
  } else if (si.hal_fault) {
    std::snprintf(si.hal_detail.data(), si.hal_detail.size(), "lifecycle fault (last status %s)", hal::ToString(hs));
  }
  const bool est_finite = L->estimate.p_WB.allFinite();
  si.finite = state_finite && cmd_ok && est_finite;
  SetNonfinite(&si, !AllFinite(L->state) ? "state" : !BaseFinite(L->base) ? "base state" : !cmd_ok ? "command"
                    : !est_finite ? "estimate" : nullptr);
  const control::JointLimits& lim = L->wbc->model().limits();
  constexpr double kLimitMargin = 0.1;  // rad past the model's range
  si.limit_joint = FirstJointBeyondLimits(L->state, lim.q_min.data(), lim.q_max.data(), kLimitMargin,
                                          &si.limit_q, &si.limit_bound);
  si.joint_limit_exceeded = si.limit_joint >= 0;
  // The nearest joint limit (log and run statistics; the gripper rests on its closing stop by
  // design and is not a margin).
  double margin = std::numeric_limits<double>::infinity();
  int margin_joint = -1;
  for (int j = 0; j < hal::kJoints; ++j) {
    const auto k = static_cast<std::size_t>(j);
    const double q = L->state.joints[k].q;
    const double mj = std::min(q - lim.q_min[k], lim.q_max[k] - q);
    if (j != hal::kGripperJoint && mj < margin) {
      margin = mj;
      margin_joint = j;
    }
  }
  const Eigen::Vector3d& ypr = L->config.ground_truth ? YprOfQuat(L->truth.quat_WB) : L->estimate.ypr;
  si.roll = ypr(2);
  si.pitch = ypr(1);
  si.stand_up_done = m == Mode::kStandUp && now_ns - L->mode_since_ns >= 500'000'000;
  std::uint32_t faults = (AllFinite(L->state) ? 0u : kBbStateNonFinite) | (BaseFinite(L->base) ? 0u : kBbBaseNonFinite) |
                         (cmd_ok ? 0u : kBbCommandNonFinite) | (est_finite ? 0u : kBbEstimateNonFinite) |
                         (si.hal_fault ? kBbHalFault : 0u) | (si.can_damping ? kBbCanDamping : 0u) |
                         (si.joint_limit_exceeded ? kBbJointLimit : 0u) |
                         (ws != control::WbcStatus::kOk ? kBbWbcFallback : 0u) |
                         (es != est::EstimatorStatus::kOk && es != est::EstimatorStatus::kStaleInput ? kBbEstimatorFault : 0u) |
                         (hs != hal::HalStatus::kOk && hs != hal::HalStatus::kStale ? kBbHalError : 0u);
  // The fault counters' details, taken before the slot is handed to the supervisor.
  WbcFaultDetail fd;
  fd.limit_joint = si.limit_joint;
  fd.limit_q = si.limit_q;
  fd.limit_bound = si.limit_bound;
  std::array<char, kHalDetailChars> hal_detail = si.hal_detail;
  fd.hal_detail = hal_detail.data();
  L->io->safety_out.Publish();

  ObservedRobot& ob = L->io->observed_out.WriteSlot();
  ob.stamp_ns = now_ns;
  const control::RobotKinematics& kin = L->wbc->kinematics();
  for (int a = 0; a < 3; ++a) {
    const auto k = static_cast<std::size_t>(a);
    ob.p_WB[k] = L->base.p_WB(a);
    ob.ypr[k] = L->estimate.ypr(a);
    ob.v_WB[k] = L->base.v_WB(a);
    ob.p_WCom[k] = kin.p_com(a);
    ob.v_WCom[k] = kin.v_com(a);
    ob.p_WHand[k] = kin.p_hand(a);
    for (int b = 0; b < 3; ++b) ob.R_WHand[static_cast<std::size_t>(3 * a + b)] = kin.R_hand(a, b);
    for (int f = 0; f < hal::kFeet; ++f) ob.p_WFoot[static_cast<std::size_t>(f)][k] = kin.p_foot[static_cast<std::size_t>(f)](a);
  }
  for (int a = 0; a < 6; ++a) ob.hand_wrench[static_cast<std::size_t>(a)] = wrench(a);
  ob.wrench_valid = wrench_valid;
  L->io->observed_out.Publish();
  if (L->links.mirror != nullptr) L->links.mirror->Notify();  // the safety inputs and the observation leave now

  const hal::HalStatus ws_hal = L->hal->Write(L->cmd);
  if (ws_hal != hal::HalStatus::kOk && ws_hal != hal::HalStatus::kNotActive) {
    ++L->summary.hal_errors;
    faults |= kBbHalError;
  }
  const std::int64_t c4 = base::ThreadCpuNowNs();
  // The black box and the fault counters (outside the timed stages).
  if (L->links.black_box) RecordBlackBox(*L, m, ws, es, hs, ws_hal, faults);
  if (faults != 0 || L->iterations == 0) {
    fd.wbc_status = static_cast<std::int32_t>(ws);
    fd.est_status = static_cast<std::int32_t>(es);
    fd.hal_status = static_cast<std::int32_t>(hs != hal::HalStatus::kOk && hs != hal::HalStatus::kStale ? hs : ws_hal);
    CountWbcFaults(faults, fd, now_ns, &L->fault_counters);
    L->fault_counters.t_ns = now_ns;
    L->links.telemetry->faults[static_cast<std::size_t>(L->config.index)].Write(L->fault_counters);
  }
  if (L->can_hal != nullptr &&
      (CountCanFaults(L->can_hal->counters(), now_ns, &L->can_fault_totals, &L->can_fault_counters) ||
       L->iterations == 0)) {
    L->links.telemetry->faults[static_cast<std::size_t>(kCanLoopIdBase + L->config.index)].Write(
        L->can_fault_counters);
  }

  L->hist[kStageRead].Record(c1 - c0);
  L->hist[kStageEstimate].Record(c2 - c1);
  L->hist[kStageWbc].Record(c3 - c2);
  L->hist[kStageWrite].Record(c4 - c3);
  L->hist[kStageCycle].Record(c4 - c0);

  // Tracking statistics, telemetry and the log row.
  const control::WbcDiagnostics& d = L->wbc->diagnostics();
  if (commanded) {
    RobotSummary& s = L->summary;
    s.base_err_max = std::max(s.base_err_max, d.base_pos_error);
    L->base_err_sum += d.base_pos_error;
    ++L->base_err_n;
    for (double e : d.foot_error) s.foot_err_max = std::max(s.foot_err_max, e);
    s.hand_err_max = std::max(s.hand_err_max, d.hand_pos_error);
  }
  std::array<double, 6> truth_pose{};
  std::array<double, 3> truth_v{};
  if (L->config.sim) {
    truth_pose = PoseOf(L->truth.p_WB, YprOfQuat(L->truth.quat_WB));
    truth_v = L->truth.v_WB;
    const double ep = std::sqrt((L->estimate.p_WB - Eigen::Vector3d(truth_pose[0], truth_pose[1], truth_pose[2])).squaredNorm());
    const double ea = std::max(std::abs(WrapPi(L->estimate.ypr(2) - truth_pose[3])),
                               std::max(std::abs(WrapPi(L->estimate.ypr(1) - truth_pose[4])),
                                        std::abs(WrapPi(L->estimate.ypr(0) - truth_pose[5]))));
    L->summary.est_pos_err_max = std::max(L->summary.est_pos_err_max, ep);
    L->summary.est_att_err_max = std::max(L->summary.est_att_err_max, ea);
    if (wrench_valid && m == Mode::kCarry) {  // the hand force estimate against the weld's
      const Eigen::Vector3d f_weld(L->truth.f_handle_W[0], L->truth.f_handle_W[1], L->truth.f_handle_W[2]);
      const double ef = (wrench.head<3>() - f_weld).norm();
      L->summary.hand_force_err_max = std::max(L->summary.hand_force_err_max, ef);
      L->hand_force_err_sum += ef;
      ++L->summary.hand_force_samples;
    }
  } else {
    truth_pose.fill(std::nan(""));
    truth_v.fill(std::nan(""));
  }
  RobotTelemetry& rt = L->links.telemetry->robot[static_cast<std::size_t>(L->config.index)].WriteSlot();
  rt.t_ns = now_ns;
  rt.mode = m;
  rt.state = L->state;
  for (int a = 0; a < 3; ++a) {
    const auto k = static_cast<std::size_t>(a);
    rt.base_position[k] = L->estimate.p_WB(a);
    rt.base_rpy[k] = L->estimate.ypr(2 - a);
    rt.base_velocity[k] = L->estimate.v_WB(a);
    rt.base_omega[k] = L->estimate.w_WB(a);
  }
  for (int f = 0; f < hal::kFeet; ++f) {
    rt.contact[static_cast<std::size_t>(f)] = L->estimate.contact.contact[static_cast<std::size_t>(f)] ? 1 : 0;
  }
  L->links.telemetry->robot[static_cast<std::size_t>(L->config.index)].Publish();

  if (L->links.log) {
    RobotLogRow row;
    row.cycle = L->iterations;
    row.t = static_cast<double>(now_ns) * 1e-9;
    row.truth = truth_pose;
    row.truth_v = truth_v;
    const Eigen::Vector3d& e = L->estimate.ypr;
    row.estimate = {L->estimate.p_WB.x(), L->estimate.p_WB.y(), L->estimate.p_WB.z(), e(2), e(1), e(0)};
    row.mode = static_cast<std::int32_t>(m);
    row.wbc_status = static_cast<std::int32_t>(ws);
    row.est_status = static_cast<std::int32_t>(es);
    row.base_err = d.base_pos_error;
    row.base_rot_err = d.base_rot_error;
    row.foot_err = d.foot_error;
    row.hand_err = d.hand_pos_error;
    row.ref_v = {L->ref.dr.x(), L->ref.dr.y(), L->ref.dr.z()};
    row.wrench_plan = {L->ref.f_hand.x(), L->ref.f_hand.y(), L->ref.f_hand.z(),
                       L->ref.tau_hand.x(), L->ref.tau_hand.y(), L->ref.tau_hand.z()};
    row.wrench_act = {L->truth.f_handle_W[0], L->truth.f_handle_W[1], L->truth.f_handle_W[2],
                      L->truth.tau_handle_W[0], L->truth.tau_handle_W[1], L->truth.tau_handle_W[2]};
    row.overruns = L->overruns;
    for (int f = 0; f < hal::kFeet; ++f) {
      const auto fi = static_cast<std::size_t>(f);
      for (int a = 0; a < 3; ++a) row.foot[fi][static_cast<std::size_t>(a)] = kin.p_foot[fi](a);
      row.foot_ref_z[fi] = L->ref.p_foot[fi].z();
      row.stance[fi] = L->ref.stance[fi] ? 1 : 0;
      row.est_weight[fi] = L->estimate.stance_weight[fi];
      row.touch[fi] = L->config.sim ? (L->truth.foot_contact[fi] ? 1 : 0) : -1;
    }
    row.joint_margin = margin_joint >= 0 ? margin : std::nan("");
    row.margin_joint = margin_joint;
    // Planned payload pose at t (linear in the node times).
    const PayloadPlan& pp = L->payload_plan;
    row.payload_plan.fill(std::nan(""));
    if (L->have_plan && pp.nodes > 0) {
      const control::Plan& p = *L->plan;
      int k = 0;
      while (k + 1 < pp.nodes && p.t[static_cast<std::size_t>(k + 1)] <= row.t) ++k;
      row.payload_plan = pp.pose[static_cast<std::size_t>(k)];
      if (k + 1 < pp.nodes) {
        const double t0 = p.t[static_cast<std::size_t>(k)], t1 = p.t[static_cast<std::size_t>(k + 1)];
        const double a = t1 > t0 ? std::clamp((row.t - t0) / (t1 - t0), 0.0, 1.0) : 0.0;
        for (int c = 0; c < 6; ++c) {
          row.payload_plan[static_cast<std::size_t>(c)] =
              (1.0 - a) * pp.pose[static_cast<std::size_t>(k)][static_cast<std::size_t>(c)] +
              a * pp.pose[static_cast<std::size_t>(k + 1)][static_cast<std::size_t>(c)];
        }
      }
    }
    (void)L->links.log->Push(row);
  }
  LoopTelemetry& lt = L->links.telemetry->loop[static_cast<std::size_t>(L->config.index)].WriteSlot();
  lt.t_ns = now_ns;
  lt.iterations = L->iterations + 1;
  lt.overruns = L->overruns;
  lt.period_us = static_cast<double>(L->config.period_ns) * 1e-3;
  lt.wake_latency_us_max = static_cast<double>(L->hist[kStageWake].max_ns()) * 1e-3;
  lt.compute_us_last = static_cast<double>(c4 - c0) * 1e-3;
  lt.compute_us_max = static_cast<double>(L->hist[kStageCycle].max_ns()) * 1e-3;
  L->links.telemetry->loop[static_cast<std::size_t>(L->config.index)].Publish();
  ++L->iterations;
  L->io->progress_x.store(L->estimate.p_WB.x(), std::memory_order_relaxed);
  L->io->progress_z.store(L->estimate.p_WB.z(), std::memory_order_relaxed);
  L->links.now_ns->store(now_ns, std::memory_order_relaxed);
}

}  // namespace aclm::firmware
