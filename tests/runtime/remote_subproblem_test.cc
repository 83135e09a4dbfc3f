// The robots' subproblems outside the coordinator (runtime/remote_subproblem.h,
// plan/remote_robots.h): a coordinator's MPC whose two robots answer from their own loops —
// each with its own plan source, over UDP on loopback, windows and slice receipts on a team
// bus, each robot's slices in its own store — gives the plans of the same MPC with both robots
// in it, bit for bit, and neither side allocates once running. (The processes of `aclm launch` run exactly this; here the robots'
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

void ExpectSameSlice(const control::RobotPlan& x, const control::RobotPlan& y, int nodes, int step, int i) {
  for (int k = 0; k < nodes; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      ASSERT_EQ(x.x[kk], y.x[kk]) << "step " << step << " robot " << i << " node " << k;
      ASSERT_EQ(x.u[kk], y.u[kk]) << "step " << step << " robot " << i << " node " << k;
      ASSERT_EQ(x.p_hand[kk], y.p_hand[kk]) << "step " << step << " robot " << i << " node " << k;
      ASSERT_EQ(x.R_hand[kk], y.R_hand[kk]) << "step " << step << " robot " << i << " node " << k;
      ASSERT_EQ(x.contact[kk], y.contact[kk]) << "step " << step << " robot " << i << " node " << k;
  }
  ASSERT_EQ(x.q_gripper, y.q_gripper) << "step " << step << " robot " << i;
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
  std::array<RobotSliceStore, kRobots> slices;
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
    L.slices = &slices[ii];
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
    // The coordinator holds neither robot's slice: each robot's own store has the one the
    // coordinator's plan names, equal to the in-place plan's, with the same CBF minimum.
    ASSERT_EQ(ib.own_slices, (1u << kRobots) - 1) << step;
    EXPECT_EQ(ia.own_slices, 0u) << step;
    EXPECT_EQ(ib.slice_solve, step + 1) << step;
    EXPECT_EQ(ib.slice_iteration, ib.admm_iterations - 1) << step;
    ASSERT_EQ(a->nodes, b->nodes);
    for (int i = 0; i < kRobots; ++i) {
      const auto ii = static_cast<std::size_t>(i);
      control::RobotPlan own;
      ASSERT_TRUE(slices[ii].Take(ib.slice_solve, ib.slice_iteration, &own)) << "step " << step << " robot " << i;
      ExpectSameSlice(a->robot[ii], own, a->nodes, step, i);
      EXPECT_EQ(ia.cbf_min_each_robot[ii], ib.cbf_min_each_robot[ii]) << "step " << step << " robot " << i;
    }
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

TEST(RemoteSubproblem, AReceiptThatNeverComesFailsTheSolveAfterTheTimeout) {
  auto bus = std::make_unique<TeamBus>();
  BusRemoteRobots remote(bus.get(), kRobots, 0.05);
  RobotSliceReceipt out;
  EXPECT_FALSE(remote.TakeReceipt(1, 3, 0, &out));
  EXPECT_EQ(remote.slices_missed(), 1);
  // One of another iteration is not it either; a non-finite one is refused.
  RobotSliceReceipt& r = bus->subproblem[1].receipt.WriteSlot();
  r.solve = 3;
  r.iteration = 1;
  r.finite = false;
  bus->subproblem[1].receipt.Publish();
  EXPECT_FALSE(remote.TakeReceipt(1, 3, 0, &out));
  EXPECT_FALSE(remote.TakeReceipt(1, 3, 1, &out));
}

// Robot i's store keeps the newest kSlots slices under their ADMM stamps: the one asked for
// is found as it was put, an older one is gone, a slot being refilled is not found, and
// neither side allocates.
TEST(RobotSliceStore, KeepsTheNewestSlicesUnderTheirStampsWithoutAllocating) {
  auto store = std::make_unique<RobotSliceStore>();
  auto out = std::make_unique<control::RobotPlan>();
  std::int64_t allocations = 0;
  {
    aclm::testing::AllocGuard guard;
    for (int solve = 1; solve <= 6; ++solve) {
      for (int it = -1; it < 2; ++it) {  // the warm start has no slice: only 0 and 1
        if (it < 0) continue;
        control::RobotPlan& s = store->Reserve();
        s.q_gripper = 100.0 * solve + it;
        store->Publish(solve, it);
      }
    }
    EXPECT_TRUE(store->Take(6, 1, out.get()));
    EXPECT_EQ(out->q_gripper, 601.0);
    EXPECT_TRUE(store->Take(3, 0, out.get()));  // the 8th newest
    EXPECT_EQ(out->q_gripper, 300.0);
    EXPECT_FALSE(store->Take(2, 1, out.get()));  // overwritten
    EXPECT_FALSE(store->Take(7, 0, out.get()));  // not yet
    // The next slot (solve 3, iteration 0's) is being refilled: not found meanwhile.
    control::RobotPlan& s = store->Reserve();
    EXPECT_FALSE(store->Take(3, 0, out.get()));
    s.q_gripper = 700.0;
    store->Publish(7, 0);
    EXPECT_TRUE(store->Take(7, 0, out.get()));
    EXPECT_EQ(out->q_gripper, 700.0);
    allocations = guard.allocations();
  }
  EXPECT_EQ(allocations, 0);
}

}  // namespace
}  // namespace aclm::firmware
