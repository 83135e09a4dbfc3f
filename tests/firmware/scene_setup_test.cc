// Scenario files → simulator scene: the planner's reference surface (SurfaceHeight of the
// expanded terrain) and the simulated ground agree, and robots stand where the formation
// says.
#include "aclm/firmware/config/scene_setup.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>
#include <cstdlib>
#include <cstring>

#include "aclm/sim_hal/mujoco_handlers.h"
#include "aclm/sim_hal/scene_builder.h"

namespace aclm::firmware {
namespace {

ConfigSearchPath Search() {
  const char* src = std::getenv("ACLM_SOURCE_DIR");
  EXPECT_NE(src, nullptr) << "run through ctest (ACLM_SOURCE_DIR)";
  return ConfigSearchPath({std::string(src != nullptr ? src : ".") + "/firmware/config"}, "");
}

struct Compiled {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  ~Compiled() {
    if (d) mj_deleteData(d);
    if (m) mj_deleteModel(m);
  }
};

void Compile(const sim_hal::SceneSpec& spec, Compiled* c) {
  std::string xml, error;
  ASSERT_TRUE(sim_hal::BuildSceneXml(spec, nullptr, 0, &xml, &error)) << error;
  c->m = sim_hal::CompileXml(xml, &error);
  ASSERT_NE(c->m, nullptr) << error;
  c->d = mj_makeData(c->m);
  mj_forward(c->m, c->d);
}

TEST(SceneSetup, GroundMatchesPlannerSurfaceForEveryScenario) {
  const ConfigSearchPath search = Search();
  for (const std::string& name : search.List("scenarios")) {
    SCOPED_TRACE(name);
    const ResolvedScenario s = ResolveScenario(search, name);
    const sim_hal::SceneSpec spec = MakeSceneSpec(s, 0.001);
    Compiled c;
    ASSERT_NO_FATAL_FAILURE(Compile(spec, &c));
    const TerrainGeometry geo = ExpandTerrain(s.terrain, ScenarioExtent(s, 4.0));
    const auto ext = ScenarioExtent(s, 2.0);
    int compared = 0, mismatched = 0;
    // An irrational-ish step keeps samples off box edges.
    for (double x = ext[0] + 0.013; x < ext[1]; x += 0.2731) {
      for (double y = ext[2] + 0.017; y < ext[3]; y += 0.3117) {
        const mjtNum from[3] = {x, y, 5.0};
        const mjtNum down[3] = {0.0, 0.0, -1.0};
        int geom = -1;
        const mjtNum dist = mj_ray(c.m, c.d, from, down, nullptr, 1, -1, &geom);
        if (geom < 0) continue;
        const char* gname = mj_id2name(c.m, mjOBJ_GEOM, geom);
        if (gname == nullptr || (std::strncmp(gname, "terrain_box", 11) != 0 &&
                                 std::strcmp(gname, "floor") != 0)) {
          continue;  // a robot, the payload or an obstacle is in the way
        }
        const double sim_z = 5.0 - dist;
        const double ref_z = SurfaceHeight(geo, x, y);
        ++compared;
        if (std::abs(sim_z - ref_z) > 1e-6) {
          ++mismatched;
          ADD_FAILURE() << "at (" << x << ", " << y << "): sim " << sim_z << " vs reference "
                        << ref_z << " (" << gname << ")";
          if (mismatched > 5) return;
        }
      }
    }
    EXPECT_GT(compared, 100);
  }
}

TEST(SceneSetup, RobotsStandAtTheFormation) {
  const ConfigSearchPath search = Search();
  const ResolvedScenario s = ResolveScenario(search, "two-robots-flat-box");
  const sim_hal::SceneSpec spec = MakeSceneSpec(s, 0.001);
  ASSERT_EQ(spec.robots.size(), 2u);
  EXPECT_NEAR(spec.grasp_standoff, 0.74, 1e-3);
  // The trunk is placed so the stand-pose CoM lands on the formation point.
  const Vec3 com = StandComInTrunk(spec.robot_model_path);
  for (int i = 0; i < 2; ++i) {
    const auto& p = spec.robots[static_cast<std::size_t>(i)];
    const auto& f = s.scenario.formation[static_cast<std::size_t>(i)];
    const double cx = p.x + std::cos(p.yaw) * com[0] - std::sin(p.yaw) * com[1];
    const double cy = p.y + std::sin(p.yaw) * com[0] + std::cos(p.yaw) * com[1];
    EXPECT_NEAR(cx, s.scenario.start_position[0] + f[0], 1e-9);
    EXPECT_NEAR(cy, s.scenario.start_position[1] + f[1], 1e-9);
  }
  EXPECT_NEAR(com[0], 0.0378, 0.01);  // the arm puts the CoM ahead of the trunk origin
}

TEST(SceneSetup, SlopeRisesAlongPlusX) {
  TerrainConfig t;
  TerrainPrimitive p;
  p.type = "slope";
  p.center = {1.0, 0.0, 0.0};
  p.size = {2.0, 2.0, 0.0};
  p.angle = 0.1;
  t.primitives.push_back(p);
  const TerrainGeometry g = ExpandTerrain(t, {-5, 5, -5, 5});
  EXPECT_NEAR(SurfaceHeight(g, 1.5, 0.0), 0.5 * std::tan(0.1), 1e-9);
  EXPECT_NEAR(SurfaceHeight(g, 2.9, 0.0), 1.9 * std::tan(0.1), 1e-9);
  EXPECT_NEAR(SurfaceHeight(g, 0.5, 0.0), 0.0, 1e-12);  // before the ramp: the floor
}

TEST(SceneSetup, GapIsAHoleBetweenGroundBoxes) {
  TerrainConfig t;
  TerrainPrimitive p;
  p.type = "gap";
  p.center = {2.0, 0.0, 0.0};
  p.size = {0.2, 10.0, 0.3};
  t.primitives.push_back(p);
  const TerrainGeometry g = ExpandTerrain(t, {-5, 5, -5, 5});
  EXPECT_NEAR(SurfaceHeight(g, 2.0, 0.0), -0.3, 1e-12);
  EXPECT_NEAR(SurfaceHeight(g, 1.85, 0.0), 0.0, 1e-12);
  EXPECT_NEAR(SurfaceHeight(g, 2.15, 1.0), 0.0, 1e-12);
}

}  // namespace
}  // namespace aclm::firmware
