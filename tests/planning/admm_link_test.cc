// The ADMM iterates through a link (admm_link.h): a lossless link changes nothing, a lossy one
// substitutes the sender's previous message and counts it.
#include "aclm/planning/admm_link.h"

#include <gtest/gtest.h>

#include <array>
#include <cstring>

#include "aclm/planning/admm.h"
#include "aclm/planning/gait.h"
#include "aclm/planning/reference.h"
#include "aclm/planning/standard_problems.h"

namespace aclm::planning {
namespace {

// A link with one mailbox per (direction, robot), dropping the messages `drop` says to.
class TestLink final : public AdmmLink {
 public:
  static constexpr int kMax = 4096;
  bool (*drop)(LinkDirection, const IterateStamp&) = [](LinkDirection, const IterateStamp&) { return false; };
  int sent = 0, received = 0, refused = 0;
  void Send(LinkDirection d, const IterateStamp& s, const double* v, int n) noexcept override {
    ++sent;
    Box& b = box_[static_cast<std::size_t>(d)][static_cast<std::size_t>(s.robot)];
    b.full = !drop(d, s);
    b.stamp = s;
    std::memcpy(b.values.data(), v, sizeof(double) * static_cast<std::size_t>(n));
  }
  bool Receive(LinkDirection d, const IterateStamp& s, double* v, int n) noexcept override {
    Box& b = box_[static_cast<std::size_t>(d)][static_cast<std::size_t>(s.robot)];
    const bool ok = b.full && b.stamp.solve == s.solve && b.stamp.iteration == s.iteration;
    b.full = false;
    if (!ok) {
      ++refused;
      return false;
    }
    ++received;
    std::memcpy(v, b.values.data(), sizeof(double) * static_cast<std::size_t>(n));
    return true;
  }

 private:
  struct Box {
    bool full = false;
    IterateStamp stamp;
    std::array<double, kMax> values{};
  };
  std::array<std::array<Box, kMaxRobots>, 2> box_{};
};

struct Team {
  Terrain terrain = StandardFlatTerrain();
  WaypointReference ref;
  GaitParams gp;
  Team() {
    PayloadPose wp[2];
    wp[1].position = Vec3(1.0, 0, 0);
    ref.Set(wp, 2, 0.0, ReferenceParams{});
  }
};

static_assert(kCouplingValues<50> <= TestLink::kMax && kIterateValues<50> <= TestLink::kMax);

TEST(AdmmLink, LosslessLinkGivesTheSamePlanBitForBit) {
  Team f;
  auto a = MakeFlatTeam<2, 50>(&f.terrain, f.ref, f.gp, 0.02);
  auto b = MakeFlatTeam<2, 50>(&f.terrain, f.ref, f.gp, 0.02);
  TestLink link;
  b->link = &link;
  for (int solve = 0; solve < 3; ++solve) {
    ASSERT_EQ(a->Solve(), b->Solve());
    for (int k = 0; k <= 50; ++k) ASSERT_EQ(a->PayloadX(k), b->PayloadX(k)) << "solve " << solve << " node " << k;
    for (int i = 0; i < 2; ++i) {
      for (int k = 0; k < 50; ++k) ASSERT_EQ(a->RobotU(i, k), b->RobotU(i, k)) << i << " " << k;
    }
    EXPECT_EQ(a->stats.residual, b->stats.residual);
    a->ShiftWarmStart(0.02);
    b->ShiftWarmStart(0.02);
    a->ProjectInputs();
    b->ProjectInputs();
  }
  // Per solve: R warm starts, then per iteration R couplings and R iterates.
  EXPECT_EQ(link.sent, 3 * (2 + 2 * 2 * a->settings.max_iterations));
  EXPECT_EQ(link.received, link.sent);
  EXPECT_EQ(b->stats.couplings_missed + b->stats.iterates_missed, 0);
}

TEST(AdmmLink, ALostIterateIsReplacedByThePreviousOneAndCounted) {
  Team f;
  auto a = MakeFlatTeam<2, 50>(&f.terrain, f.ref, f.gp, 0.02);
  TestLink link;
  a->link = &link;
  a->settings.max_iterations = 4;
  a->settings.tolerance = 0.0;
  // Robot 1's iterate of iteration 2 and robot 0's coupling of iteration 1 never arrive.
  link.drop = [](LinkDirection d, const IterateStamp& s) {
    return (d == LinkDirection::kToCoordinator && s.robot == 1 && s.iteration == 2) ||
           (d == LinkDirection::kToRobot && s.robot == 0 && s.iteration == 1);
  };
  (void)a->Solve();
  EXPECT_EQ(a->stats.iterates_missed, 1);
  EXPECT_EQ(a->stats.couplings_missed, 1);
  EXPECT_EQ(a->stats.iterations, 4);
  EXPECT_TRUE(std::isfinite(a->stats.residual));
  // The same solve with everything delivered: robot 0 solved iteration 1 with the coupling
  // of iteration 0 above, so the plans differ.
  auto full = MakeFlatTeam<2, 50>(&f.terrain, f.ref, f.gp, 0.02);
  full->settings = a->settings;
  (void)full->Solve();
  EXPECT_NE(full->RobotU(0, 10), a->RobotU(0, 10));
  for (int i = 0; i < 2; ++i) {
    for (int k = 0; k < 50; ++k) EXPECT_TRUE(a->RobotU(i, k).allFinite()) << i << " " << k;
  }
}

TEST(AdmmLink, ARobotThatNeverHeardTheCoordinatorKeepsItsWarmStart) {
  Team f;
  auto a = MakeFlatTeam<2, 50>(&f.terrain, f.ref, f.gp, 0.02);
  TestLink link;
  a->link = &link;
  link.drop = [](LinkDirection d, const IterateStamp& s) { return d == LinkDirection::kToRobot && s.robot == 1; };
  const RobotOcpInput u_before = a->RobotU(1, 10);
  (void)a->Solve();
  EXPECT_EQ(a->stats.couplings_missed, a->stats.iterations);
  EXPECT_EQ(a->RobotU(1, 10), u_before);      // no coupling ever: nothing to solve against
  EXPECT_NE(a->RobotU(0, 10), u_before);      // robot 0 heard and solved (its own plan moved)
}

TEST(AdmmLink, ACoordinatorThatNeverHeardARobotKeepsThePayloadAndFailsTheSolve) {
  Team f;
  auto a = MakeFlatTeam<2, 50>(&f.terrain, f.ref, f.gp, 0.02);
  TestLink link;
  a->link = &link;
  // Robot 1's iterates never arrive: the coordinator's copy of it is no iterate at all, so
  // the payload must not be planned against it (it would be a robot at the origin pulling
  // with zero force).
  link.drop = [](LinkDirection d, const IterateStamp& s) { return d == LinkDirection::kToCoordinator && s.robot == 1; };
  const PayloadState x_before = a->PayloadX(20);
  EXPECT_EQ(a->Solve(), AdmmStatus::kSubproblemFailed);
  EXPECT_EQ(a->PayloadX(20), x_before);
  EXPECT_EQ(a->stats.iterates_missed, 1 + a->stats.iterations);
  // Once it is heard (here: from the next solve on), the team plans again.
  link.drop = [](LinkDirection, const IterateStamp&) { return false; };
  EXPECT_NE(a->Solve(), AdmmStatus::kSubproblemFailed);
  EXPECT_NE(a->PayloadX(20), x_before);
}

TEST(AdmmLink, MessageSizesPerHorizon) {
  // The flat layouts: what an LCM message must carry per iteration and robot.
  EXPECT_EQ(kCouplingValues<100>, 6 * 101 + 6 * 100 + 2);
  EXPECT_EQ(kCouplingWindowOffset<50>, kCouplingValues<50> - 2);
  EXPECT_EQ(kIterateValues<100>, 6 * 101 + 6 * 100 + 1);
  EXPECT_EQ(kIterateStatusOffset<50>, kIterateValues<50> - 1);
}

// Both teams open a first window at t = 0 and a second at t = 0.02 s (what the MPC loop does,
// team_planner.h), from the same measured robot states.
void OpenWindow(AdmmTeam<2, 50>* t, double time) {
  for (AdmmRobot<50>& r : t->robots) r.x_now = r.ctx[0].x_ref;
  if (time > 0.0) t->ShiftCoordinator(0.02);
  t->OpenWindow(time, time > 0.0 ? WindowMode::kShift : WindowMode::kRestart);
}

TEST(AdmmLink, ARobotRefillsItsOwnContextsFromItsShiftedCoupling) {
  Team f;
  auto a = MakeFlatTeam<2, 50>(&f.terrain, f.ref, f.gp, 0.02);
  OpenWindow(a.get(), 0.0);
  (void)a->Solve();
  OpenWindow(a.get(), 0.02);
  (void)a->Solve();
  // What the robot's own refill (from its latest coupling, shifted) gave it equals a refill
  // from the coordinator's shifted payload trajectory (what the one-process MPC loop used to
  // do for every robot).
  auto b = MakeFlatTeam<2, 50>(&f.terrain, f.ref, f.gp, 0.02);
  OpenWindow(b.get(), 0.0);
  (void)b->Solve();
  b->ShiftCoordinator(0.02);
  std::array<PayloadState, 51> px;
  for (int k = 0; k <= 50; ++k) px[static_cast<std::size_t>(k)] = b->PayloadX(k);
  std::array<RobotNodeContext, 51> expect;
  const RobotOcpState x_now = b->robots[1].ctx[0].x_ref;
  FillRobotContexts(b->team, 1, GaitSchedule(f.gp), f.terrain, f.ref, false, 0.02, 0.02, 50, px.data(), expect.data(),
                    &x_now);
  const AdmmRobot<50>& r = a->robots[1];
  EXPECT_EQ(r.window_solve, 2);
  for (int k = 0; k <= 50; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    ASSERT_EQ(r.ctx[uk].t, expect[uk].t) << k;
    ASSERT_EQ(r.ctx[uk].mode, expect[uk].mode) << k;
    ASSERT_EQ(r.ctx[uk].x_ref, expect[uk].x_ref) << k;
    ASSERT_EQ(r.ctx[uk].swing.z, expect[uk].swing.z) << k;
  }
}

TEST(AdmmLink, ARobotThatMissedACouplingSolvesAgainstItsLatestShiftedToTheWindow) {
  Team f;
  auto a = MakeFlatTeam<2, 50>(&f.terrain, f.ref, f.gp, 0.02);
  TestLink link;
  a->link = &link;
  OpenWindow(a.get(), 0.0);
  (void)a->Solve();
  link.drop = [](LinkDirection d, const IterateStamp& s) {
    return d == LinkDirection::kToRobot && s.robot == 1 && s.iteration == 0;
  };
  OpenWindow(a.get(), 0.02);
  EXPECT_NE(a->Solve(), AdmmStatus::kSubproblemFailed);
  EXPECT_EQ(a->stats.couplings_missed, 1);
  EXPECT_EQ(a->stats.iterates_missed, 0);  // it answered anyway
  const AdmmRobot<50>& r = a->robots[1];
  EXPECT_EQ(r.window_solve, 2);
  EXPECT_DOUBLE_EQ(r.ctx[0].t, 0.02);
  EXPECT_EQ(r.x_init, r.x_now);
  for (int k = 0; k < 50; ++k) EXPECT_TRUE(a->RobotU(1, k).allFinite()) << k;
  EXPECT_EQ(r.coupling_solve, 2);  // iteration 1's coupling arrived
}

TEST(AdmmLink, ARobotThatHearsNothingStillOpensItsWindowsOnItsOwnClock) {
  Team f;
  auto a = MakeFlatTeam<2, 50>(&f.terrain, f.ref, f.gp, 0.02);
  TestLink link;
  a->link = &link;
  OpenWindow(a.get(), 0.0);
  (void)a->Solve();
  const RobotOcpState x5 = a->robots[1].sqp.x[5];
  const std::array<double, kCouplingValues<50>> c = a->robots[1].coupling_rx;
  link.drop = [](LinkDirection d, const IterateStamp& s) { return d == LinkDirection::kToRobot && s.robot == 1; };
  OpenWindow(a.get(), 0.02);
  (void)a->Solve();
  // Its contexts and warm start are the new window's (t = 0.02 s, one node on), so the plan
  // published for it at t0 = 0.02 s is consistent; it solved against its latest coupling,
  // shifted one node too.
  const AdmmRobot<50>& r = a->robots[1];
  EXPECT_EQ(r.window_solve, 2);
  EXPECT_DOUBLE_EQ(r.ctx[0].t, 0.02);
  EXPECT_EQ(r.coupling_solve, 1);
  for (int j = 0; j < 6; ++j) EXPECT_EQ(r.coupling_rx[static_cast<std::size_t>(j)], c[static_cast<std::size_t>(6 + j)]) << j;
  EXPECT_NE(r.sqp.x[4], x5);  // it solved (against the shifted coupling)
  EXPECT_EQ(a->stats.couplings_missed, a->stats.iterations);
}

TEST(AdmmLink, ACouplingOfAnOlderWindowIsNotAnswered) {
  Team f;
  auto a = MakeFlatTeam<2, 50>(&f.terrain, f.ref, f.gp, 0.02);
  OpenWindow(a.get(), 0.0);
  (void)a->Solve();
  AdmmRobot<50>& r = a->robots[0];
  r.OpenWindow(0.02, WindowMode::kShift, 2);  // robot 0's clock is ahead of the coordinator's
  const RobotOcpState x3 = r.sqp.x[3];
  const std::array<double, kCouplingValues<50>> latest = r.coupling_rx;
  std::array<double, kCouplingValues<50>> late = latest;
  late[0] += 1.0;
  EXPECT_FALSE(r.Answer(IterateStamp{1, 1, 0}, late.data(), a->settings));  // solve 1's late coupling
  EXPECT_EQ(r.window_solve, 2);
  EXPECT_EQ(r.sqp.x[3], x3);           // not solved against it
  EXPECT_EQ(r.coupling_rx, latest);    // nor kept
}

}  // namespace
}  // namespace aclm::planning
