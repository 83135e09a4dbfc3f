// The robots' subproblems outside the coordinator (runtime/remote_subproblem.h,
// plan/remote_robots.h): a coordinator's MPC whose two robots answer from their own loops —
// each with its own plan source, over UDP on loopback, windows and slices on a team bus —
// gives the plans of the same MPC with both robots in it, bit for bit, and neither side
// allocates once running. (The processes of `aclm launch` run exactly this; here the robots'
// loops are threads, so that the allocation guard can watch them.)
#include "aclm/firmware/runtime/remote_subproblem.h"

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <memory>
#include <thread>

#include <gtest/gtest.h>

#include "aclm/firmware/config/config.h"
#include "aclm/firmware/plan/mpc_plan_source.h"
#include "aclm/testing/alloc_guard.h"
#include "standing_team.h"

namespace aclm::firmware {
namespace {

constexpr int kRobots = 2;

PlannerScene Scene() {
  const char* src = std::getenv("ACLM_SOURCE_DIR");
  EXPECT_NE(src, nullptr) << "run through ctest (ACLM_SOURCE_DIR)";
  const ConfigSearchPath search({std::string(src != nullptr ? src : ".") + "/firmware/config"}, "");
  return MakePlannerScene(ResolveScenario(search, "two-robots-flat-box"), planning::SolverKind::kDistributed);
}

// The team standing at its formation (standing_team.h).
struct Team {
  PlanObservation obs;
  std::array<control::RobotNominal, kRobots> nominal{};
  Team() {
    const PlannerScene scene = Scene();
    testing::StandingTeam(scene.setup, kRobots, &obs, nominal.data());
  }
};

UdpLinkConfig LinkConfig() {
  UdpLinkConfig c;
  c.net.group = "239.255.76.90";
  c.net.port = 7900 + static_cast<int>(::getpid() % 300);
  c.channel_prefix = "ACLM_TEST_REMOTE_" + std::to_string(::getpid());
  c.deadline = 5.0;
  return c;
}

void ExpectSamePlans(const control::Plan& a, const control::Plan& b, int step) {
  ASSERT_EQ(a.nodes, b.nodes);
  for (int i = 0; i < kRobots; ++i) {
    const control::RobotPlan& x = a.robot[static_cast<std::size_t>(i)];
    const control::RobotPlan& y = b.robot[static_cast<std::size_t>(i)];
    for (int k = 0; k < a.nodes; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      ASSERT_EQ(x.x[kk], y.x[kk]) << "step " << step << " robot " << i << " node " << k;
      ASSERT_EQ(x.u[kk], y.u[kk]) << "step " << step << " robot " << i << " node " << k;
      ASSERT_EQ(x.p_hand[kk], y.p_hand[kk]) << "step " << step << " robot " << i << " node " << k;
      ASSERT_EQ(x.R_hand[kk], y.R_hand[kk]) << "step " << step << " robot " << i << " node " << k;
      ASSERT_EQ(x.contact[kk], y.contact[kk]) << "step " << step << " robot " << i << " node " << k;
    }
  }
}

TEST(RemoteSubproblem, RobotsAnsweringFromTheirOwnLoopsGiveTheInPlacePlansBitForBitWithoutAllocating) {
  Team team;
  std::string error;
  // The whole team in one plan source.
  auto local = MakeMpcPlanSource(Scene(), MpcSourceSettings{}, team.nominal.data(), kRobots, &error);
  ASSERT_TRUE(local) << error;
  // The coordinator with both robots remote, and each robot's own plan source and loop.
  auto bus = std::make_unique<TeamBus>();
  bus->robots = kRobots;
  const PlannerScene scene = Scene();
  auto coordinator_link = UdpLink::Open(LinkConfig(), UdpLinkRole::kCoordinator, 0, kRobots, scene.setup.nodes, &error);
  ASSERT_TRUE(coordinator_link) << error;
  BusRemoteRobots remote(bus.get(), kRobots, 5.0);
  MpcSourceSettings ms;
  ms.remote = &remote;
  ms.link = coordinator_link.get();
  auto coordinator = MakeMpcPlanSource(Scene(), ms, team.nominal.data(), kRobots, &error);
  ASSERT_TRUE(coordinator) << error;
  std::array<std::unique_ptr<PlanSource>, kRobots> robot_source;
  std::array<std::unique_ptr<UdpLink>, kRobots> robot_link;
  std::array<RemoteSubproblemLoop, kRobots> loop;
  std::array<std::int64_t, kRobots> robot_allocations{};
  std::atomic<bool> done{false}, abort{false}, run_over{false};
  std::array<std::thread, kRobots> threads;
  for (int i = 0; i < kRobots; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    robot_source[ii] = MakeMpcPlanSource(Scene(), MpcSourceSettings{}, team.nominal.data(), kRobots, &error);
    ASSERT_TRUE(robot_source[ii]) << error;
    ASSERT_NE(robot_source[ii]->robot_side(), nullptr);
    robot_link[ii] = UdpLink::Open(LinkConfig(), UdpLinkRole::kRobot, i, kRobots, scene.setup.nodes, &error);
    ASSERT_TRUE(robot_link[ii]) << error;
    RemoteSubproblemLoop& L = loop[ii];
    L.bus = bus.get();
    L.robot = i;
    L.side = robot_source[ii]->robot_side();
    L.link = robot_link[ii].get();
    L.stop = &done;
    L.abort = &abort;
    L.run_over = &run_over;
    L.window_seen = bus->subproblem[ii].window_event.generation();
  }
  for (int i = 0; i < kRobots; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    threads[ii] = std::thread([&, ii] {
      aclm::testing::AllocGuard guard;
      RunRemoteSubproblem(&loop[ii]);
      robot_allocations[ii] = guard.allocations();
    });
  }
  auto a = std::make_unique<control::Plan>(), b = std::make_unique<control::Plan>();
  PayloadPlan pa, pb;
  PlanSolveInfo ia, ib;
  std::int64_t coordinator_allocations = 0;
  for (int step = 0; step < 4; ++step) {
    team.obs.t = 0.01 * step;
    team.obs.stamp_ns = 10'000'000LL * step;
    ASSERT_EQ(local->Compute(team.obs, a.get(), &pa, &ia), PlanSourceStatus::kOk) << step;
    PlanSourceStatus st;
    {
      aclm::testing::AllocGuard guard;
      st = coordinator->Compute(team.obs, b.get(), &pb, &ib);
      if (step > 0) coordinator_allocations += guard.allocations();  // the first solve may set up
    }
    ASSERT_EQ(st, PlanSourceStatus::kOk) << step;
    EXPECT_EQ(ia.admm_iterations, ib.admm_iterations) << step;
    EXPECT_EQ(ia.residual, ib.residual) << step;
    ExpectSamePlans(*a, *b, step);
    for (int k = 0; k < pa.nodes; ++k) ASSERT_EQ(pa.pose[static_cast<std::size_t>(k)], pb.pose[static_cast<std::size_t>(k)]);
  }
  done.store(true);
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(coordinator_allocations, 0);
  for (int i = 0; i < kRobots; ++i) {
    EXPECT_EQ(robot_allocations[static_cast<std::size_t>(i)], 0) << "robot " << i;
    EXPECT_EQ(loop[static_cast<std::size_t>(i)].windows, 4) << "robot " << i;
    EXPECT_GE(loop[static_cast<std::size_t>(i)].answers, 4) << "robot " << i;
  }
  EXPECT_EQ(remote.slices_missed(), 0);
}

TEST(RemoteSubproblem, ASliceThatNeverComesFailsTheSolveAfterTheTimeout) {
  auto bus = std::make_unique<TeamBus>();
  BusRemoteRobots remote(bus.get(), kRobots, 0.05);
  control::RobotPlan out;
  EXPECT_FALSE(remote.TakeSlice(1, 3, 0, &out));
  EXPECT_EQ(remote.slices_missed(), 1);
  // One of another iteration is not it either; a non-finite one is refused.
  RobotSlice& s = bus->subproblem[1].slice.WriteSlot();
  s.solve = 3;
  s.iteration = 1;
  s.finite = false;
  bus->subproblem[1].slice.Publish();
  EXPECT_FALSE(remote.TakeSlice(1, 3, 0, &out));
  EXPECT_FALSE(remote.TakeSlice(1, 3, 1, &out));
}

}  // namespace
}  // namespace aclm::firmware
