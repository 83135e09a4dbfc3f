// The MuJoCo backend: motor-driver law and torque limits at physics rate, latency, invalid
// commands, grasp weld activation/holding/release, ground truth, faults from MuJoCo
// warnings, lockstep determinism, and no allocation on a sim step.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "aclm/sim_hal/sim_robot_hal.h"
#include "aclm/sim_hal/sim_world.h"
#include "aclm/testing/alloc_guard.h"

namespace aclm::sim_hal {
namespace {

using hal::HalStatus;

std::unique_ptr<SimWorld> MakeWorld(const std::string& scene, SimParams params = {},
                                    double payload_mass = -1.0) {
  SceneSpec spec;
  EXPECT_TRUE(MakeBuiltinScene(scene, &spec)) << scene;
  if (payload_mass > 0) spec.payload.mass = payload_mass;
  std::string error;
  std::unique_ptr<SimWorld> w = SimWorld::Create(spec, params, &error);
  EXPECT_NE(w, nullptr) << error;
  return w;
}

// Joint PD that holds the posture q_hold (stiff enough to carry the payload's share).
hal::RobotCommand HoldCommand(const std::array<double, hal::kJoints>& q_hold) {
  hal::RobotCommand c;
  for (int j = 0; j < hal::kJoints; ++j) {
    const bool leg = j < hal::kLegJoints;
    c.joints[static_cast<size_t>(j)] =
        hal::JointCommand{q_hold[static_cast<size_t>(j)], 0.0, leg ? 600.0 : 300.0,
                          leg ? 10.0 : 5.0, 0.0};
  }
  return c;
}

std::array<double, hal::kJoints> JointPositions(const hal::RobotState& s) {
  std::array<double, hal::kJoints> q{};
  for (int j = 0; j < hal::kJoints; ++j) q[static_cast<size_t>(j)] = s.joints[static_cast<size_t>(j)].q;
  return q;
}

// Activates every robot and holds its initial posture with joint PD for `seconds`.
void HoldFor(SimWorld* w, std::vector<SimRobotHal>* hals,
             std::vector<std::array<double, hal::kJoints>>* q_hold, double seconds) {
  if (q_hold->empty()) {
    for (SimRobotHal& h : *hals) {
      EXPECT_EQ(h.Activate(), HalStatus::kOk);
      hal::RobotState s;
      EXPECT_EQ(h.Read(&s), HalStatus::kOk);
      q_hold->push_back(JointPositions(s));
    }
  }
  const int periods = static_cast<int>(std::lround(seconds / w->control_period()));
  for (int k = 0; k < periods; ++k) {
    for (size_t i = 0; i < hals->size(); ++i) {
      EXPECT_EQ((*hals)[i].Write(HoldCommand((*q_hold)[i])), HalStatus::kOk);
    }
    ASSERT_EQ(w->StepControlPeriod(), SimStatus::kOk) << "t = " << w->time();
  }
}

std::vector<SimRobotHal> Hals(SimWorld* w) {
  std::vector<SimRobotHal> h;
  for (int i = 0; i < w->robots(); ++i) h.emplace_back(w, i);
  return h;
}

double Dist(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

// Payload origin expressed in robot i's gripper frame (to see the weld slip).
std::array<double, 3> PayloadInGripper(SimWorld* w, int i) {
  const mjData* d = w->data();
  const int g = w->index().robot[static_cast<size_t>(i)].gripper_body;
  const int p = w->index().payload_body;
  double diff[3], out[3];
  for (int k = 0; k < 3; ++k) diff[k] = d->xpos[3 * p + k] - d->xpos[3 * g + k];
  mju_rotVecMatT(out, diff, d->xmat + 9 * g);
  return {out[0], out[1], out[2]};
}

TEST(SimWorld, MotorLawAppliesPdAndClampsToTheTorqueLimitAtPhysicsRate) {
  std::unique_ptr<SimWorld> w = MakeWorld("one-robot-flat");
  ASSERT_NE(w, nullptr);
  SimRobotHal hal(w.get(), 0);
  hal::RobotState s;
  ASSERT_EQ(hal.Read(&s), HalStatus::kOk);
  // Inactive: commands are accepted for lockstep but the drivers stay off.
  hal::RobotCommand c;
  c.joints[2].tau_ff = 50.0;
  EXPECT_EQ(hal.Write(c), HalStatus::kNotActive);
  ASSERT_EQ(w->StepPhysics(), SimStatus::kOk);
  EXPECT_EQ(w->applied_torque(0)[2], 0.0);
  ASSERT_EQ(hal.Activate(), HalStatus::kOk);
  c = hal::RobotCommand{};
  c.joints[2].tau_ff = 1000.0;            // lf_calf, limit 140 N·m
  c.joints[13].tau_ff = -500.0;           // arm_2, limit 60 N·m
  c.joints[4].kp = 10.0;                  // rf_thigh PD: 10 · 0.1 rad = 1 N·m (+ damping)
  c.joints[4].q_des = s.joints[4].q + 0.1;
  ASSERT_EQ(hal.Write(c), HalStatus::kOk);
  ASSERT_EQ(w->StepPhysics(), SimStatus::kOk);
  EXPECT_DOUBLE_EQ(w->applied_torque(0)[2], 140.0);
  EXPECT_DOUBLE_EQ(w->applied_torque(0)[13], -60.0);
  EXPECT_NEAR(w->applied_torque(0)[4], 1.0, 0.02);
  // The torque is re-evaluated every physics step from the current q (not held per period).
  const double tau_first = w->applied_torque(0)[4];
  for (int k = 0; k < 20; ++k) ASSERT_EQ(w->StepPhysics(), SimStatus::kOk);
  EXPECT_NE(w->applied_torque(0)[4], tau_first);
  ASSERT_EQ(w->StepControlPeriod(), SimStatus::kOk);
  ASSERT_EQ(hal.Read(&s), HalStatus::kOk);
  const std::uint64_t seq = s.seq;
  EXPECT_DOUBLE_EQ(s.joints[2].tau_est, 140.0);
  hal::RobotState again;
  EXPECT_EQ(hal.Read(&again), HalStatus::kStale);  // nothing new published
  EXPECT_EQ(again.seq, seq + 1);
  EXPECT_EQ(again.stamp_ns, s.stamp_ns);
  EXPECT_TRUE(s.imu.valid);
  EXPECT_EQ(s.stamp_ns, w->time_ns());
}

TEST(SimWorld, OneRobotStandsOnJointPdAtPhysicsRate) {
  // The model's armature keeps the explicit motor law stable at 1 kHz with these gains.
  std::unique_ptr<SimWorld> w = MakeWorld("one-robot-flat");
  ASSERT_NE(w, nullptr);
  std::vector<SimRobotHal> hals = Hals(w.get());
  std::vector<std::array<double, hal::kJoints>> q;
  HoldFor(w.get(), &hals, &q, 5.0);
  RobotTruth t;
  w->CalcRobotTruth(0, &t);
  EXPECT_GT(t.p_WB[2], 0.44);   // stand height 0.484 m minus the PD sag
  EXPECT_LT(t.p_WB[2], 0.50);
  EXPECT_LT(std::hypot(t.w_WB[0], t.w_WB[1]), 1e-2);  // at rest, not oscillating
  for (int f = 0; f < hal::kFeet; ++f) EXPECT_TRUE(t.foot_contact[static_cast<size_t>(f)]);
}

// Foot creep under a steady side load (docs/simulation.md "Contact creep"): a robot held
// on joint PD is pushed sideways at its trunk with a force far inside the friction cone
// (0.15 of its weight against μ = 0.8). Rubber on a floor would not move; MuJoCo's soft
// pyramidal contacts with impratio 1 let the feet creep steadily (this is what made the
// estimator's leg odometry drift on the slope); the scene's contacts (elliptic cones,
// impratio 100, 3 noslip iterations) hold. Both models run so the test shows that the load does make the old one creep.
double FootCreepUnderSideLoad(bool soft_contacts) {
  SceneSpec spec;
  EXPECT_TRUE(MakeBuiltinScene("one-robot-flat", &spec));
  if (soft_contacts) {  // MuJoCo's defaults
    spec.elliptic_cone = false;
    spec.impratio = 1.0;
    spec.noslip_iterations = 0;
  }
  std::string error;
  std::unique_ptr<SimWorld> w = SimWorld::Create(spec, {}, &error);
  EXPECT_NE(w, nullptr) << error;
  if (w == nullptr) return -1.0;
  std::vector<SimRobotHal> hals = Hals(w.get());
  std::vector<std::array<double, hal::kJoints>> q;
  HoldFor(w.get(), &hals, &q, 1.0);  // settle
  const int trunk = w->index().robot[0].trunk_body;
  double mass = 0.0;
  for (int b = 0; b < w->model()->nbody; ++b) mass += w->model()->body_mass[b];
  w->data()->xfrc_applied[6 * trunk + 0] = 0.15 * mass * 9.81;
  HoldFor(w.get(), &hals, &q, 0.5);  // the PD posture takes the load
  auto feet_x = [&] {
    double x = 0.0;
    for (int f = 0; f < hal::kFeet; ++f) x += w->data()->site_xpos[3 * w->index().robot[0].foot_site[static_cast<size_t>(f)]] / hal::kFeet;
    return x;
  };
  const double x0 = feet_x();
  HoldFor(w.get(), &hals, &q, 3.0);
  RobotTruth t1;
  w->CalcRobotTruth(0, &t1);
  for (int f = 0; f < hal::kFeet; ++f) EXPECT_TRUE(t1.foot_contact[static_cast<size_t>(f)]);
  return std::abs(feet_x() - x0);
}

TEST(SimWorld, FeetDoNotCreepUnderASteadySideLoadInsideTheFrictionCone) {
  const double creep_scene = FootCreepUnderSideLoad(false);
  const double creep_soft = FootCreepUnderSideLoad(true);
  std::printf("foot creep over 3 s under 0.15 m g: scene model %.2f mm, MuJoCo's default contacts %.2f mm\n",
              1e3 * creep_scene, 1e3 * creep_soft);
  // The scene's model: under 1.5 mm in 3 s (what is left is the foot spheres rolling as the PD
  // posture yields); the soft model creeps tens of mm.
  EXPECT_LT(creep_scene, 1.5e-3);
  EXPECT_GT(creep_soft, 10.0 * creep_scene);
}

TEST(SimWorld, InvalidCommandIsRefusedAndThePreviousOneStays) {
  std::unique_ptr<SimWorld> w = MakeWorld("one-robot-flat");
  ASSERT_NE(w, nullptr);
  SimRobotHal hal(w.get(), 0);
  ASSERT_EQ(hal.Activate(), HalStatus::kOk);
  hal::RobotCommand c;
  c.joints[0].tau_ff = 3.0;
  ASSERT_EQ(hal.Write(c), HalStatus::kOk);
  ASSERT_EQ(w->StepPhysics(), SimStatus::kOk);
  c.joints[0].tau_ff = std::nan("");
  EXPECT_EQ(hal.Write(c), HalStatus::kInvalidCommand);
  hal::RobotCommand neg;
  neg.joints[5].kp = -1.0;
  EXPECT_EQ(hal.Write(neg), HalStatus::kInvalidCommand);
  ASSERT_EQ(w->StepPhysics(), SimStatus::kOk);
  EXPECT_DOUBLE_EQ(w->applied_torque(0)[0], 3.0);
  SimRobotHal bad(w.get(), 3);
  hal::RobotState s;
  EXPECT_EQ(bad.Read(&s), HalStatus::kInvalidRobot);
}

TEST(SimWorld, CommandLatencyDelaysTheCommandByTheConfiguredSteps) {
  SimParams p;
  p.command_latency_steps = 5;
  std::unique_ptr<SimWorld> w = MakeWorld("one-robot-flat", p);
  ASSERT_NE(w, nullptr);
  SimRobotHal hal(w.get(), 0);
  ASSERT_EQ(hal.Activate(), HalStatus::kOk);
  hal::RobotCommand c;
  c.joints[1].tau_ff = 7.0;
  ASSERT_EQ(hal.Write(c), HalStatus::kOk);
  for (int k = 0; k < 5; ++k) {
    ASSERT_EQ(w->StepPhysics(), SimStatus::kOk);
    EXPECT_EQ(w->applied_torque(0)[1], 0.0) << "step " << k;
  }
  ASSERT_EQ(w->StepPhysics(), SimStatus::kOk);
  EXPECT_DOUBLE_EQ(w->applied_torque(0)[1], 7.0);
}

TEST(SimWorld, WatchdogDampsWhenCommandsStop) {
  std::unique_ptr<SimWorld> w = MakeWorld("one-robot-flat");
  ASSERT_NE(w, nullptr);
  SimRobotHal hal(w.get(), 0);
  ASSERT_EQ(hal.Activate(), HalStatus::kOk);
  hal::RobotCommand c;
  c.joints[0].tau_ff = 2.0;
  ASSERT_EQ(hal.Write(c), HalStatus::kOk);
  for (int k = 0; k < 40; ++k) ASSERT_EQ(w->StepPhysics(), SimStatus::kOk);  // > 25 ms
  EXPECT_EQ(w->watchdog_trips(0), 1);
  EXPECT_NE(w->applied_torque(0)[0], 2.0);
}

TEST(SimWorld, SimStepDoesNotAllocate) {
  std::unique_ptr<SimWorld> w = MakeWorld("two-robots-flat-box");
  ASSERT_NE(w, nullptr);
  std::vector<SimRobotHal> hals = Hals(w.get());
  std::vector<std::array<double, hal::kJoints>> q;
  HoldFor(w.get(), &hals, &q, 0.05);
  const hal::RobotCommand c0 = HoldCommand(q[0]);
  const hal::RobotCommand c1 = HoldCommand(q[1]);
  hal::RobotState s;
  RobotTruth t;
  PayloadTruth pt;
  const std::int64_t steps_before = w->physics_steps();
  aclm::testing::AllocGuard guard;
  const HalStatus r0 = hals[0].Read(&s);
  const HalStatus w0 = hals[0].Write(c0);
  const HalStatus w1 = hals[1].Write(c1);
  const SimStatus st = w->StepControlPeriod();
  w->CalcRobotTruth(0, &t);
  w->CalcPayloadTruth(&pt);
  const std::int64_t allocations = guard.allocations();
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(r0, HalStatus::kOk);
  EXPECT_EQ(w0, HalStatus::kOk);
  EXPECT_EQ(w1, HalStatus::kOk);
  EXPECT_EQ(st, SimStatus::kOk);
  EXPECT_EQ(w->physics_steps(), steps_before + 2);  // the full period ran
  EXPECT_TRUE(t.grasped);
  EXPECT_GT(std::fabs(t.f_handle_W[2]), 1.0);         // the wrench was computed
  EXPECT_TRUE(aclm::testing::HooksInstalled());
}

TEST(SimWorld, GraspActivationMovesThePayloadLessThan1mm) {
  SimParams p;
  p.grasp_at_start = false;
  std::unique_ptr<SimWorld> w = MakeWorld("two-robots-flat-box", p);
  ASSERT_NE(w, nullptr);
  EXPECT_LT(w->initial_hand_error(), 1e-3);
  PayloadTruth before, after;
  w->CalcPayloadTruth(&before);
  for (int i = 0; i < w->robots(); ++i) ASSERT_EQ(w->ActivateGrasp(i), SimStatus::kOk);
  // The weld starts satisfied: every one of its constraint rows has zero violation.
  mj_forward(w->model(), w->data());
  int rows = 0;
  for (int r = 0; r < w->data()->nefc; ++r) {
    if (w->data()->efc_type[r] != mjCNSTR_EQUALITY) continue;
    EXPECT_LT(std::fabs(w->data()->efc_pos[r]), 1e-9) << "row " << r;
    ++rows;
  }
  EXPECT_EQ(rows, 6 * w->robots());
  std::vector<SimRobotHal> hals = Hals(w.get());
  std::vector<std::array<double, hal::kJoints>> q;
  HoldFor(w.get(), &hals, &q, 0.01);
  w->CalcPayloadTruth(&after);
  std::printf("payload moved %.3g mm in the 10 ms after activation\n",
              1e3 * Dist(before.p_W0, after.p_W0));
  EXPECT_LT(Dist(before.p_W0, after.p_W0), 1e-3);

  // Control: the same activation with the relative pose NOT written (identity) jumps.
  std::unique_ptr<SimWorld> w2 = MakeWorld("two-robots-flat-box", p);
  ASSERT_NE(w2, nullptr);
  w2->CalcPayloadTruth(&before);
  for (int i = 0; i < w2->robots(); ++i) {
    const int eq = w2->index().robot[static_cast<size_t>(i)].weld_eq;
    double* e = w2->model()->eq_data + mjNEQDATA * eq;
    for (int k = 0; k < 10; ++k) e[k] = 0.0;
    e[6] = 1.0;
    e[10] = 1.0;
    w2->model()->eq_active[eq] = 1;
  }
  for (int k = 0; k < 5; ++k) (void)w2->StepControlPeriod();  // the same 10 ms
  w2->CalcPayloadTruth(&after);
  EXPECT_GT(Dist(before.p_W0, after.p_W0), 1e-2);
}

TEST(SimWorld, HeldFiveKgPayloadDriftsLessThan2mmOver60s) {
  std::unique_ptr<SimWorld> w = MakeWorld("two-robots-flat-box", {}, 5.0);
  ASSERT_NE(w, nullptr);
  std::vector<SimRobotHal> hals = Hals(w.get());
  std::vector<std::array<double, hal::kJoints>> q;
  HoldFor(w.get(), &hals, &q, 1.0);  // settle
  PayloadTruth p0, p1;
  w->CalcPayloadTruth(&p0);
  const std::array<double, 3> g0 = PayloadInGripper(w.get(), 0);
  const std::array<double, 3> g1 = PayloadInGripper(w.get(), 1);
  HoldFor(w.get(), &hals, &q, 60.0);
  w->CalcPayloadTruth(&p1);
  std::printf("60 s hold, 5 kg: payload drift %.3g mm (world; dx dy dz %.3g %.3g %.3g mm), %.3g / %.3g mm (grippers)\n",
              1e3 * Dist(p0.p_W0, p1.p_W0), 1e3 * (p1.p_W0[0] - p0.p_W0[0]), 1e3 * (p1.p_W0[1] - p0.p_W0[1]), 1e3 * (p1.p_W0[2] - p0.p_W0[2]), 1e3 * Dist(g0, PayloadInGripper(w.get(), 0)),
              1e3 * Dist(g1, PayloadInGripper(w.get(), 1)));
  EXPECT_LT(Dist(p0.p_W0, p1.p_W0), 2e-3);                    // in the world
  EXPECT_LT(Dist(g0, PayloadInGripper(w.get(), 0)), 2e-3);    // in each gripper (weld slip)
  EXPECT_LT(Dist(g1, PayloadInGripper(w.get(), 1)), 2e-3);
  // The two welds carry the payload's weight: Σ f_ih (on the robots) ≈ m g downward.
  RobotTruth t0, t1;
  w->CalcRobotTruth(0, &t0);
  w->CalcRobotTruth(1, &t1);
  EXPECT_NEAR(t0.f_handle_W[2] + t1.f_handle_W[2], -5.0 * 9.81, 0.05 * 5.0 * 9.81);
  // Feet carry robots + payload.
  double fz = 0;
  for (const RobotTruth* t : {&t0, &t1}) {
    for (int f = 0; f < hal::kFeet; ++f) {
      EXPECT_TRUE(t->foot_contact[static_cast<size_t>(f)]);
      fz += t->f_foot_W[static_cast<size_t>(f)][2];
    }
  }
  EXPECT_NEAR(fz, (2 * 60.909 + 5.0) * 9.81, 0.03 * (2 * 60.909 + 5.0) * 9.81);
  // Clean release: the payload falls away from the grippers.
  for (int i = 0; i < w->robots(); ++i) ASSERT_EQ(w->ReleaseGrasp(i), SimStatus::kOk);
  EXPECT_FALSE(w->grasped(0));
  HoldFor(w.get(), &hals, &q, 0.2);
  PayloadTruth p2;
  w->CalcPayloadTruth(&p2);
  EXPECT_LT(p2.p_W0[2], p1.p_W0[2] - 0.1);
}

TEST(SimWorld, ContactOverflowBecomesAFault) {
  SceneSpec spec;
  ASSERT_TRUE(MakeBuiltinScene("one-robot-flat", &spec));
  spec.nconmax = 2;  // four feet on the ground need four
  std::string error;
  std::unique_ptr<SimWorld> w = SimWorld::Create(spec, {}, &error);
  ASSERT_NE(w, nullptr) << error;
  SimRobotHal hal(w.get(), 0);
  ASSERT_EQ(hal.Activate(), HalStatus::kOk);
  SimStatus first = SimStatus::kOk;
  for (int k = 0; k < 200 && first == SimStatus::kOk; ++k) first = w->StepControlPeriod();
  EXPECT_EQ(first, SimStatus::kContactOverflow);
  EXPECT_TRUE(w->faulted());
  EXPECT_EQ(hal.lifecycle(), hal::Lifecycle::kFault);
  hal::RobotState s;
  EXPECT_EQ(hal.Read(&s), HalStatus::kFault);
  EXPECT_EQ(hal.Write(hal::RobotCommand{}), HalStatus::kFault);
  EXPECT_EQ(hal.ResetFault(), HalStatus::kOk);
  EXPECT_EQ(hal.lifecycle(), hal::Lifecycle::kInactive);
}

// 10 s of lockstep with one WBC thread per robot (joint PD on noisy readings) and the
// stepper on the test thread; returns the hash of the whole state trace.
std::uint64_t LockstepTrace(std::uint64_t seed) {
  SimParams p;
  p.seed = seed;
  p.noise_q = 1e-3;
  p.noise_dq = 1e-2;
  p.noise_gyro = 1e-3;
  p.noise_accel = 1e-2;
  std::unique_ptr<SimWorld> w = MakeWorld("two-robots-flat-box", p);
  if (w == nullptr) return 0;
  const int periods = static_cast<int>(std::lround(10.0 / w->control_period()));
  std::vector<SimRobotHal> hals = Hals(w.get());
  std::vector<std::thread> threads;
  for (int i = 0; i < w->robots(); ++i) {
    threads.emplace_back([&, i] {
      SimRobotHal& h = hals[static_cast<size_t>(i)];
      (void)h.Activate();
      hal::RobotState s;
      (void)h.Read(&s);
      const std::array<double, hal::kJoints> q_hold = JointPositions(s);
      for (int k = 0; k < periods; ++k) {
        const std::uint32_t seen = h.tick();
        (void)h.Read(&s);
        hal::RobotCommand c = HoldCommand(q_hold);
        for (int j = 0; j < hal::kJoints; ++j) {
          // Use the noisy reading so that the noise stream shapes the run.
          c.joints[static_cast<size_t>(j)].tau_ff = -0.5 * s.joints[static_cast<size_t>(j)].dq;
        }
        (void)h.Write(c);
        (void)h.WaitForTick(seen);
      }
    });
  }
  std::uint64_t trace = 1469598103934665603ull;
  for (int k = 0; k < periods; ++k) {
    (void)w->WaitForAllCommands();
    (void)w->StepControlPeriod();
    trace = (trace ^ w->StateHash()) * 1099511628211ull;
  }
  for (std::thread& t : threads) t.join();
  EXPECT_FALSE(w->faulted());
  EXPECT_NEAR(w->time(), 10.0, 1e-9);
  return trace;
}

TEST(SimWorld, LockstepRunIsDeterministicForASeed) {
  const std::uint64_t a = LockstepTrace(42);
  const std::uint64_t b = LockstepTrace(42);
  const std::uint64_t c = LockstepTrace(43);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);  // the noise stream matters, so equality above is not vacuous
}

TEST(SimWorld, WritesTheSceneXmlThatMujocoLoads) {
  std::unique_ptr<SimWorld> w = MakeWorld("two-robots-flat-box");
  ASSERT_NE(w, nullptr);
  const char* bin = std::getenv("ACLM_BINARY_DIR");
  const std::string path = std::string(bin ? bin : ".") + "/sim_two_robots_box_scene.xml";
  std::string error;
  ASSERT_TRUE(w->WriteSceneXml(path, &error)) << error;
  char err[512];
  mjModel* m = mj_loadXML(path.c_str(), nullptr, err, sizeof(err));
  ASSERT_NE(m, nullptr) << err;
  EXPECT_EQ(m->nkey, 1);  // keyframe "init" = the initial state
  EXPECT_EQ(m->nq, w->model()->nq);
  mj_deleteModel(m);
}

}  // namespace
}  // namespace aclm::sim_hal
