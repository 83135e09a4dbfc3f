#include "aclm/planning/robot_model.h"

#include <gtest/gtest.h>

#include <Eigen/LU>

namespace aclm::planning {
namespace {

using D = RobotDims;

TEST(RobotModel, FreeInputsPerMode) {
  InputMap m;
  BuildRobotInputMap(kAllStance, &m);
  EXPECT_EQ(m.n_free, 18);
  BuildRobotInputMap(static_cast<ContactMode>(0b0110), &m);
  EXPECT_EQ(m.n_free, 16);
  // f_h, τ_h first; the swing LF foot's force is fixed, its x-y velocity free, z eliminated.
  EXPECT_EQ(m.full_of_free[0], D::kFh);
  EXPECT_EQ(m.free_of_full[D::kF + 0], -1);
  EXPECT_GE(m.free_of_full[D::kPdot + 0], 0);
  EXPECT_EQ(m.free_of_full[D::kPdot + 2], -1);
  EXPECT_EQ(m.free_of_full[D::kPdot + 3], -1);  // RF in stance: ṗ = 0
}

struct Sample {
  RobotParams p;
  ContactMode mode = static_cast<ContactMode>(0b0110);
  InputMap map;
  SwingRef swing;
  RobotOcpState x0, x1;
  RobotOcpInput u;
  Vec3 ph{1.0, 0.1, 1.1};
  double dt = 0.01, kz = 20.0;
  Sample() {
    BuildRobotInputMap(mode, &map);
    x0 << 0.1, -0.05, 0.49, 0.2, 0.05, -0.1, 0.3, 0.05, -0.04, 0.5, -0.3, 0.2, 0.45, 0.2, 0.02, 0.44, -0.2, 0.0, -0.25,
        0.19, 0.0, -0.25, -0.2, 0.03;
    x1 = x0;
    x1.segment<3>(0) += Vec3(0.002, 0.001, -0.001);
    x1.segment<3>(6) += Vec3(0.003, -0.002, 0.001);
    x1.segment<3>(9) += Vec3(0.05, 0.02, -0.04);
    x1(14) += 0.001;
    u.setZero();
    for (int j = 0; j < 4; ++j) u.segment<3>(3 * j) = Vec3(5.0 * j - 3, 2.0 - j, 150.0 + 10 * j);
    for (int j = 0; j < 4; ++j) u.segment<3>(12 + 3 * j) = Vec3(0.3 - 0.1 * j, 0.2 * j - 0.1, 0.0);
    u.segment<3>(24) = Vec3(1.0, -2.0, -14.7);
    u.segment<3>(27) = Vec3(0.3, -0.2, 0.004);
    swing.z = {0.05, 0.0, 0.0, 0.07};
    swing.vz = {0.1, 0.0, 0.0, -0.1};
    ApplyRobotElimination(mode, swing, kz, x0, &u);
  }
  RobotOcpInput InputFor(const Eigen::Matrix<double, 18, 1>& uf, const RobotOcpState& xk) const {
    RobotOcpInput v = u;
    for (int c = 0; c < map.n_free; ++c) v(map.full_of_free[static_cast<std::size_t>(c)]) = uf(c);
    ApplyRobotElimination(mode, swing, kz, xk, &v);
    return v;
  }
  Eigen::Matrix<double, 18, 1> Free() const {
    Eigen::Matrix<double, 18, 1> f = Eigen::Matrix<double, 18, 1>::Zero();
    for (int c = 0; c < map.n_free; ++c) f(c) = u(map.full_of_free[static_cast<std::size_t>(c)]);
    return f;
  }
  RobotOcpState G(const RobotOcpState& a, const Eigen::Matrix<double, 18, 1>& uf, const RobotOcpState& b) const {
    return RobotDefect(p, dt, a, InputFor(uf, a), b, ph);
  }
};

TEST(RobotModel, BackwardEulerLinearizationMatchesFiniteDifferences) {
  Sample s;
  Eigen::Matrix<double, 24, 24> A;
  Eigen::Matrix<double, 24, 18> B;
  Eigen::Matrix<double, 24, 1> b;
  const double d1 = LinearizeRobotStep(s.p, s.dt, s.kz, s.mode, s.map, s.x0, s.u, s.x1, s.ph, &A, &B, &b);
  const auto uf = s.Free();
  const RobotOcpState g = s.G(s.x0, uf, s.x1);
  EXPECT_NEAR(d1, g.lpNorm<1>(), 1e-12);
  Eigen::Matrix<double, 24, 24> gx0, gx1;
  Eigen::Matrix<double, 24, 18> gu = Eigen::Matrix<double, 24, 18>::Zero();
  const double e = 1e-6;
  for (int i = 0; i < 24; ++i) {
    RobotOcpState p = s.x0, m = s.x0;
    p(i) += e;
    m(i) -= e;
    gx0.col(i) = (s.G(p, uf, s.x1) - s.G(m, uf, s.x1)) / (2 * e);
    p = s.x1;
    m = s.x1;
    p(i) += e;
    m(i) -= e;
    gx1.col(i) = (s.G(s.x0, uf, p) - s.G(s.x0, uf, m)) / (2 * e);
  }
  for (int c = 0; c < s.map.n_free; ++c) {
    auto p = uf, m = uf;
    p(c) += e;
    m(c) -= e;
    gu.col(c) = (s.G(s.x0, p, s.x1) - s.G(s.x0, m, s.x1)) / (2 * e);
  }
  const Eigen::Matrix<double, 24, 24> inv = gx1.inverse();
  const Eigen::Matrix<double, 24, 24> A_fd = -inv * gx0;
  const Eigen::Matrix<double, 24, 18> B_fd = -inv * gu;
  const Eigen::Matrix<double, 24, 1> b_fd = -inv * g;
  EXPECT_LT((A - A_fd).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((B - B_fd).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_LT((b - b_fd).cwiseAbs().maxCoeff(), 1e-9);
  // Padding columns are zero.
  EXPECT_EQ(B.rightCols<2>().cwiseAbs().maxCoeff(), 0.0);
}

TEST(RobotModel, EliminationFollowsTheSwingProfile) {
  Sample s;
  // Swing LF: ṗ_z = v_ref + k_z (z_ref − p_z); stance RF: ṗ = 0; swing force zero.
  EXPECT_NEAR(s.u(D::kPdot + 2), 0.1 + 20.0 * (0.05 - s.x0(D::kP + 2)), 1e-12);
  EXPECT_EQ(s.u.segment<3>(D::kPdot + 3).norm(), 0.0);
  EXPECT_EQ(s.u.segment<3>(D::kF).norm(), 0.0);
  EXPECT_GT(s.u.segment<3>(D::kF + 3).norm(), 100.0);
}

}  // namespace
}  // namespace aclm::planning
