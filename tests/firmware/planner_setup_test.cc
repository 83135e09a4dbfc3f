// Scenario → planner: the planner's height map equals the reference surface that the
// simulator is built from, scenarios that cannot be planned are refused naming why, and the
// default scenario's MPC run on the kinematic simulator reaches its goal.
#include "aclm/firmware/config/planner_setup.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>

#include "aclm/firmware/plan/plan_run.h"
#include "aclm/firmware/config/scene_setup.h"
#include "aclm/firmware/runtime/team_runtime.h"

namespace aclm::firmware {
namespace {

ConfigSearchPath Search() {
  const char* src = std::getenv("ACLM_SOURCE_DIR");
  EXPECT_NE(src, nullptr) << "run through ctest (ACLM_SOURCE_DIR)";
  return ConfigSearchPath({std::string(src != nullptr ? src : ".") + "/firmware/config"}, "");
}

// Every scenario's planner terrain against SurfaceHeight: exact at the cells, and within
// 1 mm between cells wherever the surface is continuous around the point.
TEST(PlannerSetup, HeightMapEqualsTheSimulatedGroundForEveryScenario) {
  const ConfigSearchPath search = Search();
  int checked = 0;
  for (const std::string& name : search.List("scenarios")) {
    const ResolvedScenario s = ResolveScenario(search, name);
    const auto extent = ScenarioExtent(s, 4.0);
    const TerrainGeometry geo = ExpandTerrain(s.terrain, extent);
    const auto t = MakePlannerTerrain(s.terrain, extent);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> ux(extent[0] + 0.1, extent[1] - 0.1), uy(extent[2] + 0.1, extent[3] - 0.1);
    const double res = t->resolution();
    for (int n = 0; n < 2000; ++n) {
      const double x = ux(rng), y = uy(rng);
      const double h = SurfaceHeight(geo, x, y);
      if (!std::isfinite(h)) continue;
      // Continuous around (x, y): the four cell corners agree with a plane through them.
      const double x0 = extent[0] + std::floor((x - extent[0]) / res) * res;
      const double y0 = extent[2] + std::floor((y - extent[2]) / res) * res;
      const double h00 = SurfaceHeight(geo, x0, y0), h10 = SurfaceHeight(geo, x0 + res, y0);
      const double h01 = SurfaceHeight(geo, x0, y0 + res), h11 = SurfaceHeight(geo, x0 + res, y0 + res);
      if (std::abs(h00 + h11 - h10 - h01) > 1e-6 || std::abs(h00 - h11) > 0.05) continue;
      EXPECT_NEAR(t->Height(x, y), h, 1e-3) << name << " at (" << x << ", " << y << ")";
      ++checked;
    }
    // At a cell centre the map holds the surface exactly.
    const int ix = t->nx() / 3, iy = t->ny() / 2;
    const double hc = SurfaceHeight(geo, extent[0] + ix * res, extent[2] + iy * res);
    if (std::isfinite(hc)) {
      EXPECT_DOUBLE_EQ(t->CellHeight(ix, iy), hc) << name;
    }
    EXPECT_EQ(t->obstacle_count(), static_cast<int>(s.terrain.obstacles.size())) << name;
    if (s.terrain.perceptive) {
      EXPECT_GT(t->region_count(), 0) << name;
    }
  }
  EXPECT_GT(checked, 10000);
}

TEST(PlannerSetup, SceneCarriesTheScenarioIntoThePlanner) {
  const ResolvedScenario s = ResolveScenario(Search(), "three-robots-flat-table");
  const PlannerScene p = MakePlannerScene(s, planning::SolverKind::kDistributed);
  EXPECT_EQ(p.setup.team.robots, 3);
  EXPECT_EQ(p.setup.nodes, 100);
  EXPECT_DOUBLE_EQ(p.setup.team.payload.mass, s.payload.mass);
  EXPECT_DOUBLE_EQ(p.setup.team.formation.robot_yaw_P[2], s.scenario.formation[2][3]);
  EXPECT_DOUBLE_EQ(p.setup.team.payload.handle_B[1].x(), s.payload.handles[1].offset[0]);
  EXPECT_NEAR(p.setup.team.payload.com_height, s.scenario.start_position[2], 1e-12);
  EXPECT_EQ(p.setup.admm.max_iterations, s.scenario.mpc.admm.max_iterations);
  EXPECT_NEAR(p.mpc_period, 1.0 / s.scenario.mpc.rate_hz, 1e-12);
  EXPECT_NEAR(p.goal.position.x(), s.scenario.waypoints.back().position[0], 1e-12);
  // `speed_ramp` reaches the reference: the goal is reached ramp seconds later.
  ResolvedScenario steps = s;
  steps.scenario.speed_ramp = 0.0;
  ResolvedScenario ramped = s;
  ramped.scenario.speed_ramp = 1.25;
  const PlannerScene p0 = MakePlannerScene(steps, planning::SolverKind::kDistributed);
  const PlannerScene p1 = MakePlannerScene(ramped, planning::SolverKind::kDistributed);
  EXPECT_NEAR(p1.setup.reference.end_time() - p0.setup.reference.end_time(), 1.25, 1e-12);
}

// The model / true split (issue 12 part 2): with a [model_error] the planner's payload is the
// modelled one and the simulator's scene the true one; without one both are the file's.
TEST(PlannerSetup, PlannerGetsTheModelledPayloadAndTheSceneTheTrueOne) {
  ResolvedScenario s = ResolveScenario(Search(), "two-robots-flat-box");
  const PlannerScene p0 = MakePlannerScene(s, planning::SolverKind::kDistributed);
  const sim_hal::SceneSpec spec0 = MakeSceneSpec(s, 0.001);
  EXPECT_EQ(p0.setup.team.payload.mass, s.payload.mass);
  EXPECT_EQ(spec0.payload.mass, s.payload.mass);
  s.scenario.model_error.payload_mass = 0.6;
  s.scenario.model_error.payload_inertia = -0.4;
  const PlannerScene p = MakePlannerScene(s, planning::SolverKind::kDistributed);
  const sim_hal::SceneSpec spec = MakeSceneSpec(s, 0.001);
  EXPECT_DOUBLE_EQ(p.setup.team.payload.mass, 1.6 * s.payload.mass);
  EXPECT_DOUBLE_EQ(p.setup.team.payload.inertia_B(0, 0), 0.6 * s.payload.inertia[0][0]);
  EXPECT_DOUBLE_EQ(p.setup.team.payload.inertia_B(2, 2), 0.6 * s.payload.inertia[2][2]);
  EXPECT_EQ(spec.payload.mass, s.payload.mass);                  // the simulator: true
  EXPECT_EQ(spec.payload.inertia[0], s.payload.inertia[0][0]);
  EXPECT_EQ(spec.payload.inertia[2], s.payload.inertia[2][2]);
}

// [wrench] mode reaches the robot subproblem's handle torque box (handle frame x, y, z):
// force shrinks every axis to ±kDisabledHandleTorque, torque_x only y and z; full leaves the
// tuning's box.
TEST(PlannerSetup, WrenchModeShrinksTheHandleTorqueBox) {
  ResolvedScenario s = ResolveScenario(Search(), "two-robots-flat-box");
  const planning::Vec3 full = MakePlannerScene(s, planning::SolverKind::kDistributed).setup.constraints.handle_torque_max;
  EXPECT_DOUBLE_EQ(full.x(), 15.0);
  EXPECT_DOUBLE_EQ(full.y(), 15.0);
  s.scenario.wrench_mode = HandleWrenchMode::kForce;
  const planning::Vec3 force = MakePlannerScene(s, planning::SolverKind::kDistributed).setup.constraints.handle_torque_max;
  EXPECT_DOUBLE_EQ(force.x(), kDisabledHandleTorque);
  EXPECT_DOUBLE_EQ(force.y(), kDisabledHandleTorque);
  EXPECT_DOUBLE_EQ(force.z(), std::min(full.z(), kDisabledHandleTorque));
  s.scenario.wrench_mode = HandleWrenchMode::kTorqueX;
  const planning::Vec3 tx = MakePlannerScene(s, planning::SolverKind::kDistributed).setup.constraints.handle_torque_max;
  EXPECT_DOUBLE_EQ(tx.x(), 15.0);
  EXPECT_DOUBLE_EQ(tx.y(), kDisabledHandleTorque);
  RunOptions o;
  o.wrench_mode = "sideways";
  EXPECT_THROW(ApplyPayloadOverrides(o, &s), ConfigError);
  o.wrench_mode = "full";
  ApplyPayloadOverrides(o, &s);
  EXPECT_EQ(s.scenario.wrench_mode, HandleWrenchMode::kFull);
}

// RunOptions' payload overrides (aclm run --payload-mass / --model-error-*): the true mass
// with its inertia scaled alike, the errors into [model_error]; out of range: refused naming
// the option.
TEST(PlannerSetup, PayloadOverridesSetTheTrueMassAndTheErrors) {
  ResolvedScenario s = ResolveScenario(Search(), "two-robots-flat-box");
  const double m0 = s.payload.mass, i0 = s.payload.inertia[1][1];
  RunOptions o;
  ApplyPayloadOverrides(o, &s);  // all NaN: nothing changes
  EXPECT_EQ(s.payload.mass, m0);
  EXPECT_EQ(s.scenario.model_error.payload_mass, 0.0);
  o.payload_mass = 2.0 * m0;
  o.model_error_mass = 0.3;
  o.model_error_inertia = 0.0;
  ApplyPayloadOverrides(o, &s);
  EXPECT_DOUBLE_EQ(s.payload.mass, 2.0 * m0);
  EXPECT_DOUBLE_EQ(s.payload.inertia[1][1], 2.0 * i0);
  EXPECT_DOUBLE_EQ(s.scenario.model_error.payload_mass, 0.3);
  EXPECT_DOUBLE_EQ(ModelledPayload(s).mass, 2.6 * m0);
  RunOptions bad;
  bad.model_error_mass = -0.95;
  try {
    ApplyPayloadOverrides(bad, &s);
    ADD_FAILURE() << "no error for --model-error-mass -0.95";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("--model-error-mass"), std::string::npos) << e.what();
  }
  RunOptions zero;
  zero.payload_mass = 0.0;
  EXPECT_THROW(ApplyPayloadOverrides(zero, &s), ConfigError);
}

TEST(PlannerSetup, RefusesWhatCannotBePlanned) {
  const ConfigSearchPath search = Search();
  ResolvedScenario s = ResolveScenario(search, "two-robots-flat-box");
  s.scenario.mpc.dt = 0.013;  // 77 nodes: not compiled
  try {
    (void)MakePlannerScene(s, planning::SolverKind::kDistributed);
    FAIL() << "77 nodes accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("77 nodes"), std::string::npos) << e.what();
  }
  const ResolvedScenario lone = ResolveScenario(search, "one-robot-flat");
  try {
    (void)MakePlannerScene(lone, planning::SolverKind::kDistributed);
    FAIL() << "a scenario without payload accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("payload"), std::string::npos) << e.what();
  }
}

// The scenario's [weights], [barrier] and [gait] tuning reaches the planner's set-up, and the
// friction coefficient and foothold mode still come from the robot and terrain files.
TEST(PlannerSetup, TuningTablesReachTheSetup) {
  ResolvedScenario s = ResolveScenario(Search(), "two-robots-flat-box");
  s.scenario.tuning.robot_weights.q_pos = planning::Vec3(11.0, 12.0, 13.0);
  s.scenario.tuning.payload_weights.r_wrench = 0.25;
  s.scenario.tuning.constraints.cbf_alpha = 3.5;
  s.scenario.tuning.constraints.formation.mu = 7.0;
  s.scenario.tuning.constraints.friction_coeff = 1.9;  // not a key: the files' value wins
  s.scenario.gait.swing_feedback_kz = 12.0;
  const PlannerScene p = MakePlannerScene(s, planning::SolverKind::kCentralized);
  EXPECT_EQ(p.setup.robot_weights.q_pos, planning::Vec3(11.0, 12.0, 13.0));
  EXPECT_EQ(p.setup.payload_weights.r_wrench, 0.25);
  EXPECT_EQ(p.setup.constraints.cbf_alpha, 3.5);
  EXPECT_EQ(p.setup.constraints.formation.mu, 7.0);
  EXPECT_EQ(p.setup.constraints.friction_coeff, std::min(s.robot.friction_coeff, s.terrain.friction_coeff));
  EXPECT_EQ(p.setup.constraints.perceptive, s.terrain.perceptive);
  EXPECT_EQ(p.setup.gait.swing_feedback_kz, 12.0);
}

// A changed weight changes the plan of both planners (the distributed one and the centralized
// baseline): 0.2 s on the kinematic simulator with the payload's position weight at 1/10.
TEST(PlannerSetup, ChangedWeightChangesBothPlanners) {
  const ResolvedScenario base = ResolveScenario(Search(), "two-robots-flat-box");
  ResolvedScenario tuned = base;
  tuned.scenario.tuning.payload_weights.q_pos *= 0.1;
  PlanRunOptions o;
  o.duration = 0.2;
  for (const planning::SolverKind solver : {planning::SolverKind::kDistributed, planning::SolverKind::kCentralized}) {
    SCOPED_TRACE(planning::ToString(solver));
    const PlanRunResult a = RunPlan(MakePlannerScene(base, solver), o);
    const PlanRunResult b = RunPlan(MakePlannerScene(tuned, solver), o);
    ASSERT_EQ(a.solves, 20);
    ASSERT_EQ(b.solves, 20);
    EXPECT_EQ(a.failures + b.failures, 0);
    std::printf("%s: max tracking %.9f m (default) vs %.9f m (q_pos / 10)\n", planning::ToString(solver),
                a.max_tracking_error, b.max_tracking_error);
    EXPECT_NE(a.max_tracking_error, b.max_tracking_error);
  }
}

// The closed-loop check on the default scenario (5 m, 2 × 1 ADMM, N = 100, 100 Hz,
// modelled latency): goal within 0.1 m and 5°.
TEST(PlanRun, DefaultScenarioReachesItsGoal) {
  const ResolvedScenario s = ResolveScenario(Search(), "two-robots-flat-box");
  const PlannerScene scene = MakePlannerScene(s, planning::SolverKind::kDistributed);
  PlanRunOptions o;
  const PlanRunResult r = RunPlan(scene, o);
  std::printf("goal error %.4f m, %.3f deg, max tracking %.3f m, within tol %.3f\n", r.goal_position_error,
              r.goal_yaw_error * 180.0 / M_PI, r.max_tracking_error, ResidualWithinTolerance(r, 0.5));
  EXPECT_LT(r.goal_position_error, 0.1);
  EXPECT_LT(r.goal_yaw_error, 5.0 * M_PI / 180.0);
  EXPECT_EQ(r.failures, 0);
  EXPECT_EQ(r.solves, static_cast<int>(std::lround(scene.duration / scene.mpc_period)));
}

}  // namespace
}  // namespace aclm::firmware
