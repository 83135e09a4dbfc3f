// The obstacle monitor (sim_hal/obstacle_monitor.h): its clearance of spheres, capsules and
// boxes to a vertical cylinder against hand-computed distances, a lower bound for cylinders;
// in a team scene the contact and the negative clearance of a robot standing in an obstacle,
// the positive clearance of the others, and no allocation in Observe / EndPeriod.
#include <cmath>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "aclm/sim_hal/obstacle_monitor.h"
#include "aclm/sim_hal/scene_builder.h"
#include "aclm/sim_hal/sim_world.h"
#include "aclm/testing/alloc_guard.h"

namespace aclm::sim_hal {
namespace {

// Geoms at known places; the obstacle is a cylinder of radius 0.5 about the origin.
constexpr const char* kGeoms = R"(<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <geom name="ball" type="sphere" size="0.1" pos="2 0 0.5"/>
    <geom name="rod" type="capsule" size="0.05" fromto="-1 1.5 0.3 1 1.5 0.3"/>
    <geom name="crate" type="box" size="0.5 0.2 0.1" pos="0 -2 0.2" euler="0 0 0.5235987755982988"/>
    <geom name="inside" type="box" size="1 1 0.1" pos="0.2 0.1 0.1"/>
    <geom name="drum" type="cylinder" size="0.2 0.3" pos="-2 0 0.3" euler="1.5707963267948966 0 0"/>
    <geom name="cap" type="cylinder" size="0.2 0.3" pos="0 2.5 0.3" euler="1.5707963267948966 0 0"/>
  </worldbody>
</mujoco>)";

TEST(ObstacleMonitor, ClearanceOfEachGeomTypeToACylinder) {
  std::string error;
  mjModel* m = CompileXml(kGeoms, &error);
  ASSERT_NE(m, nullptr) << error;
  mjData* d = mj_makeData(m);
  mj_forward(m, d);
  auto clearance = [&](const char* name) {
    return ObstacleMonitor::GeomClearance(m, d, mj_name2id(m, mjOBJ_GEOM, name), 0.0, 0.0, 0.5);
  };
  EXPECT_NEAR(clearance("ball"), 2.0 - 0.1 - 0.5, 1e-12);
  EXPECT_NEAR(clearance("rod"), 1.5 - 0.05 - 0.5, 1e-12);  // the segment passes over x = 0
  // The box, yawed 30° about its centre (0, −2): in its frame the origin is at (2 sin 30°,
  // 2 cos 30°) = (1, 1.73), beyond both half-sizes (0.5, 0.2), so the nearest point is the
  // corner (0.5, 0.2); that corner in the world, by hand:
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  const double cx = 0.5 * c - 0.2 * s, cy = -2.0 + 0.5 * s + 0.2 * c;
  EXPECT_NEAR(clearance("crate"), std::hypot(cx, cy) - 0.5, 1e-12);
  EXPECT_NEAR(clearance("inside"), -0.5, 1e-12);  // the axis inside the footprint
  // A cylinder lying along y at x = −2: the exact clearance is 2 − 0.2 − 0.5; the capsule
  // around it gives the same here (the nearest point is on its round side).
  EXPECT_NEAR(clearance("drum"), 2.0 - 0.2 - 0.5, 1e-12);
  // The same cylinder seen from its flat cap, 2.5 − 0.3 m away: exact through the bounding
  // box (the capsule alone would read 0.2 m less).
  EXPECT_NEAR(clearance("cap"), 2.5 - 0.3 - 0.5, 1e-12);
  mj_deleteData(d);
  mj_deleteModel(m);
}

TEST(ObstacleMonitor, SeesTheContactOfARobotStandingInAnObstacle) {
  SceneSpec spec;
  ASSERT_TRUE(MakeBuiltinScene("two-robots-flat-box", &spec));
  SimParams params;
  std::string error;
  std::unique_ptr<SimWorld> probe = SimWorld::Create(spec, params, &error);
  ASSERT_NE(probe, nullptr) << error;
  sim_hal::RobotTruth t0;
  probe->CalcRobotTruth(0, &t0);
  // Obstacle 0 around robot 0's trunk; obstacle 1 far from everything.
  spec.terrain.cylinders.push_back({t0.p_WB[0], t0.p_WB[1], 0.1, 1.0});
  spec.terrain.cylinders.push_back({20.0, 20.0, 0.5, 1.0});
  std::unique_ptr<SimWorld> w = SimWorld::Create(spec, params, &error);
  ASSERT_NE(w, nullptr) << error;
  ObstacleMonitor mon;
  ASSERT_TRUE(mon.Build(w->model(), w->index(), 100, &error)) << error;
  ASSERT_EQ(mon.obstacles(), 2);
  ASSERT_EQ(mon.bodies(), 3);  // two robots and the payload
  w->SetStepObserver([](void* ctx, const mjModel* m, const mjData* d) { static_cast<ObstacleMonitor*>(ctx)->Observe(m, d); },
                     &mon);
  aclm::testing::AllocGuard guard;
  for (int k = 0; k < 10; ++k) {
    (void)w->StepControlPeriod();
    mon.EndPeriod(w->time());
  }
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_EQ(mon.steps(), 20);
  EXPECT_LE(mon.clearance(0, 0).min, -0.099);  // the trunk box holds the axis: −radius
  EXPECT_GT(mon.contact_steps(0), 0);
  EXPECT_TRUE(std::isfinite(mon.first_contact_t(0)));
  EXPECT_EQ(mon.contact_steps(2), 0);  // the payload does not reach it
  for (int b = 0; b < 3; ++b) EXPECT_GT(mon.clearance(b, 1).min, 20.0) << b;
  ASSERT_EQ(mon.series_t().size(), 10u);
  EXPECT_LE(mon.series_robots().back(), -0.099);
  EXPECT_GT(mon.series_payload().back(), 0.0);
}

}  // namespace
}  // namespace aclm::sim_hal
