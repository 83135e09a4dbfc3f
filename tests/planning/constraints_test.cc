#include <gtest/gtest.h>

#include "fixtures.h"

namespace aclm::planning {
namespace {

using testing::PayloadSetup;
using testing::RobotSetup;

// Gradient of the stage merit (cost + every barrier + AL) in reduced coordinates [x; u_free]
// against central differences of its value; the eliminated swing ṗ_z follows x.
void CheckRobotGradient(RobotSetup<10>& s, int k, const RobotOcpState& x, const RobotOcpInput& u_in) {
  const RobotProblem prob = s.problem();
  RobotOcpInput u = u_in;
  prob.Project(k, x, &u);
  LqStage<24, 18> lq;
  double defect;
  const double merit = prob.LinearizeStage(k, x, u, s.sqp->x[static_cast<std::size_t>(k + 1)], &lq, &defect);
  auto value = [&](const RobotOcpState& xx, const RobotOcpInput& uu) {
    RobotOcpInput v = uu;
    prob.Project(k, xx, &v);
    return prob.StageCost(k, xx, v) + prob.BarrierSum(k, xx, v);
  };
  EXPECT_NEAR(merit, value(x, u), 1e-9 * std::abs(merit) + 1e-12);
  const double e = 1e-6;
  for (int i = 0; i < 24; ++i) {
    RobotOcpState a = x, b = x;
    a(i) += e;
    b(i) -= e;
    const double fd = (value(a, u) - value(b, u)) / (2 * e);
    EXPECT_NEAR(lq.q(i), fd, 1e-5 * (1.0 + std::abs(fd))) << "state " << i << " node " << k;
  }
  const InputMap& map = prob.context(k).map;
  for (int c = 0; c < map.n_free; ++c) {
    RobotOcpInput a = u, b = u;
    a(map.full_of_free[static_cast<std::size_t>(c)]) += e;
    b(map.full_of_free[static_cast<std::size_t>(c)]) -= e;
    const double fd = (value(x, a) - value(x, b)) / (2 * e);
    EXPECT_NEAR(lq.r(c), fd, 1e-5 * (1.0 + std::abs(fd))) << "free input " << c << " node " << k;
  }
}

TEST(Constraints, RobotStageGradientsMatchFiniteDifferences) {
  RobotSetup<10> s(GaitType::kTrot, 0.02, 1.0, true);
  // An obstacle so that the CBF term is present, and perceptive footholds.
  s.terrain.AddObstacle(Obstacle{ObstacleKind::kCylinder, Vec3(2.5, 0.8, 0.0), 0.3});
  s.terrain.AddObstacle(Obstacle{ObstacleKind::kSphere, Vec3(1.0, -1.5, 0.5), 0.3});
  // Two CBF spheres off the CoM (as b1-z1's), so that the rows' yaw derivative is checked too.
  s.model.robot.collision_spheres = 2;
  s.model.robot.collision_offset_B[0] = Vec3(0.17, 0.02, 0.0);
  s.model.robot.collision_offset_B[1] = Vec3(-0.41, -0.03, 0.05);
  s.terrain.ExtractRegions(RegionParams{});
  s.model.constraints.perceptive = true;
  FillRobotContexts(s.team, 0, s.gait, s.terrain, s.ref, true, 0.0, 0.02, 10, s.payload_x.data(), s.ctx.data());
  for (auto& c : s.ctx) {
    c.al_active = true;
    c.al_target << 0.5, 0.0, -14.0, 0.0, 0.1, 0.0;
  }
  for (int k : {0, 3, 7}) {
    RobotOcpState x = s.sqp->x[static_cast<std::size_t>(k)];
    x.segment<3>(0) += Vec3(0.03, -0.02, 0.01);
    x.segment<3>(6) += Vec3(0.05, 0.04, -0.03);
    x.segment<3>(3) += Vec3(0.1, 0.05, 0.0);
    x(12) += 0.04;
    RobotOcpInput u = s.sqp->u[static_cast<std::size_t>(k)];
    for (int j = 0; j < 4; ++j) u.segment<3>(3 * j) += Vec3(20.0 * (j - 1.5), -10.0 + j, 5.0);
    u.segment<3>(24) += Vec3(2.0, -1.0, 3.0);
    u.segment<3>(27) += Vec3(0.5, -0.4, 0.004);
    CheckRobotGradient(s, k, x, u);
  }
}

TEST(Constraints, PayloadStageGradientsMatchFiniteDifferences) {
  PayloadSetup<3, 10> s(0.02, 1.0, true);
  s.terrain.AddObstacle(Obstacle{ObstacleKind::kCylinder, Vec3(2.0, 0.5, 0.0), 0.3});
  s.model.payload.collision_spheres = 2;  // off the CoM: the yaw derivative is checked too
  s.model.payload.collision_offset_B[0] = Vec3(0.25, 0.05, 0.0);
  s.model.payload.collision_offset_B[1] = Vec3(-0.25, 0.0, 0.0);
  const PayloadProblem<3> prob = s.problem();
  const int k = 4;
  PayloadState x = s.sqp->x[k];
  x.segment<3>(0) += Vec3(0.05, -0.03, 0.02);
  x.segment<3>(6) += Vec3(0.1, 0.05, -0.04);
  x.segment<3>(3) += Vec3(0.1, 0.0, 0.02);
  PayloadInput<3> u = s.sqp->u[k];
  u += PayloadInput<3>::LinSpaced(-1.0, 1.0);
  LqStage<12, 18> lq;
  double defect;
  prob.LinearizeStage(k, x, u, s.sqp->x[k + 1], &lq, &defect);
  auto value = [&](const PayloadState& xx, const PayloadInput<3>& uu) {
    return prob.StageCost(k, xx, uu) + prob.BarrierSum(k, xx);
  };
  const double e = 1e-6;
  for (int i = 0; i < 12; ++i) {
    PayloadState a = x, b = x;
    a(i) += e;
    b(i) -= e;
    const double fd = (value(a, u) - value(b, u)) / (2 * e);
    EXPECT_NEAR(lq.q(i), fd, 1e-5 * (1.0 + std::abs(fd))) << i;
  }
  for (int i = 0; i < 18; ++i) {
    PayloadInput<3> a = u, b = u;
    a(i) += e;
    b(i) -= e;
    const double fd = (value(x, a) - value(x, b)) / (2 * e);
    EXPECT_NEAR(lq.r(i), fd, 1e-5 * (1.0 + std::abs(fd))) << i;
  }
}

TEST(Constraints, EveryBarrierArgumentAboveDeltaAtTheGravitySharingReference) {
  RobotSetup<20> s(GaitType::kTrot, 0.05, 1.0, false);
  for (int k = 0; k < 20; ++k) {
    MarginSink sink;
    RobotBarrierTerms(s.model, s.ctx[static_cast<std::size_t>(k)], s.sqp->x[static_cast<std::size_t>(k)],
                      s.sqp->u[static_cast<std::size_t>(k)], sink);
    EXPECT_GT(sink.min_margin, 0.0) << "robot node " << k;
    EXPECT_GE(sink.count, 2 * 2 + 4 * 6 + 2 + 6 + 4 + 6 + 4);  // ≥ stance cones, boxes, handle, ...
  }
  PayloadSetup<2, 20> p(0.05, 1.0, false);
  const PayloadProblem<2> prob = p.problem();
  for (int k = 0; k < 20; ++k) {
    MarginSink sink;
    prob.Barriers(p.ctx[static_cast<std::size_t>(k)], p.sqp->x[static_cast<std::size_t>(k)], sink);
    EXPECT_GT(sink.min_margin, 0.0) << "payload node " << k;
    EXPECT_EQ(sink.count, 2 + 4 + 2 * (6 + 4));
  }
}

TEST(Constraints, HandleConeContainsTheGravitySharingPull) {
  RobotSetup<4> s(GaitType::kStand, 0.02, 0.0, false);
  const RobotNodeContext& c = s.ctx[0];
  const Vec3 n = -c.R_handle.col(2);
  const Vec3 pull(0, 0, -s.team.payload.mass * kGravity / s.team.robots);
  EXPECT_GT(n.dot(pull), 0.0);
  const Vec3 ft = pull - n.dot(pull) * n;
  EXPECT_LT(ft.norm(), 0.5 * n.dot(pull));
}

}  // namespace
}  // namespace aclm::planning
