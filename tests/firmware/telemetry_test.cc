#include "aclm/firmware/telemetry.h"

#include <gtest/gtest.h>

#include <aclmlcm/lcmt_command_ack.hpp>
#include <aclmlcm/lcmt_goal_command.hpp>
#include <aclmlcm/lcmt_mode_transition.hpp>
#include <aclmlcm/lcmt_robot_state.hpp>
#include <cmath>
#include <lcm/lcm-cpp.hpp>
#include <limits>
#include <memory>

#include "aclm/base/periodic_timer.h"

namespace aclm::firmware {
namespace {

// A private multicast group/port so parallel test runs do not hear each other.
std::string TestUrl() {
  return "udpm://239.255.76.68:" + std::to_string(7700 + (::getpid() % 200)) + "?ttl=0";
}

struct Inbox {
  int states = 0;
  std::int64_t last_state_seq = 0;
  int transitions = 0;
  std::vector<aclmlcm::lcmt_command_ack> acks;
  void OnState(const lcm::ReceiveBuffer*, const std::string&, const aclmlcm::lcmt_robot_state* m) {
    ++states;
    last_state_seq = m->seq;
  }
  void OnTransition(const lcm::ReceiveBuffer*, const std::string&,
                    const aclmlcm::lcmt_mode_transition*) {
    ++transitions;
  }
  void OnAck(const lcm::ReceiveBuffer*, const std::string&, const aclmlcm::lcmt_command_ack* m) {
    acks.push_back(*m);
  }
};

class TelemetryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    rx_ = std::make_unique<lcm::LCM>(TestUrl());
    if (!rx_->good()) GTEST_SKIP() << "no UDP multicast route on this machine";
    rx_->subscribe("ACLM_ROBOT_STATE_0", &Inbox::OnState, &inbox_);
    rx_->subscribe(kChannelTransition, &Inbox::OnTransition, &inbox_);
    rx_->subscribe(kChannelAck, &Inbox::OnAck, &inbox_);
    config_.lcm_url = TestUrl();
    config_.robots = 2;
    config_.rate_hz = 200;
    slots_ = std::make_unique<TelemetrySlots>();
  }
  void Drain(int rounds) {
    for (int i = 0; i < rounds; ++i) rx_->handleTimeout(20);
  }
  std::unique_ptr<lcm::LCM> rx_;
  Inbox inbox_;
  TelemetryConfig config_;
  std::unique_ptr<TelemetrySlots> slots_;
};

TEST_F(TelemetryTest, PublishesFreshRecordsWithSequenceNumbers) {
  TelemetryService service(config_, slots_.get());
  base::SpscRing<Transition, 256> transitions;
  slots_->transitions = &transitions;
  std::string error;
  ASSERT_TRUE(service.Start(&error)) << error;
  RobotTelemetry r;
  r.t_ns = 1'000'000;
  r.mode = Mode::kReady;
  slots_->robot[0].Write(r);
  ASSERT_EQ(transitions.Push(Transition{5, 0, Mode::kBoot, Mode::kPassive, Trigger::kHalActive}),
            base::RtStatus::kOk);
  Drain(10);
  slots_->robot[0].Write(r);  // a second fresh record
  Drain(10);
  service.Stop();
  EXPECT_EQ(inbox_.states, 2);  // only fresh records are published
  EXPECT_EQ(inbox_.last_state_seq, 2);
  EXPECT_EQ(inbox_.transitions, 1);
  EXPECT_EQ(service.counters().publish_failures.load(), 0u);
}

TEST_F(TelemetryTest, CommandsAreValidatedAndAnswered) {
  TelemetryService service(config_, slots_.get());
  std::string error;
  ASSERT_TRUE(service.Start(&error)) << error;
  lcm::LCM tx(TestUrl());
  aclmlcm::lcmt_goal_command bad{};
  bad.seq = 1;
  bad.position[0] = std::numeric_limits<double>::quiet_NaN();
  bad.position[2] = 0.8;
  ASSERT_EQ(tx.publish(kChannelGoal, &bad), 0);
  Drain(10);
  aclmlcm::lcmt_goal_command good{};
  good.seq = 2;
  good.position[0] = 5.0;
  good.position[2] = 0.8;
  ASSERT_EQ(tx.publish(kChannelGoal, &good), 0);
  Drain(10);
  // Garbage on the goal channel: counted and answered, never a crash.
  const std::uint8_t garbage[5] = {1, 2, 3, 4, 5};
  ASSERT_EQ(tx.publish(kChannelGoal, garbage, sizeof(garbage)), 0);
  Drain(10);
  service.Stop();
  ASSERT_EQ(inbox_.acks.size(), 3u);
  EXPECT_FALSE(inbox_.acks[0].accepted);
  EXPECT_EQ(inbox_.acks[0].reason, static_cast<std::int8_t>(CommandRefusal::kNonFinite));
  EXPECT_STREQ(reinterpret_cast<const char*>(inbox_.acks[0].text), "position.x is not finite");
  EXPECT_TRUE(inbox_.acks[1].accepted);
  EXPECT_FALSE(inbox_.acks[2].accepted);
  EXPECT_EQ(service.counters().decode_failures.load(), 1u);
  GoalCommand g;
  ASSERT_EQ(slots_->goals.Pop(&g), base::RtStatus::kOk);  // only the valid goal got through
  EXPECT_EQ(g.seq, 2);
  EXPECT_EQ(slots_->goals.Pop(&g), base::RtStatus::kEmpty);
}

TEST(Telemetry, BadUrlIsAClearError) {
  TelemetrySlots slots;
  TelemetryConfig config;
  config.lcm_url = "nope://";
  TelemetryService service(config, &slots);
  std::string error;
  EXPECT_FALSE(service.Start(&error));
  EXPECT_NE(error.find("nope://"), std::string::npos) << error;
}

}  // namespace
}  // namespace aclm::firmware
