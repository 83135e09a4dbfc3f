// The team MPC loop and the kinematic simulator: closed loop to the goal, determinism,
// the coupling's signs, and the allocation guard on a whole distributed MPC solve.
#include "aclm/planning/team_planner.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "aclm/planning/kinematic_sim.h"
#include "aclm/planning/standard_problems.h"
#include "aclm/testing/alloc_guard.h"

namespace aclm::planning {
namespace {

struct Loop {
  Terrain terrain = StandardFlatTerrain();
  TeamSetup setup;
  std::unique_ptr<TeamPlanner> planner;
  std::unique_ptr<KinematicSim> sim;

  Loop(int nodes, double dt, const PayloadPose& goal) {
    PayloadPose wp[2];
    wp[1] = goal;
    setup.reference.Set(wp, 2, 0.5, ReferenceParams{});
    setup.terrain = &terrain;
    setup.nodes = nodes;
    setup.dt = dt;
    std::string err;
    planner = MakeTeamPlanner(setup, &err);
    EXPECT_NE(planner, nullptr) << err;
    sim = std::make_unique<KinematicSim>(setup.team, &terrain, setup.gait, setup.reference, KinematicSim::Settings{});
  }
  TeamMeasurement Measure() const {
    TeamMeasurement m;
    m.t = sim->time();
    m.payload = sim->payload();
    for (int i = 0; i < sim->robots(); ++i) m.robot[static_cast<std::size_t>(i)] = sim->robot(i);
    return m;
  }
  // One MPC period: solve at the current state, hold the first input for `period`.
  AdmmStatus Period(double period) {
    const AdmmStatus st = planner->Solve(Measure());
    for (int i = 0; i < sim->robots(); ++i) sim->HoldInput(i, planner->RobotU(i, 0));
    sim->Advance(period);
    return st;
  }
};

double WrapAngle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

TEST(KinematicSim, GravitySharingInputHoldsTheTeamLinearly) {
  Terrain terrain = StandardFlatTerrain();
  TeamGeometry team;
  GaitParams gp;
  gp.type = GaitType::kStand;
  WaypointReference ref;
  PayloadPose wp[1];
  ref.Set(wp, 1, 0.0, ReferenceParams{});
  KinematicSim sim(team, &terrain, gp, ref, KinematicSim::Settings{});
  const PayloadState p0 = sim.payload();
  sim.Advance(1.0);
  // The handles carry the payload's weight up, the feet the robot's plus its share:
  // every CoM keeps its height and velocity (the signs of the coupling).
  EXPECT_LT((sim.payload().segment<3>(0) - p0.segment<3>(0)).norm(), 1e-9);
  EXPECT_LT(sim.payload().segment<3>(3).norm(), 1e-9);
  for (int i = 0; i < 2; ++i) EXPECT_LT(sim.robot(i).segment<3>(RobotDims::kV).norm(), 1e-9) << i;
  // Flip the handle force: the payload now falls at 2 g and each robot is lifted.
  for (int i = 0; i < 2; ++i) {
    RobotOcpInput u;
    RobotGravityInput(team, kAllStance, &u);
    u(RobotDims::kFh + 2) = -u(RobotDims::kFh + 2);
    sim.HoldInput(i, u);
  }
  sim.Advance(0.1);
  EXPECT_NEAR(sim.payload()(5), -2.0 * kGravity * 0.1, 1e-6);
  EXPECT_GT(sim.robot(0)(RobotDims::kV + 2), 0.0);
}

TEST(TeamPlanner, FlatTwoRobotRunCarriesThePayloadToItsGoal) {
  PayloadPose goal;
  goal.position = Vec3(1.0, 0.2, 0.0);
  goal.yaw = 0.3;
  Loop loop(50, 0.02, goal);
  const double period = 0.02;
  const double t_end = loop.setup.reference.end_time() + 2.5;
  int failures = 0;
  while (loop.sim->time() < t_end) failures += loop.Period(period) == AdmmStatus::kSubproblemFailed ? 1 : 0;
  const PayloadState& x0 = loop.sim->payload();
  const double pos_err = (x0.segment<2>(0) - goal.position.head<2>()).norm();
  const double yaw_err = std::abs(WrapAngle(x0(6) - goal.yaw));
  std::printf("goal error %.4f m, %.3f deg; final x0 = [%.3f %.3f %.3f], residual %.2e\n", pos_err,
              yaw_err * 180.0 / 3.14159265358979323846, x0(0), x0(1), x0(2), loop.planner->stats().admm.residual);
  EXPECT_LT(pos_err, 0.1);
  EXPECT_LT(yaw_err, 5.0 * 3.14159265358979323846 / 180.0);
  EXPECT_EQ(failures, 0);
  // Height held within the payload's barrier band; no tipping.
  EXPECT_GT(x0(2), 0.6);
  EXPECT_LT(x0(2), 1.0);
  EXPECT_LT(std::abs(x0(7)) + std::abs(x0(8)), 0.2);
}

TEST(TeamPlanner, ClosedLoopIsDeterministic) {
  PayloadPose goal;
  goal.position = Vec3(0.4, 0.0, 0.0);
  Loop a(50, 0.02, goal), b(50, 0.02, goal);
  for (int s = 0; s < 40; ++s) {
    (void)a.Period(0.02);
    (void)b.Period(0.02);
  }
  EXPECT_EQ(a.sim->payload(), b.sim->payload());
  EXPECT_EQ(a.sim->robot(1), b.sim->robot(1));
}

TEST(TeamPlanner, WholeDistributedMpcSolveAllocatesNothing) {
  PayloadPose goal;
  goal.position = Vec3(1.0, 0.0, 0.0);
  Loop loop(50, 0.02, goal);
  loop.setup.admm.tolerance = 0.0;
  std::string err;
  TeamSetup s = loop.setup;
  s.admm.tolerance = 0.0;  // both ADMM iterations every solve
  loop.planner = MakeTeamPlanner(s, &err);
  ASSERT_NE(loop.planner, nullptr) << err;
  (void)loop.Period(0.02);  // first window: cold start outside the guard
  const TeamMeasurement m = loop.Measure();
  AdmmStatus st;
  {
    aclm::testing::AllocGuard guard;
    st = loop.planner->Solve(m);  // shift, context refill, projection, two ADMM iterations
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_EQ(st, AdmmStatus::kMaxIterations);
  EXPECT_EQ(loop.planner->stats().admm.iterations, 2);
  EXPECT_GT(loop.planner->stats().admm.robots_ns, 0);
}

TEST(TeamPlanner, RefusesSizesThatAreNotCompiled) {
  Terrain terrain = StandardFlatTerrain();
  TeamSetup s;
  s.terrain = &terrain;
  s.team.robots = 5;
  std::string err;
  EXPECT_EQ(MakeTeamPlanner(s, &err), nullptr);
  EXPECT_NE(err.find("5 robot"), std::string::npos) << err;
  s.team.robots = 2;
  s.nodes = 70;
  EXPECT_EQ(MakeTeamPlanner(s, &err), nullptr);
  EXPECT_NE(err.find("N = 70"), std::string::npos) << err;
}

}  // namespace
}  // namespace aclm::planning
