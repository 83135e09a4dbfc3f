#include "aclm/planning/admm.h"

#include <gtest/gtest.h>

#include <atomic>

#include "aclm/testing/alloc_guard.h"
#include "aclm/planning/standard_problems.h"

namespace aclm::planning {
namespace {

TEST(WorkerPool, RunsEverySlotOncePerRun) {
  WorkerPool pool(3, "test-w-");
  std::array<std::atomic<int>, 3> hits{};
  auto job = [](void* ctx, int slot) {
    static_cast<std::array<std::atomic<int>, 3>*>(ctx)->at(static_cast<std::size_t>(slot))++;
  };
  for (int r = 0; r < 200; ++r) pool.Run(job, &hits, (r % 3) + 1);
  // Slot 0 runs every time, slot 1 in 2 of 3 runs, slot 2 in 1 of 3.
  EXPECT_EQ(hits[0].load(), 200);
  EXPECT_EQ(hits[1].load(), 133);
  EXPECT_EQ(hits[2].load(), 66);
}

struct TeamFixture {
  Terrain terrain = StandardFlatTerrain();
  WaypointReference ref;
  GaitParams gp;
  explicit TeamFixture(double goal_x) {
    PayloadPose wp[2];
    wp[1].position = Vec3(goal_x, 0, 0);
    ref.Set(wp, 2, 0.0, ReferenceParams{});
  }
};

// Paper eq. updates (c) and the residual of DESIGN.md on a hand-checkable case.
TEST(Admm, DualUpdateAndResidualMatchThePaper) {
  TeamFixture f(0.0);
  auto t = MakeFlatTeam<2, 10>(&f.terrain, f.ref, f.gp, 0.05);
  EXPECT_EQ(t->settings.stopping_metric, ResidualMetric::kBoth);  // the default (docs/distributed-mpc.md)
  EXPECT_EQ(t->settings.dual_tail_hold, 8);
  t->settings.stopping_metric = ResidualMetric::kPaper;  // the paper's formula first
  // At the references the copies balance: f_h = −m0 g/2 e_z, f̄ = +m0 g/2 e_z.
  t->IteratesInPlace();
  EXPECT_NEAR(t->UpdateDuals(), 0.0, 1e-12);
  // Node 3: robot 0's handle force off by (1, 0, 2) N, robot 1's torque by (0, 0.5, 0) N·m.
  t->robots[0].sqp.u[3].segment<3>(24) += Vec3(1.0, 0.0, 2.0);
  t->robots[1].sqp.u[3].segment<3>(27) += Vec3(0.0, 0.5, 0.0);
  t->peers[0].w[3] << 0.1, 0, 0, 0, 0, 0;
  t->IteratesInPlace();
  const double res = t->UpdateDuals();
  // s[3] = [1, 0, 2, 0, 0, 0 | 0, 0, 0, 0, 0.5, 0]: ‖s‖ = √(1 + 4 + 0.25) = 2.2913; ×dt.
  EXPECT_NEAR(res, 0.05 * std::sqrt(5.25), 1e-12);
  EXPECT_NEAR(t->peers[0].w[3](0), 1.1, 1e-12);
  EXPECT_NEAR(t->peers[0].w[3](2), 2.0, 1e-12);
  EXPECT_NEAR(t->peers[1].w[3](4), 0.5, 1e-12);
  // The robot's AL target is −(ū + w) (so ρ/2‖u_h − target‖² = ρ/2‖A u + B u0 + w‖²).
  t->CouplingInPlace(0);
  const Eigen::Matrix<double, 6, 1> expect = -(t->payload_sqp.u[3].segment<6>(0) + t->peers[0].w[3]);
  EXPECT_LT((t->robots[0].ctx[3].al_target - expect).norm(), 1e-12);
  t->UpdatePayloadCoupling();
  const Eigen::Matrix<double, 6, 1> expect0 = -(t->robots[0].sqp.u[3].segment<6>(24) + t->peers[0].w[3]);
  EXPECT_LT((t->payload_ctx[3].al_target.segment<6>(0) - expect0).norm(), 1e-12);
  // Both metrics (issue 14): the paper's dt·Σ‖s‖ and the authors' √(dt·Σ‖s‖²); with a second
  // violated node they differ in more than a factor. The stopping metric is a setting.
  t->robots[1].sqp.u[7].segment<3>(24) += Vec3(0.0, 3.0, 0.0);
  t->IteratesInPlace();
  const double paper = t->UpdateDuals();
  EXPECT_NEAR(paper, 0.05 * (std::sqrt(5.25) + 3.0), 1e-12);
  EXPECT_NEAR(t->stats.residual_paper, paper, 1e-15);
  EXPECT_NEAR(t->stats.residual_root_sum_squares, std::sqrt(0.05 * (5.25 + 9.0)), 1e-12);
  // Each call adds s to the duals but leaves s itself (the iterates) unchanged.
  t->settings.stopping_metric = ResidualMetric::kRootSumSquares;
  EXPECT_NEAR(t->UpdateDuals(), std::sqrt(0.05 * (5.25 + 9.0)), 1e-12);
  t->settings.stopping_metric = ResidualMetric::kBoth;
  EXPECT_NEAR(t->UpdateDuals(), std::max(paper, std::sqrt(0.05 * (5.25 + 9.0))), 1e-12);
}

TEST(Admm, WarmStartShiftIsExactForMultiplesOfDt) {
  std::array<Eigen::Vector2d, 6> a;
  for (int k = 0; k < 6; ++k) a[static_cast<std::size_t>(k)] = Eigen::Vector2d(k, 10.0 * k);
  auto b = a;
  ShiftTrajectory(&b, 2.0);
  EXPECT_EQ(b[0], a[2]);
  EXPECT_EQ(b[3], a[5]);
  EXPECT_EQ(b[4], a[5]);  // tail repeats the last node
  EXPECT_EQ(b[5], a[5]);
  auto c = a;
  ShiftTrajectory(&c, 1.5);
  EXPECT_NEAR(c[0](0), 1.5, 1e-15);
  EXPECT_NEAR(c[3](1), 45.0, 1e-12);
  EXPECT_EQ(c[5], a[5]);
  // On a team: a 3-node period moves the whole iterate and the duals by 3 nodes.
  TeamFixture f(1.0);
  auto t = MakeFlatTeam<2, 10>(&f.terrain, f.ref, f.gp, 0.05);
  for (int k = 0; k < 10; ++k) t->peers[1].w[static_cast<std::size_t>(k)].setConstant(k);
  const RobotOcpState x5 = t->robots[0].sqp.x[5];
  t->ShiftWarmStart(3 * 0.05);
  EXPECT_EQ(t->robots[0].sqp.x[2], x5);
  EXPECT_EQ(t->peers[1].w[0](0), 3.0);
  EXPECT_EQ(t->peers[1].w[9](0), 9.0);
}

// mpc.dual_tail_hold (docs/distributed-mpc.md "The duals' tail"): the last L duals keep
// their place at the horizon's end; the others shift as before, reading the held ones.
TEST(Admm, DualTailHoldLeavesTheLastDualsInPlace) {
  std::array<Eigen::Vector2d, 6> a;
  for (int k = 0; k < 6; ++k) a[static_cast<std::size_t>(k)] = Eigen::Vector2d(k, 10.0 * k);
  auto b = a;
  ShiftTrajectory(&b, 2.0, 3);
  EXPECT_EQ(b[0], a[2]);
  EXPECT_EQ(b[1], a[3]);
  EXPECT_EQ(b[2], a[4]);
  for (int k = 3; k < 6; ++k) EXPECT_EQ(b[static_cast<std::size_t>(k)], a[static_cast<std::size_t>(k)]);
  auto c = a;
  ShiftTrajectory(&c, 1.5, 2);
  EXPECT_NEAR(c[3](0), 4.5, 1e-15);  // blends old nodes 4 and 5, both still unwritten
  EXPECT_EQ(c[4], a[4]);
  EXPECT_EQ(c[5], a[5]);
  // On a team: only the duals hold; the primal iterate shifts whole.
  TeamFixture f(1.0);
  auto t = MakeFlatTeam<2, 10>(&f.terrain, f.ref, f.gp, 0.05);
  t->settings.dual_tail_hold = 4;
  for (int k = 0; k < 10; ++k) t->peers[1].w[static_cast<std::size_t>(k)].setConstant(k);
  const RobotOcpState x9 = t->robots[0].sqp.x[9];
  const PayloadState p9 = t->payload_sqp.x[9];
  t->ShiftWarmStart(3 * 0.05);
  EXPECT_EQ(t->peers[1].w[0](0), 3.0);
  EXPECT_EQ(t->peers[1].w[5](0), 8.0);
  for (int k = 6; k < 10; ++k) EXPECT_EQ(t->peers[1].w[static_cast<std::size_t>(k)](0), k);
  EXPECT_EQ(t->robots[0].sqp.x[6], x9);
  EXPECT_EQ(t->payload_sqp.x[6], p9);
  // A hold longer than the horizon holds every dual (the setting is clamped, not trusted).
  t->settings.dual_tail_hold = 50;
  const auto w = t->peers[1].w;
  t->ShiftWarmStart(3 * 0.05);
  for (int k = 0; k < 10; ++k) EXPECT_EQ(t->peers[1].w[static_cast<std::size_t>(k)], w[static_cast<std::size_t>(k)]);
}

// A stance that begins at the horizon's end (AdmmRobot::SeedEnteringContactForces): the
// nodes the shift filled with copies of the old last input start from their own mode's
// gravity-sharing forces where their mode differs from the copied node's; every other node
// and every other input keeps what the shift gave it.
TEST(Admm, AContactModeEnteringTheTailStartsFromItsGravityForces) {
  TeamFixture f(1.0);
  auto t = MakeFlatTeam<2, 10>(&f.terrain, f.ref, f.gp, 0.05);
  AdmmRobot<10>& r = t->robots[0];
  constexpr ContactMode kTrot = 0x09;
  for (int k = 0; k < 10; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    r.sqp.u[uk].setConstant(7.0);
    r.ctx[uk].mode = kTrot;
    r.ctx[uk].u_ref.setConstant(100.0 + k);
  }
  r.ctx[7].mode = kAllStance;  // inside the old horizon: not a copy, left alone
  r.ctx[9].mode = kAllStance;  // a copy whose mode differs
  r.SeedEnteringContactForces(2.0, kTrot);
  for (int k = 0; k < 9; ++k) EXPECT_EQ(r.sqp.u[static_cast<std::size_t>(k)], RobotOcpInput::Constant(7.0)) << k;
  EXPECT_EQ(r.sqp.u[9].segment<12>(RobotDims::kF), r.ctx[9].u_ref.segment<12>(RobotDims::kF));
  EXPECT_EQ(r.sqp.u[9].segment<18>(RobotDims::kPdot), RobotOcpInput::Constant(7.0).segment<18>(RobotDims::kPdot));
  // 1.5 nodes: nodes 8 and 9 read past the old horizon's last input (copies), node 7 blends.
  r.ctx[8].mode = kAllStance;
  r.SeedEnteringContactForces(1.5, kTrot);
  EXPECT_EQ(r.sqp.u[8].segment<12>(RobotDims::kF), r.ctx[8].u_ref.segment<12>(RobotDims::kF));
  EXPECT_EQ(r.sqp.u[7], RobotOcpInput::Constant(7.0));
  // A shift longer than the horizon: every node is a copy.
  r.SeedEnteringContactForces(40.0, kTrot);
  EXPECT_EQ(r.sqp.u[7].segment<12>(RobotDims::kF), r.ctx[7].u_ref.segment<12>(RobotDims::kF));
  EXPECT_EQ(r.sqp.u[0], RobotOcpInput::Constant(7.0));  // its mode is the copied one
}

TEST(Admm, FullDistributedSolveRunsBothIterationsWithoutAllocating) {
  TeamFixture f(1.0);
  auto t = MakeFlatTeam<2, 50>(&f.terrain, f.ref, f.gp, 0.02);
  t->settings.tolerance = 0.0;  // force both iterations
  (void)t->Solve();             // first touch of every page outside the guard
  AdmmStatus st;
  {
    aclm::testing::AllocGuard guard;
    st = t->Solve();
    EXPECT_EQ(guard.allocations(), 0);  // coordinator thread (robot SQPs: Sqp.FullIterationAllocatesNothing)
  }
  EXPECT_EQ(st, AdmmStatus::kMaxIterations);
  EXPECT_EQ(t->stats.iterations, 2);
  EXPECT_GT(t->stats.critical_path_ns, 0);
  EXPECT_EQ(t->payload_sqp.stats.iterations, 4);
  EXPECT_EQ(t->robots[1].sqp.stats.iterations, 4);
}

TEST(Admm, ResidualFallsBelowToleranceWithMoreIterations) {
  TeamFixture f(1.0);
  auto t = MakeFlatTeam<2, 50>(&f.terrain, f.ref, f.gp, 0.02);
  t->settings.tolerance = 0.0;
  t->settings.max_iterations = 1;
  (void)t->Solve();
  const double r1 = t->stats.residual;
  t->settings.max_iterations = 25;
  t->settings.tolerance = 5e-3;
  const AdmmStatus st = t->Solve();
  EXPECT_EQ(st, AdmmStatus::kConverged) << "residual " << t->stats.residual << " after " << t->stats.iterations;
  EXPECT_LT(t->stats.residual, 5e-3);
  EXPECT_LT(t->stats.residual, r1);
  // Consensus: the robots together carry the payload's weight (the split between the
  // handles is free up to the handle torque box), each pulled down.
  const double weight = t->team.payload.mass * kGravity;
  double lift = 0.0;
  for (int i = 0; i < 2; ++i) {
    const double fz = -t->robots[static_cast<std::size_t>(i)].sqp.u[25](RobotDims::kFh + 2);
    EXPECT_GT(fz, 0.0) << i;
    lift += fz;
  }
  EXPECT_NEAR(lift, weight, 0.05 * weight);
}

}  // namespace
}  // namespace aclm::planning
