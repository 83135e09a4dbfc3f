// The estimator in closed loop on the MuJoCo sim HAL, scored against the simulator's ground
// truth (trunk pose and twist, foot contacts):
//   - standing 5 s (all feet in contact, no drift);
//   - a scripted joint-space trot (diagonal pairs, 0.5 s cycle, 8 cm foot lift, walking forward
//     at 0.2 m/s) for 10 s: position error ≤ 5 cm, attitude error ≤ 0.05 rad, contact F1 ≥ 0.95,
//     with sensor noise on;
//   - the payload pose from the two robots' hands through the grasp, against the payload's truth;
//   - the 10 s trot under the whole-body controller (runs once control/ can trot; skipped now).
// Metrics are printed as "[estimation-metric] name=value" lines (docs/estimation.md quotes them).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "aclm/control/estimation/payload_estimator.h"
#include "aclm/control/plan.h"
#include "aclm/control/reference.h"
#include "aclm/control/wbc.h"
#include "aclm/base/periodic_timer.h"
#include "aclm/control/estimation/state_estimator.h"
#include "aclm/sim_hal/sim_robot_hal.h"
#include "aclm/sim_hal/sim_world.h"

namespace aclm::control::estimation {
namespace {

using sim_hal::RobotTruth;
using sim_hal::SimRobotHal;
using sim_hal::SimStatus;
using sim_hal::SimWorld;

constexpr double kPi = 3.14159265358979323846;
constexpr double kLink = 0.35;  // B1 thigh and calf length, m

std::string ModelPath() {
  const char* src = std::getenv("ACLM_SOURCE_DIR");
  return std::string(src ? src : ".") + "/sim_hal/models/b1_z1.xml";
}

std::unique_ptr<SimWorld> MakeWorld(const std::string& scene, const sim_hal::SimParams& params) {
  sim_hal::SceneSpec spec;
  EXPECT_TRUE(sim_hal::MakeBuiltinScene(scene, &spec)) << scene;
  std::string error;
  std::unique_ptr<SimWorld> w = SimWorld::Create(spec, params, &error);
  EXPECT_NE(w, nullptr) << error;
  return w;
}

std::unique_ptr<StateEstimator> MakeEstimator(const StateEstimatorParams& params = {}) {
  std::string error;
  auto model = RobotModel::Load(ModelPath(), &error);
  EXPECT_NE(model, nullptr) << error;
  return std::make_unique<StateEstimator>(std::move(model), params);
}

Eigen::Matrix3d TruthRotation(const RobotTruth& t) { return QuatToRotation(t.quat_WB); }
Eigen::Vector3d V3(const std::array<double, 3>& a) { return {a[0], a[1], a[2]}; }

// Sagittal two-link IK of a B1 leg: foot (sphere centre) at (x, z) from the thigh joint, in
// the hip frame (hip angle 0). Thigh and calf rotate about +y; the knee bends backward
// (calf angle < 0). At the stand keyframe x = 0, z = −2 l cos(0.8833).
void LegIk(double x, double z, double* thigh, double* calf) {
  const double d2 = x * x + z * z;
  const double c = std::clamp((d2 - 2 * kLink * kLink) / (2 * kLink * kLink), -1.0, 1.0);
  *calf = -std::acos(c);
  const double alpha = std::atan2(-x, -z);  // direction of the foot from the thigh joint
  *thigh = alpha - *calf / 2.0;
}

// A joint-space trot: diagonal pairs (LF+RH, then RF+LH) alternate every half cycle; stance
// feet sweep backward in the hip frame at the walking speed, swing feet come forward with a
// sine lift. No balance feedback: short swing phases keep it upright on flat ground.
struct TrotScript {
  double period = 0.5;       // s, full cycle
  double lift = 0.08;        // m, swing apex
  double speed = 0.2;        // m/s forward
  double start = 0.5;        // s of standing before the first step
  double ramp = 1.0;         // s to ramp the step length up
  double height = 2 * kLink * std::cos(0.8833);  // thigh joint to foot centre, m

  // Foot target (x, z in the hip frame), planned contact and phase in its segment at time t.
  void Foot(int foot, double t, double* x, double* z, bool* contact, double* phase) const {
    *z = -height;
    *x = 0.0;
    *contact = true;
    *phase = 0.5;
    if (t < start) return;
    const double tt = t - start;
    const double half = period / 2;
    const double step = speed * half * std::min(1.0, tt / ramp);  // stance sweep length
    const bool pair_a = foot == 0 || foot == 3;                   // LF, RH swing first
    const double cyc = std::fmod(tt, period);
    const bool first_half = cyc < half;
    const double s = (first_half ? cyc : cyc - half) / half;  // 0..1 within the half cycle
    const bool swing = pair_a ? first_half : !first_half;
    *phase = s;
    if (swing) {
      *contact = false;
      *x = -step / 2 + step * 0.5 * (1.0 - std::cos(kPi * s));
      *z = -height + lift * std::sin(kPi * s);
    } else {
      *x = step / 2 - step * s;
    }
  }

  void Command(double t, double dt, const std::array<double, hal::kJoints>& q_hold,
               hal::RobotCommand* cmd, GaitHint* gait) const {
    gait->valid = t >= start;
    for (int f = 0; f < hal::kFeet; ++f) {
      double x, z, x2, z2, th, ca, th2, ca2;
      bool c, c2;
      double ph, ph2;
      Foot(f, t, &x, &z, &c, &ph);
      Foot(f, t + dt, &x2, &z2, &c2, &ph2);
      LegIk(x, z, &th, &ca);
      LegIk(x2, z2, &th2, &ca2);
      const std::size_t fi = static_cast<std::size_t>(f);
      gait->planned_contact[fi] = c;
      gait->phase[fi] = ph;
      cmd->joints[3 * fi + 0] = {q_hold[3 * fi], 0.0, 600.0, 10.0, 0.0};
      cmd->joints[3 * fi + 1] = {th, (th2 - th) / dt, 600.0, 10.0, 0.0};
      cmd->joints[3 * fi + 2] = {ca, (ca2 - ca) / dt, 600.0, 10.0, 0.0};
    }
    for (int j = hal::kLegJoints; j < hal::kJoints; ++j) {
      cmd->joints[static_cast<std::size_t>(j)] = {q_hold[static_cast<std::size_t>(j)], 0.0, 300.0, 5.0, 0.0};
    }
  }
};

struct RunStats {
  double max_pos_error = 0.0;       // m, trunk position
  double max_att_error = 0.0;       // rad, angle of R_est R_trueᵀ
  double max_vel_error = 0.0;       // m/s
  double rms_vel_error = 0.0;
  double final_pos_error = 0.0;
  double distance = 0.0;            // m travelled (truth, horizontal)
  ContactScore contact;
  std::int64_t faults = 0;
  bool fell = false;
};

// Runs one robot under the trot script (or standing, speed = lift = 0) for `seconds` after
// initializing the estimator from the first reading (x, y from the placement, z from the
// kinematics), and scores the estimate against the truth every cycle.
RunStats RunScripted(const TrotScript& script, double seconds, const sim_hal::SimParams& sim_params,
                     const StateEstimatorParams& est_params, const char* csv = nullptr,
                     bool truth_contacts = false) {
  RunStats stats;
  std::unique_ptr<SimWorld> w = MakeWorld("one-robot-flat", sim_params);
  if (w == nullptr) return stats;
  SimRobotHal hal(w.get(), 0);
  EXPECT_EQ(hal.Activate(), hal::HalStatus::kOk);
  hal::RobotState s;
  EXPECT_EQ(hal.Read(&s), hal::HalStatus::kOk);
  std::array<double, hal::kJoints> q_hold{};
  for (int j = 0; j < hal::kJoints; ++j) q_hold[static_cast<std::size_t>(j)] = s.joints[static_cast<std::size_t>(j)].q;
  auto est = MakeEstimator(est_params);
  RobotTruth truth;
  w->CalcRobotTruth(0, &truth);
  // Feet rest on the floor: sphere centres at the foot radius.
  EXPECT_EQ(est->Initialize(s, truth.p_WB[0], truth.p_WB[1], 0.04), EstimatorStatus::kOk);
  EXPECT_NEAR(est->estimate().p_WB.z(), truth.p_WB[2], 0.01);
  std::FILE* out = csv != nullptr ? std::fopen(csv, "w") : nullptr;
  if (out) std::fprintf(out, "t,x,y,z,xe,ye,ze,vx,vy,vz,vxe,vye,vze,c0,c1,c2,c3,ce0,ce1,ce2,ce3,p0,p1,p2,p3,fz0,fz1,fz2,fz3,footz0,rz0,rze0,footx0,footx1,calfpitch0\n");
  const double dt = w->control_period();
  const int periods = static_cast<int>(std::lround(seconds / dt));
  const double x0 = truth.p_WB[0], y0 = truth.p_WB[1];
  double sum_v2 = 0.0;
  int scored = 0;
  hal::RobotCommand cmd;
  GaitHint gait;
  StateEstimate e;
  for (int k = 0; k < periods; ++k) {
    const double t = k * dt;
    script.Command(t, dt, q_hold, &cmd, &gait);
    EXPECT_EQ(hal.Write(cmd), hal::HalStatus::kOk);
    const SimStatus ss = w->StepControlPeriod();
    EXPECT_EQ(ss, SimStatus::kOk);
    if (ss != SimStatus::kOk) break;
    EXPECT_EQ(hal.Read(&s), hal::HalStatus::kOk);
    // The gait hint for the instant of this reading.
    script.Command(t + dt, dt, q_hold, &cmd, &gait);
    w->CalcRobotTruth(0, &truth);
    const EstimatorStatus st = est->Update(s, gait, &e, truth_contacts ? &truth.foot_contact : nullptr);
    if (st != EstimatorStatus::kOk) ++stats.faults;
    const Eigen::Vector3d p_true = V3(truth.p_WB), v_true = V3(truth.v_WB);
    const double pe = (e.p_WB - p_true).norm();
    const double ae = RotationLog(e.R_WB * TruthRotation(truth).transpose()).norm();
    const double ve = (e.v_WB - v_true).norm();
    stats.max_pos_error = std::max(stats.max_pos_error, pe);
    stats.max_att_error = std::max(stats.max_att_error, ae);
    stats.max_vel_error = std::max(stats.max_vel_error, ve);
    stats.final_pos_error = pe;
    if (t < 0.1) continue;  // start: the drivers' torque ramps from zero (no load seen yet)
    sum_v2 += ve * ve;
    ++scored;
    for (std::size_t f = 0; f < hal::kFeet; ++f) stats.contact.Add(e.contact.contact[f], truth.foot_contact[f]);
    const Eigen::Vector3d ypr = RotationToYawPitchRoll(TruthRotation(truth));
    if (truth.p_WB[2] < 0.25 || std::abs(ypr(1)) > 0.8 || std::abs(ypr(2)) > 0.8) {
      stats.fell = true;
      break;
    }
    if (out) {
      std::fprintf(out, "%.4f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%d,%d,%d,%d,%d,%d,%d,%.3f,%.3f,%.3f,%.3f,%.1f,%.1f,%.1f,%.1f",
                   t + dt, p_true.x(), p_true.y(), p_true.z(), e.p_WB.x(), e.p_WB.y(), e.p_WB.z(),
                   v_true.x(), v_true.y(), v_true.z(), e.v_WB.x(), e.v_WB.y(), e.v_WB.z(),
                   truth.foot_contact[0], truth.foot_contact[1], truth.foot_contact[2], truth.foot_contact[3],
                   e.contact.contact[0], e.contact.contact[1], e.contact.contact[2], e.contact.contact[3],
                   e.contact.probability[0], e.contact.probability[1], e.contact.probability[2],
                   e.contact.probability[3], e.f_WF[0].z(), e.f_WF[1].z(), e.f_WF[2].z(), e.f_WF[3].z());
      const int fs = w->index().robot[0].foot_site[0];
      const int fs1 = w->index().robot[0].foot_site[1];
      std::fprintf(out, ",%.5f,%.5f,%.5f,%.5f,%.5f,%.5f\n", w->data()->site_xpos[3 * fs + 2],
                   w->data()->site_xpos[3 * fs + 2] - p_true.z(),
                   est->kinematics().p_foot[0].z() - est->kinematics().p_trunk.z(),
                   w->data()->site_xpos[3 * fs], w->data()->site_xpos[3 * fs1],
                   ypr(1) + s.joints[1].q + s.joints[2].q);
    }
  }
  if (out) std::fclose(out);
  stats.rms_vel_error = scored > 0 ? std::sqrt(sum_v2 / scored) : 0.0;
  stats.distance = std::hypot(truth.p_WB[0] - x0, truth.p_WB[1] - y0);
  return stats;
}

void Report(const char* run, const RunStats& s) {
  std::printf("[estimation-metric] %s.max_position_error_m=%.4f\n", run, s.max_pos_error);
  std::printf("[estimation-metric] %s.max_attitude_error_rad=%.4f\n", run, s.max_att_error);
  std::printf("[estimation-metric] %s.max_velocity_error_mps=%.4f\n", run, s.max_vel_error);
  std::printf("[estimation-metric] %s.rms_velocity_error_mps=%.4f\n", run, s.rms_vel_error);
  std::printf("[estimation-metric] %s.distance_m=%.3f\n", run, s.distance);
  std::printf("[estimation-metric] %s.contact_f1=%.4f (precision %.4f, recall %.4f)\n", run,
              s.contact.F1(), s.contact.Precision(), s.contact.Recall());
  std::printf("[estimation-metric] %s.faults=%lld\n", run, static_cast<long long>(s.faults));
}

const char* CsvPath(const char* name) {
  // Optional trace for the docs' plots: ACLM_ESTIMATION_CSV_DIR=<dir>.
  static std::string path;
  const char* dir = std::getenv("ACLM_ESTIMATION_CSV_DIR");
  if (dir == nullptr) return nullptr;
  path = std::string(dir) + "/" + name;
  return path.c_str();
}

TEST(EstimationSim, StandingFiveSeconds) {
  TrotScript still;
  still.start = 1e9;  // never steps
  const RunStats s = RunScripted(still, 5.0, sim_hal::SimParams{}, StateEstimatorParams{});
  Report("standing", s);
  EXPECT_FALSE(s.fell);
  EXPECT_EQ(s.faults, 0);
  EXPECT_LT(s.max_pos_error, 0.01);
  EXPECT_LT(s.max_att_error, 1e-3);
  EXPECT_LT(s.max_vel_error, 0.05);
  EXPECT_EQ(s.contact.fn + s.contact.fp, 0);  // four feet down the whole time
}

sim_hal::SimParams Noisy() {
  sim_hal::SimParams p;
  p.noise_q = 0.002;      // rad
  p.noise_dq = 0.05;      // rad/s
  p.noise_gyro = 0.005;   // rad/s
  p.noise_accel = 0.05;   // m/s²
  p.seed = 7;
  return p;
}

// The open-loop trot at a commanded 0.2 m/s mostly trots in place (about 0.1 m in 10 s):
// the estimator's drift from contact switching, impacts and soft-contact rebound, 10 s.
TEST(EstimationSim, ScriptedTrotTenSecondsWithNoise) {
  TrotScript trot;
  const RunStats s = RunScripted(trot, 10.5, Noisy(), StateEstimatorParams{}, CsvPath("estimation_trot.csv"));
  Report("scripted_trot", s);
  ASSERT_FALSE(s.fell) << "the scripted trot fell: the test measures nothing";
  EXPECT_EQ(s.faults, 0);
  EXPECT_LE(s.max_pos_error, 0.05);
  EXPECT_LE(s.max_att_error, 0.05);
  EXPECT_GE(s.contact.F1(), 0.95);
}

// Commanded 0.5 m/s, the open-loop trot walks about 1 m in 10 s. (With MuJoCo's default soft
// contacts its stance feet crept 4–24 mm per stance, which no leg odometry can see, and it
// "walked" 2 m with a 0.15 m position error; the scene's contact model holds the feet:
// sim_hal/scene_spec.h, docs/simulation.md "Contact creep".)
TEST(EstimationSim, ScriptedWalkOneMetreWithNoise) {
  TrotScript walk;
  walk.speed = 0.5;
  const RunStats s = RunScripted(walk, 10.5, Noisy(), StateEstimatorParams{}, CsvPath("estimation_walk.csv"));
  Report("scripted_walk", s);
  ASSERT_FALSE(s.fell) << "the scripted walk fell: the test measures nothing";
  EXPECT_GT(s.distance, 0.8);
  EXPECT_EQ(s.faults, 0);
  EXPECT_LE(s.max_pos_error, 0.05);
  EXPECT_LE(s.max_att_error, 0.05);
  EXPECT_GE(s.contact.F1(), 0.95);
}

// Two robots hold the 3 kg box (welded grasps) and crouch together (thigh/calf sine, feet
// planted, ±2.5 cm of trunk height at 0.5 Hz): the payload pose and twist from the hands
// through the grasps (nominal offsets from the handle spec), on each robot's own estimate,
// against the payload's truth.
TEST(EstimationSim, PayloadFromTheGraspOfTwoRobots) {
  sim_hal::SimParams sp = Noisy();
  std::unique_ptr<SimWorld> w = MakeWorld("two-robots-flat-box", sp);
  ASSERT_NE(w, nullptr);
  const int robots = w->robots();
  ASSERT_EQ(robots, 2);
  std::vector<SimRobotHal> hals;
  for (int i = 0; i < robots; ++i) hals.emplace_back(w.get(), i);
  std::vector<std::unique_ptr<StateEstimator>> est;
  std::vector<std::array<double, hal::kJoints>> q_hold(static_cast<std::size_t>(robots));
  std::vector<hal::RobotState> s(static_cast<std::size_t>(robots));
  PayloadEstimator payload;
  for (int i = 0; i < robots; ++i) {
    const std::size_t ii = static_cast<std::size_t>(i);
    ASSERT_EQ(hals[ii].Activate(), hal::HalStatus::kOk);
    ASSERT_EQ(hals[ii].Read(&s[ii]), hal::HalStatus::kOk);
    for (int j = 0; j < hal::kJoints; ++j) q_hold[ii][static_cast<std::size_t>(j)] = s[ii].joints[static_cast<std::size_t>(j)].q;
    est.push_back(MakeEstimator());
    RobotTruth t;
    w->CalcRobotTruth(i, &t);
    ASSERT_EQ(est[ii]->Initialize(s[ii], t.p_WB[0], t.p_WB[1], 0.04), EstimatorStatus::kOk);
    const sim_hal::HandleSpec& h = w->spec().payload.handles[ii];
    payload.SetGrasp(i, NominalGraspOffset(Eigen::Vector3d(h.p_PH[0], h.p_PH[1], h.p_PH[2]), h.yaw));
  }
  const double dt = w->control_period();
  const double height = 2 * kLink * std::cos(0.8833);
  double max_p = 0.0, max_a = 0.0, max_v = 0.0, sum_v2 = 0.0, max_spread = 0.0, z_min = 1e9, z_max = -1e9;
  const int periods = static_cast<int>(std::lround(6.0 / dt));
  for (int k = 0; k < periods; ++k) {
    const double t = (k + 1) * dt;
    const double dz = t < 1.0 ? 0.0 : 0.025 * std::sin(2 * kPi * 0.5 * (t - 1.0));
    const double vz = t < 1.0 ? 0.0 : 0.025 * 2 * kPi * 0.5 * std::cos(2 * kPi * 0.5 * (t - 1.0));
    double th, ca, th2, ca2;
    LegIk(0.0, -(height - dz), &th, &ca);
    LegIk(0.0, -(height - dz - vz * dt), &th2, &ca2);
    for (int i = 0; i < robots; ++i) {
      const std::size_t ii = static_cast<std::size_t>(i);
      hal::RobotCommand cmd;
      for (int f = 0; f < hal::kFeet; ++f) {
        const std::size_t b = 3 * static_cast<std::size_t>(f);
        cmd.joints[b] = {q_hold[ii][b], 0.0, 600.0, 10.0, 0.0};
        cmd.joints[b + 1] = {th, (th - th2) / dt, 600.0, 10.0, 0.0};
        cmd.joints[b + 2] = {ca, (ca - ca2) / dt, 600.0, 10.0, 0.0};
      }
      for (int j = hal::kLegJoints; j < hal::kJoints; ++j) {
        cmd.joints[static_cast<std::size_t>(j)] = {q_hold[ii][static_cast<std::size_t>(j)], 0.0, 300.0, 5.0, 0.0};
      }
      ASSERT_EQ(hals[ii].Write(cmd), hal::HalStatus::kOk);
    }
    ASSERT_EQ(w->StepControlPeriod(), SimStatus::kOk);
    std::array<HandObservation, 2> hands;
    for (int i = 0; i < robots; ++i) {
      const std::size_t ii = static_cast<std::size_t>(i);
      ASSERT_EQ(hals[ii].Read(&s[ii]), hal::HalStatus::kOk);
      StateEstimate e;
      ASSERT_EQ(est[ii]->Update(s[ii], GaitHint{}, &e), EstimatorStatus::kOk);
      hands[ii] = HandFromEstimate(e, w->grasped(i));
    }
    PayloadEstimate pe;
    ASSERT_EQ(payload.Update(hands.data(), robots, &pe), PayloadEstimateStatus::kOk);
    EXPECT_EQ(pe.robots_used, 2);
    sim_hal::PayloadTruth pt;
    w->CalcPayloadTruth(&pt);
    const Eigen::Vector3d p_true = V3(pt.p_W0);
    z_min = std::min(z_min, p_true.z());
    z_max = std::max(z_max, p_true.z());
    max_p = std::max(max_p, (pe.p_W0 - p_true).norm());
    max_a = std::max(max_a, RotationLog(pe.R_W0 * QuatToRotation(pt.quat_W0).transpose()).norm());
    max_v = std::max(max_v, (pe.v_W0 - V3(pt.v_W0)).norm());
    sum_v2 += (pe.v_W0 - V3(pt.v_W0)).squaredNorm();
    max_spread = std::max(max_spread, pe.position_spread);
  }
  std::printf("[estimation-metric] payload.max_position_error_m=%.4f\n", max_p);
  std::printf("[estimation-metric] payload.max_attitude_error_rad=%.4f\n", max_a);
  std::printf("[estimation-metric] payload.max_velocity_error_mps=%.4f\n", max_v);
  const double rms_v = std::sqrt(sum_v2 / periods);
  std::printf("[estimation-metric] payload.rms_velocity_error_mps=%.4f\n", rms_v);
  std::printf("[estimation-metric] payload.max_spread_m=%.4f\n", max_spread);
  std::printf("[estimation-metric] payload.height_range_m=%.4f\n", z_max - z_min);
  EXPECT_GT(z_max - z_min, 0.03);  // the payload really moved
  EXPECT_LT(max_p, 0.02);
  EXPECT_LT(max_a, 0.03);
  // The twist comes from raw joint rates (0.05 rad/s noise on every arm joint, through a
  // ≈ 0.6 m lever to the payload origin): its peaks are noise; the RMS is the check.
  EXPECT_LT(rms_v, 0.1);
}

// ---- the whole-body controller's trot ---------------------------------------------------
// control/'s SimpleReference (stand-up, trot in place, walk 2 m at 0.3 m/s; 1.0 s cycle,
// 0.4 s swings) through the plan hand-off and the WBC, on one robot. The gait hint comes from
// the reference's schedule (planned contact and phase in the segment).

GaitHint HintFromReference(const SimpleReference& ref, double t) {
  GaitHint g;
  g.valid = t >= ref.trot_start() && t < ref.trot_end();
  for (int f = 0; f < hal::kFeet; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    const bool c = ref.InStance(f, t);
    g.planned_contact[fi] = c;
    // Segment boundaries by search (test code; 2 ms resolution over at most one cycle).
    double a = t, b = t;
    while (a > t - 1.0 && ref.InStance(f, a - 0.002) == c) a -= 0.002;
    while (b < t + 1.0 && ref.InStance(f, b + 0.002) == c) b += 0.002;
    g.phase[fi] = b > a ? (t - a) / (b - a) : 0.5;
  }
  return g;
}

struct WbcRun {
  RunStats stats;           // stats.faults: estimator faults
  std::int64_t wbc_faults = 0;  // WBC fallback cycles (control/'s, reported only)
  std::vector<std::int64_t> update_ns;  // thread-CPU time of each StateEstimator::Update
  bool ran = false;
  std::string why;
};

// estimator_in_loop: the WBC gets the estimate (the product's loop); otherwise the simulator's
// truth (as `aclm run --ground-truth`), with the estimator running beside it.
WbcRun RunWbcTrot(bool estimator_in_loop, double trot_seconds, const sim_hal::SimParams& sim_params,
                  const char* csv, const StateEstimatorParams& est_params = {}) {
  WbcRun run;
  run.update_ns.reserve(8000);
  std::unique_ptr<SimWorld> w = MakeWorld("one-robot-flat", sim_params);
  if (w == nullptr) {
    run.why = "no world";
    return run;
  }
  std::string error;
  auto model = RobotModel::Load(ModelPath(), &error);
  if (model == nullptr) {
    run.why = error;
    return run;
  }
  const double mass = model->total_mass();
  Wbc wbc(std::move(model), WbcSettings{});
  SimRobotHal hal(w.get(), 0);
  EXPECT_EQ(hal.Activate(), hal::HalStatus::kOk);
  hal::RobotState s;
  EXPECT_EQ(hal.Read(&s), hal::HalStatus::kOk);
  RobotTruth truth;
  w->CalcRobotTruth(0, &truth);
  auto est = MakeEstimator(est_params);
  EXPECT_EQ(est->Initialize(s, truth.p_WB[0], truth.p_WB[1], 0.04), EstimatorStatus::kOk);
  BaseState base;
  ToBaseState(est->estimate(), &base);
  if (!estimator_in_loop) {
    base.p_WB = V3(truth.p_WB);
    base.quat_WB = truth.quat_WB;
    base.v_WB = V3(truth.v_WB);
    base.w_B = TruthRotation(truth).transpose() * V3(truth.w_WB);
  }
  EXPECT_EQ(wbc.UpdateModel(s, base), ModelStatus::kOk);
  RobotNominal nominal;
  {
    const RobotKinematics& k = wbc.kinematics();
    nominal.p_com = k.p_com;
    nominal.yaw = RotationToYawPitchRoll(k.R_trunk)(0);
    for (std::size_t f = 0; f < hal::kFeet; ++f) nominal.p_foot[f] = k.p_foot[f];
    nominal.p_hand = k.p_hand;
    nominal.R_hand = k.R_hand;
    nominal.q_gripper = s.joints[hal::kGripperJoint].q;
  }
  SimpleReferenceSettings rs;
  rs.mass = mass;
  rs.trot_in_place_s = 2.0;
  SimpleReference reference;
  reference.Init(rs, &nominal, 1);
  auto plan = std::make_unique<Plan>();
  PlanSampleSettings sample;
  sample.mass = mass;
  const double dt = w->control_period();
  const double t_end = std::min(reference.trot_end(), reference.trot_start() + trot_seconds);
  const int periods = static_cast<int>(std::lround(t_end / dt));
  WbcReference ref;
  hal::RobotCommand cmd;
  StateEstimate e = est->estimate();
  std::FILE* out = csv != nullptr ? std::fopen(csv, "w") : nullptr;
  if (out) std::fprintf(out, "t,x,y,z,xe,ye,ze,vx,vxe,c0,c1,c2,c3,ce0,ce1,ce2,ce3,plan0,plan1,plan2,plan3,pg0,ph0,pf0,f0,h0,tf0\n");
  double sum_v2 = 0.0;
  int scored = 0;
  const double x0 = truth.p_WB[0], y0 = truth.p_WB[1];
  for (int k = 0; k < periods; ++k) {
    const double t = w->time();
    if (k % 10 == 0) {
      const RobotKinematics& kk = wbc.kinematics();
      reference.SetMeasured(0, t, kk.p_com, kk.v_com, kk.p_foot);
      reference.Fill(t, w->time_ns(), plan.get());
    }
    (void)SampleRobotPlan(*plan, 0, t, sample, &ref);
    if (wbc.Step(s, base, ref, &cmd) != WbcStatus::kOk) ++run.wbc_faults;
    EXPECT_EQ(hal.Write(cmd), hal::HalStatus::kOk);
    const SimStatus ss = w->StepControlPeriod();
    if (ss != SimStatus::kOk) {
      run.why = sim_hal::ToString(ss);
      break;
    }
    EXPECT_EQ(hal.Read(&s), hal::HalStatus::kOk);
    w->CalcRobotTruth(0, &truth);
    const double t_read = w->time();
    const GaitHint gait = HintFromReference(reference, t_read);
    const std::int64_t c0 = base::ThreadCpuNowNs();
    if (est->Update(s, gait, &e) != EstimatorStatus::kOk) ++run.stats.faults;
    run.update_ns.push_back(base::ThreadCpuNowNs() - c0);
    if (estimator_in_loop) {
      ToBaseState(e, &base);
    } else {
      base.p_WB = V3(truth.p_WB);
      base.quat_WB = truth.quat_WB;
      base.v_WB = V3(truth.v_WB);
      base.w_B = TruthRotation(truth).transpose() * V3(truth.w_WB);
    }
    const Eigen::Vector3d ypr = RotationToYawPitchRoll(TruthRotation(truth));
    if (truth.p_WB[2] < 0.25 || std::abs(ypr(1)) > 0.8 || std::abs(ypr(2)) > 0.8) {
      run.stats.fell = true;
      break;
    }
    if (t_read < reference.trot_start()) continue;  // score the trot (after the stand-up)
    const Eigen::Vector3d p_true = V3(truth.p_WB), v_true = V3(truth.v_WB);
    const double pe = (e.p_WB - p_true).norm();
    run.stats.max_pos_error = std::max(run.stats.max_pos_error, pe);
    run.stats.max_att_error = std::max(run.stats.max_att_error,
                                       RotationLog(e.R_WB * TruthRotation(truth).transpose()).norm());
    const double ve = (e.v_WB - v_true).norm();
    run.stats.max_vel_error = std::max(run.stats.max_vel_error, ve);
    sum_v2 += ve * ve;
    ++scored;
    for (std::size_t f = 0; f < hal::kFeet; ++f) run.stats.contact.Add(e.contact.contact[f], truth.foot_contact[f]);
    if (out) {
      std::fprintf(out, "%.4f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.4f,%.4f,%d,%d,%d,%d,%d,%d,%d,%d,%d,%d,%d,%d", t_read,
                   p_true.x(), p_true.y(), p_true.z(), e.p_WB.x(), e.p_WB.y(), e.p_WB.z(), v_true.x(), e.v_WB.x(),
                   truth.foot_contact[0], truth.foot_contact[1], truth.foot_contact[2], truth.foot_contact[3],
                   e.contact.contact[0], e.contact.contact[1], e.contact.contact[2], e.contact.contact[3],
                   gait.planned_contact[0], gait.planned_contact[1], gait.planned_contact[2], gait.planned_contact[3]);
      std::fprintf(out, ",%.3f,%.3f,%.3f,%.1f,%.4f,%.1f\n", e.contact.p_gait[0], e.contact.p_height[0],
                   e.contact.p_force[0], e.contact.force_n[0], e.contact.height[0], truth.f_foot_W[0][2]);
    }
  }
  if (out) std::fclose(out);
  run.stats.rms_vel_error = scored > 0 ? std::sqrt(sum_v2 / scored) : 0.0;
  run.stats.distance = std::hypot(truth.p_WB[0] - x0, truth.p_WB[1] - y0);
  run.ran = scored > 0;
  return run;
}

// The check: 10 s of the WBC's trot (2 s in place, then walking 2 m), estimator beside
// the controller (the WBC runs on the truth so that an estimator error cannot change the
// motion being scored): ≤ 5 cm position, ≤ 0.05 rad attitude, contact F1 ≥ 0.95.
TEST(EstimationSim, WbcTrotTenSeconds) {
  const WbcRun r = RunWbcTrot(false, 10.0, Noisy(), CsvPath("estimation_wbc_trot.csv"));
  Report("wbc_trot", r.stats);
  std::printf("[estimation-metric] wbc_trot.wbc_fallbacks=%lld\n", static_cast<long long>(r.wbc_faults));
  if (!r.update_ns.empty()) {  // reported, never asserted (this build's type is in the log)
    std::vector<std::int64_t> t = r.update_ns;
    std::sort(t.begin(), t.end());
    std::printf("[estimation-metric] wbc_trot.update_thread_cpu_us median=%.1f p99=%.1f max=%.1f (n=%zu)\n",
                1e-3 * static_cast<double>(t[t.size() / 2]), 1e-3 * static_cast<double>(t[t.size() * 99 / 100]),
                1e-3 * static_cast<double>(t.back()), t.size());
  }
  if (r.stats.fell) GTEST_SKIP() << "the WBC trot fell (control/ not trotting yet): nothing to score";
  ASSERT_TRUE(r.ran) << r.why;
  EXPECT_EQ(r.stats.faults, 0);
  EXPECT_LE(r.stats.max_pos_error, 0.05);
  EXPECT_LE(r.stats.max_att_error, 0.05);
  EXPECT_GE(r.stats.contact.F1(), 0.95);
}

// The product's loop: the WBC runs on the estimate (no ground truth in the loop).
TEST(EstimationSim, WbcTrotOnTheEstimate) {
  const WbcRun r = RunWbcTrot(true, 10.0, Noisy(), CsvPath("estimation_wbc_loop.csv"));
  Report("wbc_trot_estimate_in_loop", r.stats);
  std::printf("[estimation-metric] wbc_trot_estimate_in_loop.wbc_fallbacks=%lld\n", static_cast<long long>(r.wbc_faults));
  if (r.stats.fell) {
    // Only a skip when the truth-driven trot also falls (control/ cannot trot yet).
    const WbcRun g = RunWbcTrot(false, 10.0, Noisy(), nullptr);
    if (g.stats.fell) GTEST_SKIP() << "the WBC trot falls even on ground truth: nothing to score";
    FAIL() << "the robot falls on the estimate but not on the truth";
  }
  ASSERT_TRUE(r.ran) << r.why;
  EXPECT_EQ(r.stats.faults, 0);
  EXPECT_LE(r.stats.max_pos_error, 0.05);
  EXPECT_LE(r.stats.max_att_error, 0.05);
  EXPECT_GE(r.stats.contact.F1(), 0.95);
}

TEST(EstimationSim, DISABLED_Experiment) {
  // Parameter study: EXP="key=value key=value ..." (docs/estimation.md).
  TrotScript trot;
  StateEstimatorParams p;
  sim_hal::SimParams sp = Noisy();
  bool truth = false;
  int wbc = 0;  // 1: the WBC trot with the estimator beside it, 2: in the loop
  const char* v = std::getenv("EXP");
  std::string exp = v ? v : "";
  std::size_t pos = 0;
  while (pos < exp.size()) {
    std::size_t end = exp.find(' ', pos);
    if (end == std::string::npos) end = exp.size();
    const std::string kv = exp.substr(pos, end - pos);
    pos = end + 1;
    const std::size_t eq = kv.find('=');
    if (eq == std::string::npos) continue;
    const std::string k = kv.substr(0, eq);
    const double x = std::atof(kv.substr(eq + 1).c_str());
    if (k == "clean") sp = sim_hal::SimParams{};
    else if (k == "truth") truth = x != 0;
    else if (k == "wbc") wbc = static_cast<int>(x);
    else if (k == "accel_noise") p.kf.accel_noise = x;
    else if (k == "ground") p.kf.ground_height_measurement = x != 0;
    else if (k == "ground_z") p.kf.ground_z = x;
    else if (k == "ground_noise") p.kf.ground_height_noise = x;
    else if (k == "foot_pos") p.kf.foot_position_noise = x;
    else if (k == "foot_vel") p.kf.foot_velocity_noise = x;
    else if (k == "stance_noise") p.kf.foot_stance_noise = x;
    else if (k == "trust") p.trust_load_fraction = x;
    else if (k == "trust_p") p.trust_probability = x;
    else if (k == "gait_floor") p.contact.gait_floor = x;
    else if (k == "force_mu") p.contact.force_mu = x;
    else if (k == "force_sigma") p.contact.force_sigma = x;
    else if (k == "force_tau") p.contact.force_filter_tau = x;
    else if (k == "height_mu") p.contact.height_mu = x;
    else if (k == "gait_sigma") p.contact.gait_sigma = x;
    else if (k == "use_gait") p.contact.use_gait = x != 0;
    else if (k == "use_height") p.contact.use_height = x != 0;
    else if (k == "use_force") p.contact.use_force = x != 0;
    else if (k == "dwell") p.contact.min_dwell = static_cast<int>(x);
    else if (k == "on") p.contact.on_threshold = x;
    else if (k == "off") p.contact.off_threshold = x;
    else if (k == "qdd") p.force_uses_acceleration = x != 0;
    else if (k == "speed") trot.speed = x;
    else if (k == "rolling") p.rolling_feet = x != 0;
    else if (k == "slip_gate") p.kf.slip_gate = x;
    else if (k == "seed") sp.seed = static_cast<std::uint64_t>(x);
    else if (k == "period") trot.period = x;
    else ADD_FAILURE() << "unknown key " << k;
  }
  if (wbc > 0) {
    const WbcRun r = RunWbcTrot(wbc == 2, 10.0, sp, CsvPath("exp.csv"), p);
    Report(exp.c_str(), r.stats);
    EXPECT_FALSE(r.stats.fell);
    return;
  }
  const RunStats s = RunScripted(trot, 10.5, sp, p, CsvPath("exp.csv"), truth);
  Report(exp.c_str(), s);
  EXPECT_FALSE(s.fell);
}

}  // namespace
}  // namespace aclm::control::estimation
