// Every LCM type published and received over memq:// (in-process provider).
#include <gtest/gtest.h>

#include <aclmlcm/lcmt_command_ack.hpp>
#include <aclmlcm/lcmt_goal_command.hpp>
#include <aclmlcm/lcmt_joint_command.hpp>
#include <aclmlcm/lcmt_loop_timing.hpp>
#include <aclmlcm/lcmt_mode_request.hpp>
#include <aclmlcm/lcmt_mode_transition.hpp>
#include <aclmlcm/lcmt_robot_state.hpp>
#include <aclmlcm/lcmt_team_plan_summary.hpp>
#include <lcm/lcm-cpp.hpp>

#include "aclm/firmware/core/lcm_subscription.h"

namespace {

template <typename Msg>
class Receiver {
 public:
  void Handle(const Msg& msg) {
    last = msg;
    ++count;
  }
  Msg last{};
  int count = 0;
};

// Publishes `msg` on `channel`, handles once, returns what arrived.
template <typename Msg>
Msg RoundTrip(const Msg& msg, const std::string& channel) {
  lcm::LCM lcm("memq://");
  EXPECT_TRUE(lcm.good());
  Receiver<Msg> rx;
  const aclm::firmware::LcmSubscription<Msg> sub(lcm, channel, &Receiver<Msg>::Handle, &rx);
  EXPECT_TRUE(sub.ok());
  EXPECT_EQ(lcm.publish(channel, &msg), 0);
  EXPECT_GT(lcm.handleTimeout(1000), 0);
  EXPECT_EQ(rx.count, 1);
  return rx.last;
}

TEST(Lcm, RobotState) {
  aclmlcm::lcmt_robot_state m{};
  m.utime = 123456;
  m.seq = 7;
  m.robot = 1;
  for (int i = 0; i < 19; ++i) m.q[i] = 0.1 * i;
  m.contact[2] = 1;
  m.base_rpy[2] = -3.0;
  const auto r = RoundTrip(m, "ACLM_ROBOT_STATE_1");
  EXPECT_EQ(r.utime, 123456);
  EXPECT_EQ(r.seq, 7);
  EXPECT_EQ(r.robot, 1);
  EXPECT_DOUBLE_EQ(r.q[18], 1.8);
  EXPECT_EQ(r.contact[2], 1);
  EXPECT_DOUBLE_EQ(r.base_rpy[2], -3.0);
}

TEST(Lcm, JointCommand) {
  aclmlcm::lcmt_joint_command m{};
  m.utime = 1;
  m.seq = 2;
  m.kp[3] = 80.0;
  m.tau_ff[17] = -2.5;
  const auto r = RoundTrip(m, "ACLM_JOINT_COMMAND_0");
  EXPECT_DOUBLE_EQ(r.kp[3], 80.0);
  EXPECT_DOUBLE_EQ(r.tau_ff[17], -2.5);
  EXPECT_EQ(r.seq, 2);
}

TEST(Lcm, TeamPlanSummary) {
  aclmlcm::lcmt_team_plan_summary m{};
  m.utime = 10;
  m.seq = 11;
  m.robots = 4;
  m.admm_iterations = 2;
  m.residual = 4.2e-3;
  m.critical_path_ms = 2.1;
  m.goal_yaw = 1.57;
  const auto r = RoundTrip(m, "ACLM_PLAN");
  EXPECT_EQ(r.robots, 4);
  EXPECT_DOUBLE_EQ(r.residual, 4.2e-3);
  EXPECT_DOUBLE_EQ(r.goal_yaw, 1.57);
}

TEST(Lcm, LoopTiming) {
  aclmlcm::lcmt_loop_timing m{};
  m.utime = 5;
  m.seq = 6;
  m.loop_id = 16;
  m.overruns = 3;
  m.compute_us_max = 812.5;
  const auto r = RoundTrip(m, "ACLM_TIMING");
  EXPECT_EQ(r.loop_id, 16);
  EXPECT_EQ(r.overruns, 3);
  EXPECT_DOUBLE_EQ(r.compute_us_max, 812.5);
}

TEST(Lcm, GoalCommand) {
  aclmlcm::lcmt_goal_command m{};
  m.utime = 99;
  m.seq = 100;
  m.position[0] = 5.0;
  m.yaw = 0.5;
  const auto r = RoundTrip(m, "ACLM_GOAL");
  EXPECT_DOUBLE_EQ(r.position[0], 5.0);
  EXPECT_DOUBLE_EQ(r.yaw, 0.5);
  EXPECT_EQ(r.seq, 100);
}

TEST(Lcm, ModeRequest) {
  aclmlcm::lcmt_mode_request m{};
  m.utime = 3;
  m.seq = 4;
  m.robot = -1;
  m.request = 5;
  const auto r = RoundTrip(m, "ACLM_MODE_REQUEST");
  EXPECT_EQ(r.robot, -1);
  EXPECT_EQ(r.request, 5);
}

TEST(Lcm, CommandAck) {
  aclmlcm::lcmt_command_ack m{};
  m.utime = 8;
  m.seq = 9;
  m.command_seq = 41;
  m.accepted = false;
  m.reason = 6;
  const char text[] = "rate limited";
  for (std::size_t i = 0; i < sizeof(text); ++i) m.text[i] = static_cast<std::int8_t>(text[i]);
  const auto r = RoundTrip(m, "ACLM_COMMAND_ACK");
  EXPECT_EQ(r.command_seq, 41);
  EXPECT_FALSE(r.accepted);
  EXPECT_STREQ(reinterpret_cast<const char*>(r.text), "rate limited");
}

TEST(Lcm, ModeTransition) {
  aclmlcm::lcmt_mode_transition m{};
  m.utime = 12;
  m.seq = 13;
  m.robot = 1;
  m.from_mode = 5;
  m.to_mode = 4;
  m.trigger = 9;
  const auto r = RoundTrip(m, "ACLM_MODE_TRANSITION");
  EXPECT_EQ(r.from_mode, 5);
  EXPECT_EQ(r.to_mode, 4);
  EXPECT_EQ(r.trigger, 9);
}

TEST(Lcm, TruncatedMessageIsRejectedByDecode) {
  aclmlcm::lcmt_goal_command m{};
  m.seq = 1;
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(m.getEncodedSize()));
  ASSERT_EQ(m.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  aclmlcm::lcmt_goal_command out{};
  EXPECT_LT(out.decode(buf.data(), 0, static_cast<int>(buf.size()) - 4), 0);
  buf[0] ^= 0xFF;  // corrupt the type fingerprint
  EXPECT_LT(out.decode(buf.data(), 0, static_cast<int>(buf.size())), 0);
}

}  // namespace
