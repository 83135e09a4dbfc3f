// Scenario → planner: the planner's height map equals the reference surface that the
// simulator is built from, scenarios that cannot be planned are refused naming why, and the
// default scenario's MPC run on the kinematic simulator reaches its goal.
#include "aclm/firmware/config/planner_setup.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>

#include "aclm/firmware/plan_run.h"
#include "aclm/firmware/config/scene_setup.h"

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
  EXPECT_EQ(p.setup.admm.max_iterations, s.scenario.mpc.admm_iterations);
  EXPECT_NEAR(p.mpc_period, 1.0 / s.scenario.mpc.rate_hz, 1e-12);
  EXPECT_NEAR(p.goal.position.x(), s.scenario.waypoints.back().position[0], 1e-12);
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
