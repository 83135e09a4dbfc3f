// Physics runs (--clock sim, the estimator in the loop) with the ADMM iterates over the LCM
// wire format and the simulated network ([link] transport = "lcm"; plan/network_link.h).
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "aclm/firmware/runtime/team_runtime.h"

namespace aclm::firmware {
namespace {

RunOptions Options(double duration) {
  RunOptions o;
  o.hal = "sim";
  o.clock = "sim";
  o.duration = duration;
  const char* src = std::getenv("ACLM_SOURCE_DIR");
  o.config_dirs = {std::string(src ? src : ".") + "/firmware/config"};
  o.lcm_url = "memq://";
  o.telemetry = false;
  o.quiet = true;
  o.noise = 1.0;
  return o;
}

bool AnyFault(const RunResult& r) {
  for (const Transition& t : r.transitions) {
    if (t.to == Mode::kFault || t.why == Trigger::kTeammateFault) return true;
  }
  return false;
}

TEST(LinkRun, LosslessLcmLinkGivesTheInProcessStateHash) {
  RunOptions o = Options(3.0);
  o.seed = 3;
  RunResult plain, lcm;
  ASSERT_EQ(RunTeam(o, &plain), kExitOk);
  o.link_transport = "lcm";
  ASSERT_EQ(RunTeam(o, &lcm), kExitOk);
  EXPECT_FALSE(plain.link.enabled);
  ASSERT_TRUE(lcm.link.enabled);
  EXPECT_EQ(lcm.trace_hash, plain.trace_hash);  // every iterate encoded, decoded and checked: same bits
  EXPECT_GT(lcm.link.to_robots.accepted, 0);
  EXPECT_EQ(lcm.link.to_robots.accepted, lcm.link.to_robots.sent);
  EXPECT_EQ(lcm.link.to_coordinator.accepted, lcm.link.to_coordinator.sent);
  EXPECT_EQ(lcm.link.couplings_missed + lcm.link.iterates_missed, 0);
}

TEST(LinkRun, FivePercentLossAndMillisecondDelaysStillCarryTheBoxToTheGoal) {
  RunOptions o = Options(0.0);  // the scenario's whole 25 s
  o.seed = 2;
  o.link_loss = 0.05;
  o.link_delay_ms = "0:1";
  RunResult r;
  ASSERT_EQ(RunTeam(o, &r), kExitOk);
  ASSERT_TRUE(r.link.enabled);
  EXPECT_FALSE(AnyFault(r));
  EXPECT_GT(r.link.to_robots.lost, 0);
  EXPECT_GT(r.link.couplings_missed, 0);
  EXPECT_GT(r.link.iterates_missed, 0);
  EXPECT_GT(r.link.delay_max_ms, 0.0);
  EXPECT_EQ(r.link.holds, 0);
  // The scenario's success bounds (docs/benchmarks.md): 0.05 m and 2° at the end.
  EXPECT_LT(r.goal_pos_err, 0.05);
  EXPECT_LT(r.goal_yaw_err, 2.0 * M_PI / 180.0);
}

TEST(LinkRun, APartitionedRobotHoldsTheTeamUntilItIsBackAndNothingFalls) {
  RunOptions o = Options(0.0);
  o.seed = 1;
  o.link_partition = "1:8:9";  // robot 1 cut off for 1 s mid-carry
  RunResult r;
  ASSERT_EQ(RunTeam(o, &r), kExitOk);
  ASSERT_TRUE(r.link.enabled);
  EXPECT_FALSE(AnyFault(r));
  // Every robot went to ready (hold) together because robot 1 was silent, after the window
  // opened and within silence_after plus a period or two; then the team carried on.
  int held = 0;
  std::int64_t hold_ns = -1, resume_ns = -1;
  for (const Transition& t : r.transitions) {
    if (t.why == Trigger::kLinkSilent && t.to == Mode::kReady) {
      ++held;
      if (hold_ns < 0) hold_ns = t.t_ns;
      EXPECT_NE(std::string(t.reason.data()).find("robot 1 not heard"), std::string::npos) << t.reason.data();
    }
    if (hold_ns >= 0 && resume_ns < 0 && t.to == Mode::kCarry) resume_ns = t.t_ns;
  }
  EXPECT_EQ(held, 2);
  EXPECT_EQ(r.link.holds, 1);
  EXPECT_GT(hold_ns, 8'100'000'000);
  EXPECT_LT(hold_ns, 8'200'000'000);
  EXPECT_GT(resume_ns, 9'000'000'000);
  EXPECT_GT(r.link.to_coordinator.partitioned, 0);
  for (int i = 0; i < 2; ++i) EXPECT_EQ(r.robot[static_cast<std::size_t>(i)].final_mode, Mode::kCarry) << i;
  EXPECT_LT(r.goal_pos_err, 0.05);
}

TEST(LinkRun, ALinkThatMissesMostMessagesKeepsTheTeamStandingInsteadOfToppling) {
  // 0–5 ms delays against the 2 ms deadline: about 60 % of the messages miss their iteration
  // (late), which topples the team within 0.3 s of carrying when nothing guards it
  // (docs/deployment.md). The miss share is over the limit before the team would carry.
  RunOptions o = Options(4.0);
  o.seed = 1;
  o.link_delay_ms = "0:5";
  RunResult r;
  ASSERT_EQ(RunTeam(o, &r), kExitOk);
  EXPECT_FALSE(AnyFault(r));
  EXPECT_GT(r.link.to_coordinator.late, r.link.to_coordinator.sent / 2);
  for (const Transition& t : r.transitions) EXPECT_NE(t.to, Mode::kCarry) << t.reason.data();
  for (int i = 0; i < 2; ++i) EXPECT_EQ(r.robot[static_cast<std::size_t>(i)].final_mode, Mode::kReady) << i;
}

}  // namespace
}  // namespace aclm::firmware
