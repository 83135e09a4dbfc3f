#include "aclm/sim_hal/sim_world.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "aclm/base/check.h"
#include "aclm/sim_hal/mujoco_handlers.h"

namespace aclm::sim_hal {
namespace {

static_assert(mjNEQDATA == 11, "MuJoCo 2.2.2's weld eq_data has 11 numbers");

void QuatMul(const double a[4], const double b[4], double out[4]) noexcept {
  out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
  out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
  out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
  out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

void Hash(std::uint64_t* h, const void* p, size_t n) noexcept {
  const auto* b = static_cast<const unsigned char*>(p);
  for (size_t k = 0; k < n; ++k) {
    *h ^= b[k];
    *h *= 1099511628211ull;
  }
}

}  // namespace

const char* ToString(SimStatus s) noexcept {
  switch (s) {
    case SimStatus::kOk: return "ok";
    case SimStatus::kContactOverflow: return "contact overflow (nconmax)";
    case SimStatus::kConstraintOverflow: return "constraint overflow (njmax)";
    case SimStatus::kUnstable: return "unstable simulation";
    case SimStatus::kInvalidRobot: return "invalid robot";
    case SimStatus::kNoPayload: return "no payload";
    case SimStatus::kFaulted: return "faulted";
  }
  return "unknown";
}

std::unique_ptr<SimWorld> SimWorld::Create(const SceneSpec& spec, const SimParams& params,
                                           std::string* error) {
  InstallMujocoHandlers();
  if (params.control_decimation < 1 || params.control_decimation > 20) {
    *error = "sim: control_decimation = " + std::to_string(params.control_decimation) +
             ", allowed 1..20";
    return nullptr;
  }
  if (params.command_latency_steps < 0 || params.command_latency_steps > kMaxLatencySteps) {
    *error = "sim: command_latency_steps = " + std::to_string(params.command_latency_steps) +
             ", allowed 0.." + std::to_string(kMaxLatencySteps);
    return nullptr;
  }
  if (!(params.noise_q >= 0 && params.noise_dq >= 0 && params.noise_gyro >= 0 &&
        params.noise_accel >= 0)) {
    *error = "sim: noise standard deviations must be >= 0";
    return nullptr;
  }
  std::unique_ptr<SimWorld> w(new SimWorld);
  w->spec_ = spec;
  w->params_ = params;
  std::string xml;
  if (!BuildSceneXml(spec, nullptr, 0, &xml, error)) return nullptr;
  w->model_ = CompileXml(xml, error);
  if (w->model_ == nullptr) return nullptr;
  if (!IndexScene(w->model_, spec, &w->index_, error)) return nullptr;
  w->data_ = mj_makeData(w->model_);
  if (w->data_ == nullptr) {
    *error = "sim: mj_makeData failed";
    return nullptr;
  }
  w->initial_hand_error_ = SetInitialState(w->model_, spec, w->index_, w->data_);
  if (!BuildSceneXml(spec, w->data_->qpos, w->model_->nq, &w->xml_, error)) return nullptr;
  w->dt_ns_ = static_cast<std::int64_t>(std::llround(w->model_->opt.timestep * 1e9));
  w->watchdog_steps_ =
      std::max<std::int64_t>(1, std::llround(params.watchdog_s / w->model_->opt.timestep));
  w->rng_.seed(params.seed);
  w->efc_scratch_.reset(new double[static_cast<size_t>(std::max(1, w->model_->njmax))]);
  w->qfrc_scratch_.reset(new double[static_cast<size_t>(w->model_->nv)]);
  for (int k = 0; k < mjNWARNING; ++k) w->warning_seen_[static_cast<size_t>(k)] = w->data_->warning[k].number;
  if (params.grasp_at_start && w->index_.payload_body >= 0) {
    for (int i = 0; i < w->robots(); ++i) (void)w->ActivateGrasp(i);
  }
  mj_forward(w->model_, w->data_);
  w->ports_->arrivals.Reset(static_cast<std::uint32_t>(w->robots()));
  w->PublishStates();
  return w;
}

SimWorld::~SimWorld() {
  if (data_ != nullptr) mj_deleteData(data_);
  if (model_ != nullptr) mj_deleteModel(model_);
}

bool SimWorld::WriteSceneXml(const std::string& path, std::string* error) const {
  std::ofstream f(path);
  if (!f) {
    *error = "cannot write '" + path + "'";
    return false;
  }
  f << xml_;
  return static_cast<bool>(f);
}

hal::Lifecycle SimWorld::lifecycle(int i) const noexcept {
  return static_cast<hal::Lifecycle>(
      ports_->robot[static_cast<size_t>(i)].lifecycle.load(std::memory_order_acquire));
}

void SimWorld::SetLifecycle(int i, hal::Lifecycle l) noexcept {
  ports_->robot[static_cast<size_t>(i)].lifecycle.store(static_cast<std::uint8_t>(l),
                                                 std::memory_order_release);
}

void SimWorld::SubmitCommand(int i, const hal::RobotCommand& cmd) noexcept {
  ports_->robot[static_cast<size_t>(i)].command_in.Write(cmd);
  MarkArrived(i);
}

bool SimWorld::LatestState(int i, hal::RobotState* out) noexcept {
  SimRobotPort& p = ports_->robot[static_cast<size_t>(i)];
  const bool fresh = p.state_out.Update();
  *out = p.state_out.Read();
  return fresh;
}

void SimWorld::UsePorts(SimPorts* ports, bool publish) noexcept {
  if (publish) {
    for (int i = 0; i < robots(); ++i) {
      SimRobotPort& from = ports_->robot[static_cast<size_t>(i)];
      SimRobotPort& to = ports->robot[static_cast<size_t>(i)];
      (void)from.state_out.Update();
      to.state_out.Write(from.state_out.Read());
    }
    ports->arrivals.Reset(static_cast<std::uint32_t>(robots()));
  }
  ports_ = ports;
}

void SimWorld::ApplyMotorLaw() noexcept {
  for (int i = 0; i < robots(); ++i) {
    RobotSlot& r = robot_[static_cast<size_t>(i)];
    const RobotIndex& ri = index_.robot[static_cast<size_t>(i)];
    // New command from the robot's thread: into the latency line.
    SimRobotPort& port = ports_->robot[static_cast<size_t>(i)];
    if (port.command_in.Update()) {
      if (r.queue_size == static_cast<int>(r.queue.size())) {  // full: drop the oldest
        r.queue_head = (r.queue_head + 1) % static_cast<int>(r.queue.size());
        --r.queue_size;
      }
      const int tail = (r.queue_head + r.queue_size) % static_cast<int>(r.queue.size());
      r.queue[static_cast<size_t>(tail)].cmd = port.command_in.Read();
      r.queue[static_cast<size_t>(tail)].effective_step = steps_ + params_.command_latency_steps;
      ++r.queue_size;
    }
    while (r.queue_size > 0 && r.queue[static_cast<size_t>(r.queue_head)].effective_step <= steps_) {
      r.active = r.queue[static_cast<size_t>(r.queue_head)].cmd;
      r.has_command = true;
      r.last_command_step = steps_;
      r.watchdog_tripped = false;
      r.queue_head = (r.queue_head + 1) % static_cast<int>(r.queue.size());
      --r.queue_size;
    }
    const hal::Lifecycle life = lifecycle(i);
    bool damping = life == hal::Lifecycle::kFault;
    const bool drive = life == hal::Lifecycle::kActive && r.has_command;
    if (drive && steps_ - r.last_command_step > watchdog_steps_) {
      if (!r.watchdog_tripped) ++r.watchdog_trips;
      r.watchdog_tripped = true;
      damping = true;
    }
    for (int j = 0; j < hal::kJoints; ++j) {
      const size_t js = static_cast<size_t>(j);
      const double q = data_->qpos[ri.qpos_adr[js]];
      const double dq = data_->qvel[ri.dof_adr[js]];
      double tau = 0.0;
      if (damping) {
        tau = -params_.fault_damping_kd * dq;
      } else if (drive) {
        const hal::JointCommand& c = r.active.joints[js];
        tau = c.kp * (c.q_des - q) + c.kd * (c.dq_des - dq) + c.tau_ff;
      }
      const double lim = ri.torque_limit[js];
      tau = std::clamp(tau, -lim, lim);
      if (!std::isfinite(tau)) tau = 0.0;
      r.tau_applied[js] = tau;
      data_->ctrl[ri.actuator[js]] = tau;
    }
  }
}

SimStatus SimWorld::CheckWarnings() noexcept {
  SimStatus s = SimStatus::kOk;
  for (int k = 0; k < mjNWARNING; ++k) {
    const int n = data_->warning[k].number;
    if (n == warning_seen_[static_cast<size_t>(k)]) continue;
    warning_seen_[static_cast<size_t>(k)] = n;
    if (k == mjWARN_CONTACTFULL) {
      s = SimStatus::kContactOverflow;
    } else if (k == mjWARN_CNSTRFULL) {
      s = SimStatus::kConstraintOverflow;
    } else if (k == mjWARN_BADQPOS || k == mjWARN_BADQVEL || k == mjWARN_BADQACC) {
      s = SimStatus::kUnstable;
    }
  }
  return s;
}

void SimWorld::LatchFault(SimStatus s) noexcept {
  if (fault_ == SimStatus::kOk) fault_ = s;
  ++fault_count_;
  for (int i = 0; i < robots(); ++i) {
    if (lifecycle(i) == hal::Lifecycle::kActive) SetLifecycle(i, hal::Lifecycle::kFault);
  }
}

SimStatus SimWorld::StepPhysics() noexcept {
  ApplyMotorLaw();
  mj_step(model_, data_);
  ++steps_;
  if (observer_ != nullptr) observer_(observer_context_, model_, data_);
  SimStatus s = CheckWarnings();
  if (s == SimStatus::kOk && !std::isfinite(data_->qpos[0] + data_->qvel[0])) {
    s = SimStatus::kUnstable;
  }
  if (s != SimStatus::kOk) LatchFault(s);
  return s;
}

SimStatus SimWorld::StepControlPeriod() noexcept {
  SimStatus first = SimStatus::kOk;
  for (int k = 0; k < params_.control_decimation; ++k) {
    const SimStatus s = StepPhysics();
    if (first == SimStatus::kOk) first = s;
  }
  PublishStates();
  ports_->arrivals.Reset(static_cast<std::uint32_t>(robots()));
  ports_->tick.Signal();
  return first;
}

void SimWorld::PublishStates() noexcept {
  for (int i = 0; i < robots(); ++i) {
    RobotSlot& r = robot_[static_cast<size_t>(i)];
    const RobotIndex& ri = index_.robot[static_cast<size_t>(i)];
    SimRobotPort& port = ports_->robot[static_cast<size_t>(i)];
    hal::RobotState& s = port.state_out.WriteSlot();
    s.stamp_ns = time_ns();
    s.seq = ++r.state_seq;
    const std::uint32_t status =
        lifecycle(i) == hal::Lifecycle::kFault ? (hal::kJointValid | hal::kJointFault)
                                               : hal::kJointValid;
    for (int j = 0; j < hal::kJoints; ++j) {
      const size_t js = static_cast<size_t>(j);
      hal::JointState& jsx = s.joints[js];
      jsx.q = data_->qpos[ri.qpos_adr[js]];
      jsx.dq = data_->qvel[ri.dof_adr[js]];
      if (params_.noise_q > 0) jsx.q += params_.noise_q * normal_(rng_);
      if (params_.noise_dq > 0) jsx.dq += params_.noise_dq * normal_(rng_);
      jsx.tau_est = r.tau_applied[js];
      jsx.status = status;
    }
    const double* sq = data_->sensordata + ri.sensor_quat_adr;
    const double* sg = data_->sensordata + ri.sensor_gyro_adr;
    const double* sa = data_->sensordata + ri.sensor_acc_adr;
    for (int k = 0; k < 4; ++k) s.imu.quat_wxyz[static_cast<size_t>(k)] = sq[k];
    for (int k = 0; k < 3; ++k) {
      s.imu.gyro[static_cast<size_t>(k)] =
          sg[k] + (params_.noise_gyro > 0 ? params_.noise_gyro * normal_(rng_) : 0.0);
      s.imu.accel[static_cast<size_t>(k)] =
          sa[k] + (params_.noise_accel > 0 ? params_.noise_accel * normal_(rng_) : 0.0);
    }
    s.imu.seq = ++r.imu_seq;
    s.imu.valid = true;
    port.state_out.Publish();
  }
}

SimStatus SimWorld::ActivateGrasp(int i) noexcept {
  if (i < 0 || i >= robots()) return SimStatus::kInvalidRobot;
  const RobotIndex& ri = index_.robot[static_cast<size_t>(i)];
  if (index_.payload_body < 0 || ri.weld_eq < 0) return SimStatus::kNoPayload;
  mj_kinematics(model_, data_);
  const int b1 = ri.gripper_body, b2 = index_.payload_body;
  const int hs = index_.handle_site[static_cast<size_t>(ri.handle)];
  double* e = model_->eq_data + mjNEQDATA * ri.weld_eq;
  // MuJoCo 2.2.2 weld: the point  x1 + R1·e[3..5]  on body1 is held at  x2 + R2·e[0..2]  on
  // body2, and  q1 ⊗ e[6..9] = q2 ; rotational rows scaled by e[10].
  // Anchor on the payload: the handle point (payload frame).
  for (int k = 0; k < 3; ++k) e[k] = model_->site_pos[3 * hs + k];
  double p2[3], d12[3];
  mju_rotVecMat(p2, e, data_->xmat + 9 * b2);
  for (int k = 0; k < 3; ++k) d12[k] = data_->xpos[3 * b2 + k] + p2[k] - data_->xpos[3 * b1 + k];
  mju_rotVecMatT(e + 3, d12, data_->xmat + 9 * b1);  // in body1's frame
  double q1inv[4];
  mju_negQuat(q1inv, data_->xquat + 4 * b1);
  QuatMul(q1inv, data_->xquat + 4 * b2, e + 6);
  mju_normalize4(e + 6);
  e[10] = spec_.weld.torquescale;
  model_->eq_active[ri.weld_eq] = 1;
  return SimStatus::kOk;
}

SimStatus SimWorld::ReleaseGrasp(int i) noexcept {
  if (i < 0 || i >= robots()) return SimStatus::kInvalidRobot;
  const RobotIndex& ri = index_.robot[static_cast<size_t>(i)];
  if (ri.weld_eq < 0) return SimStatus::kNoPayload;
  model_->eq_active[ri.weld_eq] = 0;
  return SimStatus::kOk;
}

bool SimWorld::grasped(int i) const noexcept {
  const RobotIndex& ri = index_.robot[static_cast<size_t>(i)];
  return ri.weld_eq >= 0 && model_->eq_active[ri.weld_eq] != 0;
}

void SimWorld::CalcRobotTruth(int i, RobotTruth* out) noexcept {
  const RobotIndex& ri = index_.robot[static_cast<size_t>(i)];
  RobotTruth& t = *out;
  const double* q = data_->qpos + ri.root_qpos_adr;
  const double* v = data_->qvel + ri.root_dof_adr;
  for (int k = 0; k < 3; ++k) t.p_WB[static_cast<size_t>(k)] = q[k];
  for (int k = 0; k < 4; ++k) t.quat_WB[static_cast<size_t>(k)] = q[3 + k];
  for (int k = 0; k < 3; ++k) t.v_WB[static_cast<size_t>(k)] = v[k];
  double w[3];
  mju_rotVecMat(w, v + 3, data_->xmat + 9 * ri.trunk_body);  // local → world
  for (int k = 0; k < 3; ++k) t.w_WB[static_cast<size_t>(k)] = w[k];
  for (int k = 0; k < 3; ++k) {
    t.p_WCom[static_cast<size_t>(k)] = data_->subtree_com[3 * ri.trunk_body + k];
    t.p_WHand[static_cast<size_t>(k)] = data_->site_xpos[3 * ri.hand_site + k];
  }
  mju_mat2Quat(t.quat_WHand.data(), data_->site_xmat + 9 * ri.hand_site);
  for (int f = 0; f < hal::kFeet; ++f) {
    t.foot_contact[static_cast<size_t>(f)] = false;
    t.f_foot_W[static_cast<size_t>(f)] = {0, 0, 0};
  }
  for (int c = 0; c < data_->ncon; ++c) {
    const mjContact& con = data_->contact[c];
    for (int f = 0; f < hal::kFeet; ++f) {
      const int g = ri.foot_geom[static_cast<size_t>(f)];
      if (con.geom1 != g && con.geom2 != g) continue;
      double fc[6], fw[3];
      mj_contactForce(model_, data_, c, fc);
      mju_rotVecMatT(fw, fc, con.frame);  // contact frame rows → world
      const double sign = con.geom2 == g ? 1.0 : -1.0;  // force acts on geom2 along +normal
      auto& acc = t.f_foot_W[static_cast<size_t>(f)];
      for (int k = 0; k < 3; ++k) acc[static_cast<size_t>(k)] += sign * fw[k];
      t.foot_contact[static_cast<size_t>(f)] = true;
    }
  }
  t.grasped = grasped(i);
  t.f_handle_W = {0, 0, 0};
  t.tau_handle_W = {0, 0, 0};
  if (!t.grasped) return;
  // The weld's rows only: λ_i, then its generalized force Jᵀλ_i; on the payload's free
  // joint that is (world force, torque about the payload origin in the payload frame).
  const int nefc = data_->nefc;
  bool any = false;
  for (int r = 0; r < nefc; ++r) {
    const bool mine = data_->efc_type[r] == mjCNSTR_EQUALITY && data_->efc_id[r] == ri.weld_eq;
    efc_scratch_[static_cast<size_t>(r)] = mine ? data_->efc_force[r] : 0.0;
    any = any || mine;
  }
  if (!any) return;
  mj_mulJacTVec(model_, data_, qfrc_scratch_.get(), efc_scratch_.get());
  const double* g = qfrc_scratch_.get() + index_.payload_dof_adr;
  const int pb = index_.payload_body;
  double tau_o[3];
  mju_rotVecMat(tau_o, g + 3, data_->xmat + 9 * pb);
  const int hs = index_.handle_site[static_cast<size_t>(ri.handle)];
  double r_oh[3], rxf[3];
  for (int k = 0; k < 3; ++k) r_oh[k] = data_->site_xpos[3 * hs + k] - data_->xpos[3 * pb + k];
  mju_cross(rxf, r_oh, g);
  for (int k = 0; k < 3; ++k) {
    // On the payload at the handle: F = g[0..2], τ_h = τ_o − r_oh × F. On the robot: minus.
    t.f_handle_W[static_cast<size_t>(k)] = -g[k];
    t.tau_handle_W[static_cast<size_t>(k)] = -(tau_o[k] - rxf[k]);
  }
}

void SimWorld::CalcPayloadTruth(PayloadTruth* out) const noexcept {
  if (index_.payload_body < 0) {
    *out = PayloadTruth{};
    return;
  }
  const double* q = data_->qpos + index_.payload_qpos_adr;
  const double* v = data_->qvel + index_.payload_dof_adr;
  for (int k = 0; k < 3; ++k) out->p_W0[static_cast<size_t>(k)] = q[k];
  for (int k = 0; k < 4; ++k) out->quat_W0[static_cast<size_t>(k)] = q[3 + k];
  for (int k = 0; k < 3; ++k) out->v_W0[static_cast<size_t>(k)] = v[k];
  double w[3];
  mju_rotVecMat(w, v + 3, data_->xmat + 9 * index_.payload_body);
  for (int k = 0; k < 3; ++k) out->w_W0[static_cast<size_t>(k)] = w[k];
}

std::uint64_t SimWorld::StateHash() const noexcept {
  std::uint64_t h = 1469598103934665603ull;
  Hash(&h, &data_->time, sizeof(double));
  Hash(&h, data_->qpos, sizeof(double) * static_cast<size_t>(model_->nq));
  Hash(&h, data_->qvel, sizeof(double) * static_cast<size_t>(model_->nv));
  Hash(&h, data_->ctrl, sizeof(double) * static_cast<size_t>(model_->nu));
  return h;
}

}  // namespace aclm::sim_hal
