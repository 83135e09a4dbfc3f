// RobotModel against finite differences and against MuJoCo's own recursive Newton–Euler:
// site Jacobians (FD of site positions), J̇v (FD of site velocities along q ⊕ t v), the
// mass matrix (CRB vs RNE with unit accelerations), and the bias vector.
#include "aclm/control/robot_model.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <Eigen/Geometry>
#include <cstdlib>
#include <random>
#include <string>

#include "aclm/testing/alloc_guard.h"

namespace aclm::control {
namespace {

std::string ModelPath() {
  const char* src = std::getenv("ACLM_SOURCE_DIR");
  return std::string(src ? src : ".") + "/sim_hal/models/b1_z1.xml";
}

struct RandomState {
  VecQ qpos;
  VecV qvel;
};

RandomState MakeState(const RobotModel& model, std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  RandomState s;
  s.qpos = model.stand_qpos();
  s.qpos.head<3>() += Eigen::Vector3d(u(*rng), u(*rng), 0.1 * u(*rng));
  Eigen::Quaterniond q(Eigen::AngleAxisd(0.4 * u(*rng), Eigen::Vector3d(u(*rng), u(*rng), 1).normalized()));
  s.qpos.segment<4>(3) << q.w(), q.x(), q.y(), q.z();
  for (int j = 0; j < hal::kJoints; ++j) s.qpos(7 + j) += 0.2 * u(*rng);
  for (int i = 0; i < kNv; ++i) s.qvel(i) = 1.5 * u(*rng);
  return s;
}

// Site positions at qpos (world): feet, hand; and hand rotation.
void SitePositions(const mjModel* m, mjData* d, const VecQ& qpos,
                   std::array<Eigen::Vector3d, 5>* p, Eigen::Matrix3d* R_hand) {
  for (int i = 0; i < kNq; ++i) d->qpos[i] = qpos(i);
  mj_kinematics(m, d);
  const char* names[5] = {"lf_foot", "rf_foot", "lh_foot", "rh_foot", "hand"};
  for (int s = 0; s < 5; ++s) {
    const int id = mj_name2id(m, mjOBJ_SITE, names[s]);
    (*p)[static_cast<std::size_t>(s)] = Eigen::Map<const Eigen::Vector3d>(d->site_xpos + 3 * id);
    if (s == 4) *R_hand = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d->site_xmat + 9 * id);
  }
}

TEST(RobotModel, LoadsWithLimitsFromTheMjcf) {
  std::string error;
  auto model = RobotModel::Load(ModelPath(), &error);
  ASSERT_NE(model, nullptr) << error;
  // FACTS.md: B1 torque 91 / 93.3 / 140 N·m; Z1 30 N·m, 60 on joint 2.
  EXPECT_DOUBLE_EQ(model->limits().tau_max[0], 91.0);
  EXPECT_DOUBLE_EQ(model->limits().tau_max[1], 93.3);
  EXPECT_DOUBLE_EQ(model->limits().tau_max[2], 140.0);
  EXPECT_DOUBLE_EQ(model->limits().tau_max[13], 60.0);
  EXPECT_NEAR(model->limits().q_min[2], -2.6, 1e-12);
  EXPECT_GT(model->total_mass(), 55.0);
  EXPECT_LT(model->total_mass(), 65.0);
}

TEST(RobotModel, JacobiansAndJdotVMatchFiniteDifferences) {
  std::string error;
  auto model = RobotModel::Load(ModelPath(), &error);
  ASSERT_NE(model, nullptr) << error;
  RobotModelData data(model);
  const mjModel* m = model->mj_model();
  mjData* d = mj_makeData(m);
  std::mt19937 rng(7);
  auto kin = std::make_unique<RobotKinematics>();
  for (int trial = 0; trial < 5; ++trial) {
    const RandomState s = MakeState(*model, &rng);
    ASSERT_EQ(data.Update(s.qpos, s.qvel, kin.get()), ModelStatus::kOk);
    // Jacobians: site velocity J v against the FD of site positions along v.
    const double h = 1e-6;
    VecQ qp = s.qpos, qm = s.qpos;
    mj_integratePos(m, qp.data(), s.qvel.data(), h);
    mj_integratePos(m, qm.data(), s.qvel.data(), -h);
    std::array<Eigen::Vector3d, 5> pp, pm;
    Eigen::Matrix3d Rp, Rm;
    SitePositions(m, d, qp, &pp, &Rp);
    SitePositions(m, d, qm, &pm, &Rm);
    for (int f = 0; f < hal::kFeet; ++f) {
      const Eigen::Vector3d v_fd = (pp[static_cast<std::size_t>(f)] - pm[static_cast<std::size_t>(f)]) / (2 * h);
      EXPECT_LT((kin->J_foot[static_cast<std::size_t>(f)] * s.qvel - v_fd).norm(), 1e-6) << "foot " << f;
    }
    const Eigen::Vector3d vh_fd = (pp[4] - pm[4]) / (2 * h);
    EXPECT_LT((kin->J_hand.topRows<3>() * s.qvel - vh_fd).norm(), 1e-6);
    const Eigen::Vector3d wh_fd = RotationLog(Rp * Rm.transpose()) / (2 * h);
    EXPECT_LT((kin->J_hand.bottomRows<3>() * s.qvel - wh_fd).norm(), 1e-6);

    // J̇v: d/dt (J(q(t)) v) along q(t) = q ⊕ t v, by an independent FD with a larger step on
    // fresh models (site velocity from the position FD at ±δ around q(±τ)).
    const double tau = 1e-4;
    auto site_vel = [&](double t, std::array<Eigen::Vector3d, 5>* vel, Eigen::Vector3d* w_hand) {
      VecQ q0 = s.qpos;
      mj_integratePos(m, q0.data(), s.qvel.data(), t);
      VecQ a = q0, b = q0;
      mj_integratePos(m, a.data(), s.qvel.data(), h);
      mj_integratePos(m, b.data(), s.qvel.data(), -h);
      std::array<Eigen::Vector3d, 5> pa, pb;
      Eigen::Matrix3d Ra, Rb;
      SitePositions(m, d, a, &pa, &Ra);
      SitePositions(m, d, b, &pb, &Rb);
      for (int i = 0; i < 5; ++i) (*vel)[static_cast<std::size_t>(i)] = (pa[static_cast<std::size_t>(i)] - pb[static_cast<std::size_t>(i)]) / (2 * h);
      *w_hand = RotationLog(Ra * Rb.transpose()) / (2 * h);
    };
    std::array<Eigen::Vector3d, 5> vp, vm;
    Eigen::Vector3d wp, wm;
    site_vel(tau, &vp, &wp);
    site_vel(-tau, &vm, &wm);
    for (int f = 0; f < hal::kFeet; ++f) {
      const Eigen::Vector3d a_fd = (vp[static_cast<std::size_t>(f)] - vm[static_cast<std::size_t>(f)]) / (2 * tau);
      EXPECT_LT((kin->Jdv_foot[static_cast<std::size_t>(f)] - a_fd).norm(), 2e-3 * (1.0 + a_fd.norm()))
          << "foot " << f << " trial " << trial;
    }
    const Eigen::Vector3d ah_fd = (vp[4] - vm[4]) / (2 * tau);
    EXPECT_LT((kin->Jdv_hand.head<3>() - ah_fd).norm(), 2e-3 * (1.0 + ah_fd.norm()));
    const Eigen::Vector3d alpha_fd = (wp - wm) / (2 * tau);
    EXPECT_LT((kin->Jdv_hand.tail<3>() - alpha_fd).norm(), 2e-3 * (1.0 + alpha_fd.norm()));
  }
  mj_deleteData(d);
}

// Mass matrix (composite rigid body) against RNE with unit accelerations; bias against RNE
// with zero acceleration minus the passive forces.
TEST(RobotModel, MassMatrixAgreesWithRecursiveNewtonEuler) {
  std::string error;
  auto model = RobotModel::Load(ModelPath(), &error);
  ASSERT_NE(model, nullptr) << error;
  RobotModelData data(model);
  const mjModel* m = model->mj_model();
  mjData* d = mj_makeData(m);
  std::mt19937 rng(9);
  auto kin = std::make_unique<RobotKinematics>();
  const RandomState s = MakeState(*model, &rng);
  ASSERT_EQ(data.Update(s.qpos, s.qvel, kin.get()), ModelStatus::kOk);
  for (int i = 0; i < kNq; ++i) d->qpos[i] = s.qpos(i);
  for (int i = 0; i < kNv; ++i) d->qvel[i] = s.qvel(i);
  mj_kinematics(m, d);
  mj_comPos(m, d);
  mj_comVel(m, d);
  mj_passive(m, d);
  VecV bias, with_acc;
  mju_zero(d->qacc, kNv);
  mj_rne(m, d, 1, bias.data());
  for (int i = 0; i < kNv; ++i) {
    EXPECT_NEAR(kin->h(i), bias(i) - d->qfrc_passive[i], 1e-9 * (1.0 + std::abs(bias(i))));
  }
  // RNE includes armature? No: add it to the diagonal as the CRB does.
  for (int c = 0; c < kNv; ++c) {
    mju_zero(d->qacc, kNv);
    d->qacc[c] = 1.0;
    mj_rne(m, d, 1, with_acc.data());
    for (int r = 0; r < kNv; ++r) {
      const double expected = with_acc(r) - bias(r) + (r == c ? m->dof_armature[c] : 0.0);
      EXPECT_NEAR(kin->M(r, c), expected, 1e-9 * (1.0 + std::abs(expected))) << r << "," << c;
    }
  }
  // CoM and mass.
  EXPECT_NEAR(kin->mass, model->total_mass(), 1e-12);
  mj_deleteData(d);
}

TEST(RobotModel, UpdateDoesNotAllocate) {
  std::string error;
  auto model = RobotModel::Load(ModelPath(), &error);
  ASSERT_NE(model, nullptr) << error;
  RobotModelData data(model);
  std::mt19937 rng(3);
  const RandomState s = MakeState(*model, &rng);
  auto kin = std::make_unique<RobotKinematics>();
  kin->M.setConstant(std::nan(""));
  ModelStatus st;
  {
    aclm::testing::AllocGuard guard;
    st = data.Update(s.qpos, s.qvel, kin.get());
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_EQ(st, ModelStatus::kOk);
  EXPECT_TRUE(kin->M.allFinite());
  EXPECT_GT(kin->M(0, 0), 50.0);  // the robot's mass on the base translation
}

// One model, two data (the WBC and the estimator of a robot share the model): each data's
// result depends only on its own inputs, computing with the other in between changes nothing.
TEST(RobotModel, TwoDataOnOneSharedModelComputeIndependently) {
  std::string error;
  std::shared_ptr<const RobotModel> model = RobotModel::Load(ModelPath(), &error);
  ASSERT_NE(model, nullptr) << error;
  RobotModelData a(model), b(model);
  std::mt19937 rng(11);
  const RandomState s1 = MakeState(*model, &rng);
  const RandomState s2 = MakeState(*model, &rng);
  auto first = std::make_unique<RobotKinematics>();
  auto other = std::make_unique<RobotKinematics>();
  auto again = std::make_unique<RobotKinematics>();
  ASSERT_EQ(a.Update(s1.qpos, s1.qvel, first.get()), ModelStatus::kOk);
  ASSERT_EQ(b.Update(s2.qpos, s2.qvel, other.get()), ModelStatus::kOk);
  ASSERT_EQ(a.Update(s1.qpos, s1.qvel, again.get()), ModelStatus::kOk);
  EXPECT_EQ(first->M, again->M);
  EXPECT_EQ(first->h, again->h);
  EXPECT_EQ(first->J_hand, again->J_hand);
  EXPECT_EQ(first->Jdv_hand, again->Jdv_hand);
  EXPECT_NE(first->p_hand, other->p_hand);  // the two states differ
  EXPECT_EQ(&a.model(), &b.model());
}

}  // namespace
}  // namespace aclm::control
