// The operator reset end to end (docs/reliability.md "Operator stop, reset and re-arming"): a
// whole lockstep run on the simulated HAL whose robot 0 drivers latch a fault (the HAL-fault
// drill, as the CAN fault ladder latches damping); an operator sends a reset over LCM the moment
// the fault transition is published; the reset reaches RobotHal::ResetFault, the robot leaves
// fault for damping, and it re-arms (stand-up, ready, carry) only with --auto-rearm.
#include <sys/time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <aclmlcm/lcmt_command_ack.hpp>
#include <aclmlcm/lcmt_mode_request.hpp>
#include <aclmlcm/lcmt_mode_transition.hpp>
#include <atomic>
#include <cstdlib>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <thread>

#include "aclm/firmware/core/lcm_subscription.h"
#include "aclm/firmware/runtime/team_runtime.h"
#include "aclm/firmware/core/telemetry.h"

namespace aclm::firmware {
namespace {

std::int64_t WallMicros() {
  timeval tv{};
  gettimeofday(&tv, nullptr);
  return static_cast<std::int64_t>(tv.tv_sec) * 1'000'000 + tv.tv_usec;
}

// The operator: on robot 0's transition to fault, one reset request for the team.
struct Operator {
  lcm::LCM* lcm = nullptr;
  bool reset_sent = false;
  int acks_accepted = 0;
  void OnTransition(const aclmlcm::lcmt_mode_transition& m) {
    if (reset_sent || m.robot != 0 || m.to_mode != static_cast<std::int8_t>(Mode::kFault)) return;
    aclmlcm::lcmt_mode_request r{};
    r.utime = WallMicros();
    r.seq = 1;
    r.robot = -1;
    r.request = static_cast<std::int8_t>(OperatorRequest::kReset);
    reset_sent = lcm->publish(kChannelModeRequest, &r) == 0;
  }
  void OnAck(const aclmlcm::lcmt_command_ack& a) {
    if (a.accepted) ++acks_accepted;
  }
};

class ResetRun : public ::testing::TestWithParam<bool> {};

TEST_P(ResetRun, ResetAfterAHalFaultCallsResetFaultAndReArmsOnlyWhenOptedIn) {
  const bool rearm = GetParam();
  const std::string url = "udpm://239.255.76.70:" + std::to_string(7700 + (::getpid() % 200)) + "?ttl=0";
  lcm::LCM lcm(url);
  if (!lcm.good()) GTEST_SKIP() << "no UDP multicast route on this machine";
  Operator op;
  op.lcm = &lcm;
  const LcmSubscription<aclmlcm::lcmt_mode_transition> transitions(lcm, kChannelTransition, &Operator::OnTransition,
                                                                   &op);
  const LcmSubscription<aclmlcm::lcmt_command_ack> acks(lcm, kChannelAck, &Operator::OnAck, &op);
  std::atomic<bool> done{false};
  std::thread listener([&] {
    while (!done.load()) (void)lcm.handleTimeout(20);
  });

  RunOptions o;
  o.hal = "sim";
  o.clock = "sim";
  o.duration = 6.0;
  const char* s = std::getenv("ACLM_SOURCE_DIR");
  o.config_dirs = {std::string(s ? s : ".") + "/firmware/config"};
  o.lcm_url = url;
  o.quiet = true;
  o.hal_fault_drill_at = 1.0;
  o.auto_rearm = rearm;
  RunResult r;
  const int rc = RunTeam(o, &r);
  done.store(true);
  listener.join();
  EXPECT_EQ(rc, kExitOk);  // no robot ends in fault
  ASSERT_TRUE(op.reset_sent);
  EXPECT_EQ(op.acks_accepted, 1);

  std::int64_t fault_at = -1, reset_at = -1, carry_again_at = -1;
  for (const Transition& t : r.transitions) {
    if (t.robot != 0) continue;
    if (t.to == Mode::kFault && fault_at < 0) {
      fault_at = t.t_ns;
      EXPECT_EQ(t.why, Trigger::kHalFault);
      // The HAL's own account of its fault is in the reason (the CAN backend names the rung of
      // its fault ladder there; the simulated drivers their lifecycle).
      EXPECT_STREQ(t.reason.data(), "HAL fault: robot 0 lifecycle fault (last status fault)");
    }
    if (fault_at >= 0 && t.from == Mode::kFault && t.to == Mode::kDamping) {
      reset_at = t.t_ns;
      EXPECT_EQ(t.why, Trigger::kOperatorReset);
    }
    if (reset_at >= 0 && t.to == Mode::kCarry) carry_again_at = t.t_ns;
  }
  ASSERT_GE(fault_at, 1'000'000'000);
  EXPECT_LE(fault_at, 1'004'000'000);
  ASSERT_GT(reset_at, fault_at) << "the reset did not bring robot 0 out of fault";
  EXPECT_EQ(r.robot[0].hal_resets, 1);  // ResetFault + Activate on robot 0's wbc thread
  EXPECT_EQ(r.robot[1].hal_resets, 0);  // its HAL held no fault
  if (rearm) {
    EXPECT_GT(carry_again_at, reset_at) << "--auto-rearm: the team should carry again";
    EXPECT_EQ(r.robot[0].final_mode, Mode::kCarry);
  } else {
    EXPECT_EQ(carry_again_at, -1) << "re-armed by itself without --auto-rearm";
    EXPECT_EQ(r.robot[0].final_mode, Mode::kDamping);
  }
}

INSTANTIATE_TEST_SUITE_P(AutoRearm, ResetRun, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& p) { return p.param ? "Opted" : "Off"; });

}  // namespace
}  // namespace aclm::firmware
