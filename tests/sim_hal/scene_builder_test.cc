// Scene generation: 1..8 robots with unique prefixed names and exactly the single-robot
// actuators and sensors per robot; every built-in scene compiles; the nominal grasp keeps
// margin to the arm's joint limits and full extension.
#include <cmath>
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include "aclm/sim_hal/scene_builder.h"

namespace aclm::sim_hal {
namespace {

struct Compiled {
  mjModel* m = nullptr;
  ~Compiled() {
    if (m) mj_deleteModel(m);
  }
};

SceneSpec FlatBoxSpec(int robots) {
  SceneSpec s;
  s.name = "test-" + std::to_string(robots);
  s.payload = DefaultPayload(PayloadKind::kFrame);
  s.payload.handles.resize(static_cast<size_t>(robots));
  s.terrain = DefaultTerrain(TerrainKind::kFlat);
  s.robots = PlaceRobotsAtHandles(s.payload, s.grasp_standoff);
  return s;
}

TEST(SceneBuilder, OneToEightRobotsHaveUniqueNamesAndSingleRobotCounts) {
  char err[512];
  mjModel* single = mj_loadXML(DefaultRobotModelPath().c_str(), nullptr, err, sizeof(err));
  ASSERT_NE(single, nullptr) << err;
  for (int r = 1; r <= 8; ++r) {
    const SceneSpec spec = FlatBoxSpec(r);
    std::string xml, error;
    ASSERT_TRUE(BuildSceneXml(spec, nullptr, 0, &xml, &error)) << error;
    Compiled c;
    c.m = CompileXml(xml, &error);
    ASSERT_NE(c.m, nullptr) << error;
    const mjModel* m = c.m;
    EXPECT_EQ(m->nu, r * single->nu) << r;
    EXPECT_EQ(m->nsensor, r * single->nsensor) << r;
    EXPECT_EQ(m->nsensordata, r * single->nsensordata) << r;
    EXPECT_EQ(m->nq, r * single->nq + 7) << r;  // + the payload's free joint
    EXPECT_EQ(m->nv, r * single->nv + 6) << r;
    EXPECT_EQ(m->neq, r) << r;  // one grasp weld per robot
    EXPECT_EQ(m->nkey, 0);
    // Every name unique per object type, every robot element prefixed r<i>/.
    const mjtObj types[] = {mjOBJ_BODY, mjOBJ_JOINT, mjOBJ_ACTUATOR, mjOBJ_SITE, mjOBJ_SENSOR,
                            mjOBJ_GEOM};
    const int counts[] = {m->nbody, m->njnt, m->nu, m->nsite, m->nsensor, m->ngeom};
    for (int t = 0; t < 6; ++t) {
      std::set<std::string> seen;
      for (int id = 0; id < counts[t]; ++id) {
        const char* n = mj_id2name(m, types[t], id);
        if (n == nullptr) continue;
        EXPECT_TRUE(seen.insert(n).second) << "duplicate name " << n;
      }
    }
    for (int a = 0; a < m->nu; ++a) {
      const std::string n = mj_id2name(m, mjOBJ_ACTUATOR, a);
      const int i = a / single->nu;
      EXPECT_EQ(n, "r" + std::to_string(i) + "/" + mj_id2name(single, mjOBJ_ACTUATOR, a % single->nu));
      // Same torque limit as the single-robot model.
      EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * a + 1],
                       single->actuator_ctrlrange[2 * (a % single->nu) + 1]);
    }
    for (int s = 0; s < m->nsensor; ++s) {
      EXPECT_EQ(m->sensor_type[s], single->sensor_type[s % single->nsensor]);
    }
    SceneIndex index;
    ASSERT_TRUE(IndexScene(m, spec, &index, &error)) << error;
    EXPECT_EQ(index.robots, r);
    // Sizes scale with the team: nconmax ≥ 40 per robot.
    EXPECT_GE(m->nconmax, 40 * r);
    EXPECT_GE(m->njmax, 6 * m->nconmax);
  }
  mj_deleteModel(single);
}

TEST(SceneBuilder, EveryBuiltinSceneCompilesAndPlacesTheArmsAtTheHandles) {
  for (const std::string& name : BuiltinSceneNames()) {
    SceneSpec spec;
    ASSERT_TRUE(MakeBuiltinScene(name, &spec)) << name;
    std::string xml, error;
    ASSERT_TRUE(BuildSceneXml(spec, nullptr, 0, &xml, &error)) << name << ": " << error;
    Compiled c;
    c.m = CompileXml(xml, &error);
    ASSERT_NE(c.m, nullptr) << name << ": " << error;
    SceneIndex index;
    ASSERT_TRUE(IndexScene(c.m, spec, &index, &error)) << error;
    mjData* d = mj_makeData(c.m);
    const double hand_err = SetInitialState(c.m, spec, index, d);
    EXPECT_LT(hand_err, 1e-3) << name << ": nominal grasp not reachable";
    // Nothing starts in penetration deeper than 1 cm (robots on the terrain, not in it).
    for (int k = 0; k < d->ncon; ++k) EXPECT_GT(d->contact[k].dist, -0.01) << name;
    mj_deleteData(d);
  }
  SceneSpec unknown;
  EXPECT_FALSE(MakeBuiltinScene("no-such-scene", &unknown));
}

TEST(SceneBuilder, NominalBoxGraspKeepsMarginToLimitsAndReach) {
  SceneSpec spec;
  ASSERT_TRUE(MakeBuiltinScene("two-robots-flat-box", &spec));
  std::string xml, error;
  ASSERT_TRUE(BuildSceneXml(spec, nullptr, 0, &xml, &error)) << error;
  Compiled c;
  c.m = CompileXml(xml, &error);
  ASSERT_NE(c.m, nullptr) << error;
  SceneIndex index;
  ASSERT_TRUE(IndexScene(c.m, spec, &index, &error)) << error;
  mjData* d = mj_makeData(c.m);
  ASSERT_LT(SetInitialState(c.m, spec, index, d), 1e-3);
  for (int i = 0; i < index.robots; ++i) {
    const RobotIndex& ri = index.robot[static_cast<size_t>(i)];
    for (int j = 0; j < 6; ++j) {
      const int jn = hal::ArmJoint(j);
      const int jid = c.m->actuator_trnid[2 * ri.actuator[static_cast<size_t>(jn)]];
      const double q = d->qpos[ri.qpos_adr[static_cast<size_t>(jn)]];
      const double lo = c.m->jnt_range[2 * jid], hi = c.m->jnt_range[2 * jid + 1];
      // ≥ 0.15 rad from each limit (arm_3 = 0 is full extension of the elbow).
      EXPECT_GT(q - lo, 0.15) << "robot " << i << " arm_" << j + 1;
      EXPECT_GT(hi - q, 0.15) << "robot " << i << " arm_" << j + 1;
    }
    // Shoulder (arm_2 axis) to hand distance at most 85 % of the straight-arm reach.
    const int shoulder = mj_name2id(c.m, mjOBJ_BODY, ("r" + std::to_string(i) + "/arm_link2").c_str());
    const double* ps = d->xpos + 3 * shoulder;
    const double* ph = d->site_xpos + 3 * ri.hand_site;
    const double dist = std::sqrt((ps[0] - ph[0]) * (ps[0] - ph[0]) +
                                  (ps[1] - ph[1]) * (ps[1] - ph[1]) +
                                  (ps[2] - ph[2]) * (ps[2] - ph[2]));
    const double reach = 0.35 + std::hypot(0.218 + 0.07, 0.057) + 0.0492 + 0.051 + 0.1;
    EXPECT_LT(dist, 0.85 * reach) << "robot " << i;
  }
  mj_deleteData(d);
}

TEST(SceneBuilder, BadSpecsNameTheField) {
  SceneSpec s;
  ASSERT_TRUE(MakeBuiltinScene("two-robots-flat-box", &s));
  std::string xml, error;
  SceneSpec no_robots = s;
  no_robots.robots.clear();
  EXPECT_FALSE(BuildSceneXml(no_robots, nullptr, 0, &xml, &error));
  EXPECT_NE(error.find("robots"), std::string::npos) << error;
  SceneSpec bad_handles = s;
  bad_handles.payload.handles.pop_back();
  EXPECT_FALSE(BuildSceneXml(bad_handles, nullptr, 0, &xml, &error));
  EXPECT_NE(error.find("handles"), std::string::npos) << error;
  SceneSpec bad_dt = s;
  bad_dt.physics_dt = 0.05;
  EXPECT_FALSE(BuildSceneXml(bad_dt, nullptr, 0, &xml, &error));
  EXPECT_NE(error.find("physics_dt"), std::string::npos) << error;
  SceneSpec bad_mass = s;
  bad_mass.payload.mass = -1;
  EXPECT_FALSE(BuildSceneXml(bad_mass, nullptr, 0, &xml, &error));
  EXPECT_NE(error.find("payload.mass"), std::string::npos) << error;
  SceneSpec bad_path = s;
  bad_path.robot_model_path = "no/such/file.xml";
  EXPECT_FALSE(BuildSceneXml(bad_path, nullptr, 0, &xml, &error));
  EXPECT_NE(error.find("no/such/file.xml"), std::string::npos) << error;
}

}  // namespace
}  // namespace aclm::sim_hal
