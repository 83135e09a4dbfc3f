// The MPC loop (firmware/src/runtime/mpc_loop.cc) alone, on the reference plan source and two
// hand-filled robot observations (no threads, no simulator): observe → solve → publish under
// the allocation guard, one slice in each robot's buffer; a non-finite observation is counted
// and never solved or published.
#include "aclm/firmware/runtime/mpc_loop.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "aclm/testing/alloc_guard.h"

namespace aclm::firmware {
namespace {

class MpcLoopTest : public ::testing::Test {
 protected:
  static constexpr int kRobots = 2;
  void SetUp() override {
    std::array<control::RobotNominal, kRobots> nominal{};
    for (int i = 0; i < kRobots; ++i) {
      control::RobotNominal& n = nominal[static_cast<std::size_t>(i)];
      const double y = i == 0 ? 0.8 : -0.8;
      n.p_com = Eigen::Vector3d(0.0, y, 0.48);
      n.p_foot = {Eigen::Vector3d(0.3, y + 0.15, 0.02), Eigen::Vector3d(0.3, y - 0.15, 0.02),
                  Eigen::Vector3d(-0.3, y + 0.15, 0.02), Eigen::Vector3d(-0.3, y - 0.15, 0.02)};
      n.p_hand = Eigen::Vector3d(0.0, y * 0.5, 0.7);
    }
    ReferenceSourceSettings rs;
    rs.reference.nodes = 50;
    L_ = std::make_unique<MpcLoop>();
    L_->source = MakeReferencePlanSource(rs, nominal.data(), kRobots);
    L_->plan = std::make_unique<control::Plan>();
    L_->config.robots = kRobots;
    for (int i = 0; i < kRobots; ++i) {
      const auto k = static_cast<std::size_t>(i);
      L_->links.observed_in[k] = &observed_[k];
      L_->links.plan_out[k] = &plan_in_[k];
      // What robot i's loop would publish: at its nominal pose, stamps 20 ms and 18 ms.
      ObservedRobot& o = observed_[k].WriteSlot();
      o = ObservedRobot{};
      o.stamp_ns = i == 0 ? 20'000'000 : 18'000'000;
      const control::RobotNominal& n = nominal[k];
      for (int a = 0; a < 3; ++a) {
        const auto ak = static_cast<std::size_t>(a);
        o.p_WB[ak] = n.p_com(a);
        o.p_WCom[ak] = n.p_com(a);
        o.p_WHand[ak] = n.p_hand(a);
        for (int f = 0; f < hal::kFeet; ++f) o.p_WFoot[static_cast<std::size_t>(f)][ak] = n.p_foot[static_cast<std::size_t>(f)](a);
      }
      observed_[k].Publish();
    }
    L_->links.telemetry = &slots_;
    L_->links.now_ns = &now_ns_;
    L_->links.black_box = &box_;
  }
  // The one record the black box holds (ASSERTs that there is exactly one).
  MpcRecord OnlyRecord() {
    std::vector<MpcRecord> recs(box_.capacity());
    EXPECT_EQ(box_.Snapshot(recs.data()), 1u);
    return recs[0];
  }
  BlackBoxRing<MpcRecord> box_{BlackBox::CapacityFor(10'000'000)};
  std::array<base::TripleBuffer<ObservedRobot>, kRobots> observed_{};
  std::array<base::TripleBuffer<RobotPlanMsg>, kRobots> plan_in_{};
  TelemetrySlots slots_;
  std::atomic<std::int64_t> now_ns_{20'000'000};
  std::unique_ptr<MpcLoop> L_;
};

TEST_F(MpcLoopTest, ObservesSolvesAndPublishesASliceToEachRobotWithoutAllocating) {
  ASSERT_TRUE(L_->source);
  std::int64_t allocations = 0;
  {
    testing::AllocGuard guard;
    MpcObserve(L_.get());
    MpcSolveOnce(L_.get());
    MpcPublishPlan(L_.get());
    allocations = guard.allocations();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(L_->obs.stamp_ns, 20'000'000);  // the newest robot's stamp
  EXPECT_EQ(L_->obs.robots, kRobots);
  EXPECT_EQ(L_->solves, 1);
  EXPECT_EQ(L_->failures, 0);
  EXPECT_TRUE(L_->publishable);
  EXPECT_EQ(L_->plans_published.load(), 1);
  EXPECT_EQ(L_->plan_stamp_ns.load(), L_->plan->stamp_ns);
  ASSERT_GT(L_->plan->nodes, 1);
  for (int i = 0; i < kRobots; ++i) {
    const auto k = static_cast<std::size_t>(i);
    ASSERT_TRUE(plan_in_[k].Update()) << "robot " << i;
    const RobotPlanMsg& m = plan_in_[k].Read();
    EXPECT_EQ(m.solve_index, 1);
    EXPECT_EQ(m.nodes, L_->plan->nodes);
    EXPECT_EQ(m.stamp_ns, L_->plan->stamp_ns);
    // Robot i's own slice: its trajectory starts at its own CoM (±0.8 m apart in y).
    EXPECT_EQ(m.robot.x[0], L_->plan->robot[k].x[0]);
  }
  EXPECT_NE(plan_in_[0].Read().robot.x[0], plan_in_[1].Read().robot.x[0]);
  const MpcRecord r = OnlyRecord();
  EXPECT_EQ(r.t_ns, 20'000'000);
  EXPECT_EQ(r.solve, 1);
  EXPECT_EQ(r.outcome, kMpcPublishable);
  EXPECT_GT(r.solve_ns, 0);
}

TEST_F(MpcLoopTest, NonFiniteObservationIsCountedNeverSolvedOrPublished) {
  ObservedRobot& o = observed_[1].WriteSlot();
  o = ObservedRobot{};
  o.stamp_ns = 22'000'000;
  o.p_WB[2] = std::numeric_limits<double>::quiet_NaN();
  observed_[1].Publish();
  testing::AllocGuard guard;
  MpcObserve(L_.get());
  MpcSolveOnce(L_.get());
  MpcPublishPlan(L_.get());
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_EQ(L_->solves, 1);
  EXPECT_EQ(L_->failures, 1);
  EXPECT_EQ(L_->rejected_observations, 1);
  EXPECT_FALSE(L_->publishable);
  EXPECT_EQ(L_->plans_published.load(), 0);
  EXPECT_EQ(L_->plan_stamp_ns.load(), -1);
  EXPECT_FALSE(plan_in_[0].Update());
  const MpcRecord r = OnlyRecord();
  EXPECT_EQ(r.t_ns, 22'000'000);
  EXPECT_EQ(r.outcome, kMpcRejectedObservation);
  EXPECT_TRUE(std::isnan(r.residual));
}

}  // namespace
}  // namespace aclm::firmware
