#include <gtest/gtest.h>

#include <cmath>
#include <vector>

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
  PayloadProblem<3>::Lq lq;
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

// Every barrier term of a payload node as (h, dense 12-gradient), in the emission order.
struct PayloadTermRecorder {
  static constexpr bool kNeedsGradient = true;
  std::vector<double> h;
  std::vector<Eigen::Matrix<double, 12, 1>> row;
  std::vector<const BarrierParams*> params;
  void Barrier(double hh, const SparseRow& r, const BarrierParams& bp) {
    Eigen::Matrix<double, 12, 1> v = Eigen::Matrix<double, 12, 1>::Zero();
    for (int i = 0; i < r.n; ++i) v(r.idx[static_cast<std::size_t>(i)]) = r.val[static_cast<std::size_t>(i)];
    Push(hh, v, bp);
  }
  void Barrier(double hh, const PayloadProblem<3>::SignedPatternRow& r, const BarrierParams& bp) {
    Eigen::Matrix<double, 12, 1> v = Eigen::Matrix<double, 12, 1>::Zero();
    for (int i = 0; i < 6; ++i) v(PayloadProblem<3>::kPattern[static_cast<std::size_t>(i)]) = r.sign * r.g(i);
    Push(hh, v, bp);
  }
  void Push(double hh, const Eigen::Matrix<double, 12, 1>& v, const BarrierParams& bp) {
    h.push_back(hh);
    row.push_back(v);
    params.push_back(&bp);
  }
};

// LinearizeStage forms the inter-system terms' Gauss–Newton model on the gathered 6×6
// (r0, θ0) block (AccumulateInterSystemQuad); it must equal the plain scattered update of
// every term's dense gradient into the full Q and q (QuadSink), entry for entry, and the
// terms' gradients must be those of their values.
TEST(Constraints, PayloadInterSystemBlockUpdateEqualsTheScatteredDenseUpdate) {
  PayloadSetup<3, 10> s(0.02, 1.0, true);
  s.terrain.AddObstacle(Obstacle{ObstacleKind::kCylinder, Vec3(0.6, 0.3, 0.0), 0.3});  // CBF rows first
  s.model.payload.collision_spheres = 2;
  s.model.payload.collision_offset_B[0] = Vec3(0.25, 0.05, 0.0);
  s.model.payload.collision_offset_B[1] = Vec3(-0.25, 0.0, 0.0);
  s.model.constraints.arm_box_half = Vec3(0.05, 0.04, 0.03);  // some terms inside δ: both branches
  s.model.constraints.arm_box.delta = 0.04;
  const PayloadProblem<3> prob = s.problem();
  PayloadOcpModel own_only = s.model;
  own_only.constraints.inter_system = false;
  const PayloadProblem<3> own_prob(&own_only, s.ctx.data(), 10, &s.x_init);
  int inside_delta = 0;
  for (const int k : {0, 4, 9}) {
    PayloadState x = s.sqp->x[static_cast<std::size_t>(k)];
    x.segment<3>(0) += Vec3(0.05, -0.03, 0.02);
    x.segment<3>(6) += Vec3(0.1, 0.05, -0.04);
    const PayloadInput<3> u = s.sqp->u[static_cast<std::size_t>(k)] + PayloadInput<3>::LinSpaced(-1.0, 1.0);
    PayloadProblem<3>::Lq lq, ref;
    lq.Q.setConstant(std::nan(""));
    double defect;
    const double merit = prob.LinearizeStage(k, x, u, s.sqp->x[static_cast<std::size_t>(k + 1)], &lq, &defect);
    // Reference: cost and the payload's own terms, then every inter-system term scattered.
    const double own_merit = own_prob.LinearizeStage(k, x, u, s.sqp->x[static_cast<std::size_t>(k + 1)], &ref, &defect);
    RotationZyx rot;
    CalcRotationZyx(Vec3(x.segment<3>(6)), &rot);
    PayloadTermRecorder terms;
    prob.InterSystemBarriers(s.ctx[static_cast<std::size_t>(k)], x, rot, terms);
    ASSERT_EQ(terms.h.size(), 3u * 10u);
    PayloadProblem<3>::QuadSink dense{&ref, s.model.dt};
    for (std::size_t t = 0; t < terms.h.size(); ++t) {
      SparseRow row;
      for (int i = 0; i < 12; ++i)
        if (terms.row[t](i) != 0.0) row.Add(i, terms.row[t](i));
      dense.Barrier(terms.h[t], row, *terms.params[t]);
      inside_delta += terms.h[t] <= terms.params[t]->delta ? 1 : 0;
    }
#if defined(__FMA__)
    // The compiler may contract the two paths' products and sums into FMAs differently.
    const double tol = 1e-13;
#else
    const double tol = 0.0;
#endif
    for (int j = 0; j < 12; ++j) {
      EXPECT_LE(std::abs(lq.q(j) - ref.q(j)), tol * std::abs(ref.q(j))) << "node " << k << " q " << j;
      for (int i = 0; i < 12; ++i)
        EXPECT_LE(std::abs(lq.Q(i, j) - ref.Q(i, j)), tol * std::abs(ref.Q(i, j)))
            << "node " << k << " Q " << i << "," << j;
    }
    EXPECT_NEAR(merit, own_merit + dense.merit, 1e-12 * std::abs(merit));
    // Each term's gradient against central differences of its value.
    const double e = 1e-6;
    for (int j = 0; j < 12; ++j) {
      PayloadState a = x, b = x;
      a(j) += e;
      b(j) -= e;
      PayloadTermRecorder ta, tb;
      RotationZyx ra, rb;
      CalcRotationZyx(Vec3(a.segment<3>(6)), &ra);
      CalcRotationZyx(Vec3(b.segment<3>(6)), &rb);
      prob.InterSystemBarriers(s.ctx[static_cast<std::size_t>(k)], a, ra, ta);
      prob.InterSystemBarriers(s.ctx[static_cast<std::size_t>(k)], b, rb, tb);
      for (std::size_t t = 0; t < terms.h.size(); ++t)
        EXPECT_NEAR(terms.row[t](j), (ta.h[t] - tb.h[t]) / (2 * e), 1e-7) << "node " << k << " term " << t << " x" << j;
    }
  }
  EXPECT_GT(inside_delta, 0);  // the quadratic extension was exercised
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
