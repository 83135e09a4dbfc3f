// The robot MJCF (sim_hal/models/b1_z1.xml) against the numbers in FACTS.md.
#include <cmath>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include "aclm/hal/types.h"
#include "aclm/sim_hal/scene_builder.h"

namespace aclm::sim_hal {
namespace {

class RobotModelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char err[512] = {0};
    m_ = mj_loadXML(DefaultRobotModelPath().c_str(), nullptr, err, sizeof(err));
    ASSERT_NE(m_, nullptr) << DefaultRobotModelPath() << ": " << err;
    d_ = mj_makeData(m_);
  }
  void TearDown() override {
    if (d_) mj_deleteData(d_);
    if (m_) mj_deleteModel(m_);
  }
  int Body(const char* n) const { return mj_name2id(m_, mjOBJ_BODY, n); }
  int Joint(const char* n) const { return mj_name2id(m_, mjOBJ_JOINT, n); }
  mjModel* m_ = nullptr;
  mjData* d_ = nullptr;
};

TEST_F(RobotModelTest, DimensionsAndNamesFollowHalJointOrder) {
  EXPECT_EQ(m_->nq, 7 + hal::kJoints);
  EXPECT_EQ(m_->nv, 6 + hal::kJoints);
  EXPECT_EQ(m_->nu, hal::kJoints);
  const int root = Joint("root");
  ASSERT_GE(root, 0);
  EXPECT_EQ(m_->jnt_type[root], mjJNT_FREE);
  EXPECT_EQ(m_->jnt_bodyid[root], Body("trunk"));
  for (int j = 0; j < hal::kJoints; ++j) {
    const char* name = hal::kJointNames[static_cast<size_t>(j)];
    const int jid = Joint(name);
    ASSERT_GE(jid, 0) << name;
    EXPECT_EQ(m_->jnt_type[jid], mjJNT_HINGE) << name;
    EXPECT_EQ(m_->jnt_qposadr[jid], 7 + j) << name;
    EXPECT_EQ(m_->jnt_dofadr[jid], 6 + j) << name;
    EXPECT_EQ(m_->jnt_limited[jid], 1) << name;
    EXPECT_GT(m_->dof_armature[m_->jnt_dofadr[jid]], 0.0) << name;
    const int a = mj_name2id(m_, mjOBJ_ACTUATOR, name);
    EXPECT_EQ(a, j) << name;  // actuators in joint order
    EXPECT_EQ(m_->actuator_trntype[a], mjTRN_JOINT);
    EXPECT_EQ(m_->actuator_trnid[2 * a], jid);
    EXPECT_DOUBLE_EQ(m_->actuator_gear[6 * a], 1.0);
    EXPECT_EQ(m_->actuator_ctrllimited[a], 1);
    EXPECT_EQ(m_->actuator_forcelimited[a], 1);
  }
  for (const char* s : {"lf_foot", "rf_foot", "lh_foot", "rh_foot", "hand", "imu"}) {
    EXPECT_GE(mj_name2id(m_, mjOBJ_SITE, s), 0) << s;
  }
  const int q = mj_name2id(m_, mjOBJ_SENSOR, "imu_quat");
  const int g = mj_name2id(m_, mjOBJ_SENSOR, "imu_gyro");
  const int acc = mj_name2id(m_, mjOBJ_SENSOR, "imu_acc");
  ASSERT_GE(q, 0);
  ASSERT_GE(g, 0);
  ASSERT_GE(acc, 0);
  EXPECT_EQ(m_->sensor_type[q], mjSENS_FRAMEQUAT);
  EXPECT_EQ(m_->sensor_type[g], mjSENS_GYRO);
  EXPECT_EQ(m_->sensor_type[acc], mjSENS_ACCELEROMETER);
  EXPECT_GE(mj_name2id(m_, mjOBJ_KEY, "stand"), 0);
}

TEST_F(RobotModelTest, MassesMatchFacts) {
  double total = 0;
  for (int b = 1; b < m_->nbody; ++b) total += m_->body_mass[b];
  EXPECT_NEAR(total, 60.91, 0.01);  // B1 55.689 + Z1 with gripper
  EXPECT_NEAR(m_->body_mass[Body("trunk")], 25.0, 1e-9);
  const char* legs[] = {"lf", "rf", "lh", "rh"};
  double b1 = m_->body_mass[Body("trunk")];
  for (const char* l : legs) {
    const std::string p(l);
    EXPECT_NEAR(m_->body_mass[Body((p + "_hip").c_str())], 2.1, 1e-9);
    EXPECT_NEAR(m_->body_mass[Body((p + "_thigh").c_str())], 3.934, 1e-9);
    EXPECT_NEAR(m_->body_mass[Body((p + "_calf").c_str())], 0.857, 1e-9);
    EXPECT_NEAR(m_->body_mass[Body((p + "_foot").c_str())], 0.05, 1e-9);
    for (const char* part : {"_hip", "_thigh", "_calf", "_foot", "_hip_rotor", "_thigh_rotor",
                             "_calf_rotor"}) {
      b1 += m_->body_mass[Body((p + part).c_str())];
    }
  }
  EXPECT_NEAR(b1, 55.689, 0.01);
  const double z1[] = {0.472, 0.673, 1.191, 0.839, 0.564, 0.389, 0.289};
  const char* z1_bodies[] = {"arm_base", "arm_link1", "arm_link2", "arm_link3",
                             "arm_link4", "arm_link5", "arm_link6"};
  for (int k = 0; k < 7; ++k) EXPECT_NEAR(m_->body_mass[Body(z1_bodies[k])], z1[k], 1e-3);
  EXPECT_NEAR(m_->body_mass[Body("gripper_stator")], 0.526, 1e-3);
  EXPECT_NEAR(m_->body_mass[Body("gripper_mover")], 0.276, 1e-3);
}

TEST_F(RobotModelTest, LengthsMatchFacts) {
  const double tol = 1e-9;
  const struct { const char* leg; double sx, sy; } legs[] = {
      {"lf", 1, 1}, {"rf", 1, -1}, {"lh", -1, 1}, {"rh", -1, -1}};
  for (const auto& l : legs) {
    const std::string p(l.leg);
    const double* hip = m_->body_pos + 3 * Body((p + "_hip").c_str());
    EXPECT_NEAR(hip[0], l.sx * 0.3455, tol);
    EXPECT_NEAR(hip[1], l.sy * 0.072, tol);
    EXPECT_NEAR(hip[2], 0.0, tol);
    const double* thigh = m_->body_pos + 3 * Body((p + "_thigh").c_str());
    EXPECT_NEAR(thigh[1], l.sy * 0.12675, tol);
    EXPECT_NEAR(m_->body_pos[3 * Body((p + "_calf").c_str()) + 2], -0.35, tol);
    EXPECT_NEAR(m_->body_pos[3 * Body((p + "_foot").c_str()) + 2], -0.35, tol);
    const int fg = mj_name2id(m_, mjOBJ_GEOM, (p + "_foot").c_str());
    ASSERT_GE(fg, 0);
    EXPECT_NEAR(m_->geom_size[3 * fg], 0.04, tol);
  }
  const int trunk_geom = mj_name2id(m_, mjOBJ_GEOM, "trunk");
  EXPECT_NEAR(2 * m_->geom_size[3 * trunk_geom + 0], 0.647, tol);
  EXPECT_NEAR(2 * m_->geom_size[3 * trunk_geom + 1], 0.30, tol);
  EXPECT_NEAR(2 * m_->geom_size[3 * trunk_geom + 2], 0.15, tol);
  const double* base = m_->body_pos + 3 * Body("arm_base");
  EXPECT_NEAR(base[0], 0.3455, tol);
  EXPECT_NEAR(base[1], 0.0, tol);
  EXPECT_NEAR(base[2], 0.085, tol);
  EXPECT_NEAR(m_->body_pos[3 * Body("arm_link1") + 2], 0.0585, tol);
  EXPECT_NEAR(m_->body_pos[3 * Body("arm_link2") + 2], 0.045, tol);
  EXPECT_NEAR(m_->body_pos[3 * Body("arm_link3") + 0], -0.35, tol);
  EXPECT_NEAR(m_->body_pos[3 * Body("arm_link4") + 0], 0.218, tol);
  EXPECT_NEAR(m_->body_pos[3 * Body("arm_link4") + 2], 0.057, tol);
  EXPECT_NEAR(m_->body_pos[3 * Body("arm_link5") + 0], 0.07, tol);
  EXPECT_NEAR(m_->body_pos[3 * Body("arm_link6") + 0], 0.0492, tol);
}

TEST_F(RobotModelTest, JointAndTorqueLimitsMatchFacts) {
  const double deg = M_PI / 180.0;
  struct Lim { const char* j; double lo, hi, tau; };
  const Lim lims[] = {
      {"lf_hip", -0.75, 0.75, 91.0},   {"rh_hip", -0.75, 0.75, 91.0},
      {"lf_thigh", -1.0, 3.5, 93.3},   {"rh_thigh", -1.0, 3.5, 93.3},
      {"lf_calf", -2.6, -0.6, 140.0},  {"rh_calf", -2.6, -0.6, 140.0},
      {"arm_1", -150 * deg, 150 * deg, 30.0}, {"arm_2", 0.0, 170 * deg, 60.0},
      {"arm_3", -165 * deg, 0.0, 30.0},       {"arm_4", -87 * deg, 87 * deg, 30.0},
      {"arm_5", -77 * deg, 77 * deg, 30.0},   {"arm_6", -160 * deg, 160 * deg, 30.0},
      {"gripper", -90 * deg, 0.0, 30.0}};
  for (const Lim& l : lims) {
    const int j = Joint(l.j);
    ASSERT_GE(j, 0) << l.j;
    EXPECT_NEAR(m_->jnt_range[2 * j], l.lo, 1e-6) << l.j;
    EXPECT_NEAR(m_->jnt_range[2 * j + 1], l.hi, 1e-6) << l.j;
    const int a = mj_name2id(m_, mjOBJ_ACTUATOR, l.j);
    EXPECT_NEAR(m_->actuator_ctrlrange[2 * a], -l.tau, 1e-9) << l.j;
    EXPECT_NEAR(m_->actuator_ctrlrange[2 * a + 1], l.tau, 1e-9) << l.j;
    EXPECT_NEAR(m_->actuator_forcerange[2 * a + 1], l.tau, 1e-9) << l.j;
  }
}

TEST_F(RobotModelTest, StandKeyframeHasNominalComHeightAndFeet) {
  const int key = mj_name2id(m_, mjOBJ_KEY, "stand");
  ASSERT_GE(key, 0);
  mju_copy(d_->qpos, m_->key_qpos + key * m_->nq, m_->nq);
  mj_forward(m_, d_);
  const int trunk = Body("trunk");
  EXPECT_NEAR(d_->subtree_com[3 * trunk + 2], 0.4877, 0.002);  // FACTS.md CoM height
  const struct { const char* s; double x, y; } feet[] = {
      {"lf_foot", 0.3455, 0.19875}, {"rf_foot", 0.3455, -0.19875},
      {"lh_foot", -0.3455, 0.19875}, {"rh_foot", -0.3455, -0.19875}};
  for (const auto& f : feet) {
    const int s = mj_name2id(m_, mjOBJ_SITE, f.s);
    EXPECT_NEAR(d_->site_xpos[3 * s + 0], f.x, 1e-3) << f.s;
    EXPECT_NEAR(d_->site_xpos[3 * s + 1], f.y, 1e-3) << f.s;
    // Site at the sphere centre: contact point = centre − 0.04 ẑ on flat ground (z = 0).
    EXPECT_NEAR(d_->site_xpos[3 * s + 2], 0.04, 1e-3) << f.s;
  }
  // The arm reaches forward: hand ahead of the shoulder.
  const int hand = mj_name2id(m_, mjOBJ_SITE, "hand");
  EXPECT_GT(d_->site_xpos[3 * hand], d_->xpos[3 * Body("arm_link2")] + 0.4);
}

}  // namespace
}  // namespace aclm::sim_hal
