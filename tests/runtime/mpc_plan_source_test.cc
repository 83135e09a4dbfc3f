// The distributed MPC as the runtime's plan source: an observation of the team standing at
// its formation gives a plan for every robot (finite, hands on the planned handles, contacts
// from the gait); Compute allocates nothing on the calling thread; a NaN observation is a
// failure, never a plan; an LCM goal re-plans towards it.
#include "aclm/firmware/plan/mpc_plan_source.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "aclm/testing/alloc_guard.h"
#include "standing_team.h"

namespace aclm::firmware {
namespace {

struct Fixture {
  PlannerScene scene;
  std::unique_ptr<PlanSource> source;
  PlanObservation obs;
  std::unique_ptr<control::Plan> plan = std::make_unique<control::Plan>();
  PayloadPlan payload;
  PlanSolveInfo info;

  Fixture() {
    const char* src = std::getenv("ACLM_SOURCE_DIR");
    EXPECT_NE(src, nullptr) << "run through ctest (ACLM_SOURCE_DIR)";
    const ConfigSearchPath search({std::string(src != nullptr ? src : ".") + "/firmware/config"}, "");
    scene = MakePlannerScene(ResolveScenario(search, "two-robots-flat-box"), planning::SolverKind::kDistributed);
    std::array<control::RobotNominal, 2> nominal{};
    testing::StandingTeam(scene.setup, 2, &obs, nominal.data());
    std::string error;
    source = MakeMpcPlanSource(std::move(scene), MpcSourceSettings{}, nominal.data(), 2, &error);
    EXPECT_NE(source, nullptr) << error;
  }
  PlanSourceStatus Step(double t) {
    obs.t = t;
    obs.stamp_ns = static_cast<std::int64_t>(t * 1e9);
    return source->Compute(obs, plan.get(), &payload, &info);
  }
};

TEST(MpcPlanSource, PlansEveryRobotWithoutAllocating) {
  Fixture f;
  ASSERT_EQ(f.Step(0.0), PlanSourceStatus::kOk);
  PlanSourceStatus st;
  {
    aclm::testing::AllocGuard guard;
    st = f.Step(0.01);
    EXPECT_EQ(guard.allocations(), 0);
  }
  ASSERT_EQ(st, PlanSourceStatus::kOk);
  EXPECT_EQ(f.info.admm_iterations, 2);
  EXPECT_GT(f.info.payload_ns, 0);
  EXPECT_EQ(f.plan->nodes, 100);
  EXPECT_EQ(f.plan->robots, 2);
  EXPECT_STREQ(f.source->name(), "distributed-mpc");
  int swing = 0;
  for (int i = 0; i < 2; ++i) {
    const control::RobotPlan& rp = f.plan->robot[static_cast<std::size_t>(i)];
    EXPECT_TRUE(rp.hand_task);
    for (int k = 0; k < f.plan->nodes; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      ASSERT_TRUE(rp.x[kk].allFinite() && rp.u[kk].allFinite()) << i << " " << k;
      for (int j = 0; j < 4; ++j) swing += rp.contact[kk][static_cast<std::size_t>(j)] ? 0 : 1;
    }
    // Node 0 starts at the observation (CoM within 2 cm), the hand target on the handle.
    EXPECT_LT(std::abs(rp.x[0](0) - f.obs.robot[static_cast<std::size_t>(i)].p_WCom[0]), 0.02);
    EXPECT_LT(std::abs(rp.p_hand[0].z() - f.obs.robot[static_cast<std::size_t>(i)].p_WHand[2]), 0.02);
    // Each robot carries about half the 3 kg payload: the handle pulls it down.
    EXPECT_LT(rp.u[10](26), -0.25 * 3.0 * 9.81) << i;
  }
  EXPECT_GT(swing, 0);  // the trot is planned
}

TEST(MpcPlanSource, NanObservationIsAFailureNeverAPlan) {
  Fixture f;
  ASSERT_EQ(f.Step(0.0), PlanSourceStatus::kOk);
  f.obs.robot[1].p_WCom[2] = std::nan("");
  EXPECT_EQ(f.Step(0.01), PlanSourceStatus::kFailed);
  f.obs.robot[1].p_WCom[2] = 0.49;
  f.obs.robot[0].p_WHand[0] = std::nan("");
  EXPECT_EQ(f.Step(0.02), PlanSourceStatus::kFailed);
}

TEST(MpcPlanSource, GoalReplansTowardsIt) {
  Fixture f;
  ASSERT_EQ(f.Step(0.0), PlanSourceStatus::kOk);
  const double y_before = f.payload.pose[99][1];
  ASSERT_TRUE(f.source->SetGoal({1.0, 1.5, 0.8}, 0.4, 0.0, 0.01));
  for (int s = 1; s <= 5; ++s) ASSERT_EQ(f.Step(0.01 * s), PlanSourceStatus::kOk);
  // The scenario goes along +x; the new goal lies to the left: the plan's end turns there.
  EXPECT_GT(f.payload.pose[99][1], y_before + 0.05);
  EXPECT_GT(f.payload.pose[99][3], 0.0);
}

}  // namespace
}  // namespace aclm::firmware
