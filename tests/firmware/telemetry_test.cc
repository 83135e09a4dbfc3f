#include "aclm/firmware/core/telemetry.h"

#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <aclmlcm/lcmt_command_ack.hpp>
#include <aclmlcm/lcmt_goal_command.hpp>
#include <aclmlcm/lcmt_fault_counters.hpp>
#include <aclmlcm/lcmt_mode_request.hpp>
#include <aclmlcm/lcmt_mode_transition.hpp>
#include <aclmlcm/lcmt_robot_state.hpp>
#include <aclmlcm/lcmt_signed_command.hpp>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <lcm/lcm-cpp.hpp>
#include <limits>
#include <memory>

#include "aclm/base/periodic_timer.h"
#include "aclm/firmware/core/fault_counters.h"
#include "aclm/firmware/core/lcm_subscription.h"
#include "aclm/firmware/runtime/black_box.h"
#include "aclm/firmware/core/signed_command.h"

namespace aclm::firmware {
namespace {

// A private multicast group/port so parallel test runs do not hear each other.
std::int64_t WallMicros() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000 + ts.tv_nsec / 1000;
}

std::string TestUrl() {
  return "udpm://239.255.76.68:" + std::to_string(7700 + (::getpid() % 200)) + "?ttl=0";
}

// A goal to x (m), 0.8 m high, stamped now.
aclmlcm::lcmt_goal_command Goal(std::int64_t seq, double x) {
  aclmlcm::lcmt_goal_command g{};
  g.utime = WallMicros();
  g.seq = seq;
  g.position[0] = x;
  g.position[2] = 0.8;
  return g;
}

struct Inbox {
  int states = 0;
  std::int64_t last_state_seq = 0;
  int transitions = 0;
  std::string last_transition_reason;
  std::vector<aclmlcm::lcmt_command_ack> acks;
  void OnState(const aclmlcm::lcmt_robot_state& m) {
    ++states;
    last_state_seq = m.seq;
  }
  void OnTransition(const aclmlcm::lcmt_mode_transition& m) {
    ++transitions;
    last_transition_reason.assign(reinterpret_cast<const char*>(m.reason),
                                  strnlen(reinterpret_cast<const char*>(m.reason), sizeof(m.reason)));
  }
  void OnAck(const aclmlcm::lcmt_command_ack& m) {
    acks.push_back(m);
  }
};

class TelemetryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    rx_ = std::make_unique<lcm::LCM>(TestUrl());
    if (!rx_->good()) GTEST_SKIP() << "no UDP multicast route on this machine";
    states_ = std::make_unique<LcmSubscription<aclmlcm::lcmt_robot_state>>(*rx_, "ACLM_ROBOT_STATE_0",
                                                                           &Inbox::OnState, &inbox_);
    transitions_ = std::make_unique<LcmSubscription<aclmlcm::lcmt_mode_transition>>(*rx_, kChannelTransition,
                                                                                    &Inbox::OnTransition, &inbox_);
    acks_ = std::make_unique<LcmSubscription<aclmlcm::lcmt_command_ack>>(*rx_, kChannelAck, &Inbox::OnAck, &inbox_);
    config_.telemetry.lcm_url = TestUrl();
    config_.robots = 2;
    config_.telemetry.rate_hz = 200;
    slots_ = std::make_unique<TelemetrySlots>();
  }
  void Drain(int rounds) {
    for (int i = 0; i < rounds; ++i) rx_->handleTimeout(20);
  }
  std::unique_ptr<lcm::LCM> rx_;
  Inbox inbox_;
  // After rx_: unsubscribed before it is destroyed.
  std::unique_ptr<LcmSubscription<aclmlcm::lcmt_robot_state>> states_;
  std::unique_ptr<LcmSubscription<aclmlcm::lcmt_mode_transition>> transitions_;
  std::unique_ptr<LcmSubscription<aclmlcm::lcmt_command_ack>> acks_;
  TelemetryServiceOptions config_;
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
  Transition tr{5, 0, Mode::kCarry, Mode::kFault, Trigger::kJointLimit};
  std::snprintf(tr.reason.data(), tr.reason.size(), "%s", "joint limit: robot 0 lf_calf q = -2.812 rad, limit -2.700");
  ASSERT_EQ(transitions.Push(tr), base::RtStatus::kOk);
  Drain(10);
  slots_->robot[0].Write(r);  // a second fresh record
  Drain(10);
  service.Stop();
  EXPECT_EQ(inbox_.states, 2);  // only fresh records are published
  EXPECT_EQ(inbox_.last_state_seq, 2);
  EXPECT_EQ(inbox_.transitions, 1);
  // The reason text travels with the transition (issue 11 item 3).
  EXPECT_EQ(inbox_.last_transition_reason, "joint limit: robot 0 lf_calf q = -2.812 rad, limit -2.700");
  EXPECT_EQ(service.counters().publish_failures.load(), 0u);
}

TEST_F(TelemetryTest, CommandsAreValidatedAndAnswered) {
  TelemetryService service(config_, slots_.get());
  slots_->goal_state.store(TelemetrySlots::kGoalsReady);  // the plan source follows goals
  std::string error;
  ASSERT_TRUE(service.Start(&error)) << error;
  lcm::LCM tx(TestUrl());
  const aclmlcm::lcmt_goal_command bad = Goal(1, std::numeric_limits<double>::quiet_NaN());
  ASSERT_EQ(tx.publish(kChannelGoal, &bad), 0);
  Drain(10);
  const aclmlcm::lcmt_goal_command good = Goal(2, 5.0);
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
  // A decode failure says so (it used to be reported as "non-finite").
  EXPECT_EQ(inbox_.acks[2].reason, static_cast<std::int8_t>(CommandRefusal::kDecodeFailed));
  EXPECT_EQ(service.counters().decode_failures.load(), 1u);
  GoalCommand g;
  ASSERT_EQ(slots_->goals.Pop(&g), base::RtStatus::kOk);  // only the valid goal got through
  EXPECT_EQ(g.seq, 2);
  EXPECT_EQ(slots_->goals.Pop(&g), base::RtStatus::kEmpty);
}

// Robot I's part of a team in several processes: it publishes what it owns and takes no
// command (a goal sent to it is neither queued nor acked: the coordinator's service answers).
TEST_F(TelemetryTest, APublishOnlyServicePublishesAndTakesNoCommand) {
  config_.publish_only = true;
  config_.commands.key_file = "/nonexistent/key";  // not opened: no command is verified here
  TelemetryService service(config_, slots_.get());
  slots_->goal_state.store(TelemetrySlots::kGoalsReady);
  std::string error;
  ASSERT_TRUE(service.Start(&error)) << error;
  RobotTelemetry r;
  r.t_ns = 1'000'000;
  slots_->robot[0].Write(r);
  lcm::LCM tx(TestUrl());
  const aclmlcm::lcmt_goal_command good = Goal(1, 5.0);
  ASSERT_EQ(tx.publish(kChannelGoal, &good), 0);
  Drain(10);
  service.Stop();
  EXPECT_EQ(inbox_.states, 1);
  EXPECT_TRUE(inbox_.acks.empty());
  GoalCommand g;
  EXPECT_EQ(slots_->goals.Pop(&g), base::RtStatus::kEmpty);
  EXPECT_FALSE(service.HandleCommandBytes(kChannelGoal, &good, 0));  // no command handler
}

TEST(Telemetry, BadUrlIsAClearError) {
  TelemetrySlots slots;
  TelemetryServiceOptions config;
  config.telemetry.lcm_url = "nope://";
  TelemetryService service(config, &slots);
  std::string error;
  EXPECT_FALSE(service.Start(&error));
  EXPECT_NE(error.find("nope://"), std::string::npos) << error;
}

// Issue 13: in a 4-robot team a stop for robot 3 is accepted (the validator's team size comes
// from the service's config, not CommandLimits' default of 2).
TEST_F(TelemetryTest, StopForTheLastRobotOfALargerTeamIsAccepted) {
  config_.robots = 4;
  TelemetryService service(config_, slots_.get());
  std::string error;
  ASSERT_TRUE(service.Start(&error)) << error;
  lcm::LCM tx(TestUrl());
  aclmlcm::lcmt_mode_request stop{};
  stop.seq = 1;
  stop.robot = 3;
  stop.request = static_cast<std::int8_t>(OperatorRequest::kStop);
  ASSERT_EQ(tx.publish(kChannelModeRequest, &stop), 0);
  Drain(10);
  service.Stop();
  ASSERT_EQ(inbox_.acks.size(), 1u);
  EXPECT_TRUE(inbox_.acks[0].accepted) << reinterpret_cast<const char*>(inbox_.acks[0].text);
  EXPECT_TRUE(slots_->stop_requested.load());
  ModeCommand m;
  ASSERT_EQ(slots_->mode_requests.Pop(&m), base::RtStatus::kOk);
  EXPECT_EQ(m.robot, 3);
}

// Issue 13, fault counters on LCM: a loop's counters in TelemetrySlots::faults are published on
// ACLM_FAULTS_<loop id> and decode with their count, last time, detail and the last cause.
struct FaultInbox {
  int messages = 0;
  aclmlcm::lcmt_fault_counters last{};
  void On(const aclmlcm::lcmt_fault_counters& m) {
    last = m;
    ++messages;
  }
};

TEST_F(TelemetryTest, FaultCountersArePublishedWithTheirLastCause) {
  FaultInbox faults;
  const LcmSubscription<aclmlcm::lcmt_fault_counters> sub(*rx_, "ACLM_FAULTS_1", &FaultInbox::On, &faults);
  config_.loops = 17;
  TelemetryService service(config_, slots_.get());
  std::string error;
  ASSERT_TRUE(service.Start(&error)) << error;
  FaultTelemetry f;
  WbcFaultDetail d;
  CountWbcFaults(kBbCommandNonFinite, d, 2'000'000'000, &f);
  CountWbcFaults(kBbCommandNonFinite, d, 2'002'000'000, &f);
  slots_->faults[1].Write(f);
  Drain(10);
  service.Stop();
  ASSERT_EQ(faults.messages, 1);  // fresh counters once, not again every period
  EXPECT_EQ(faults.last.loop_id, 1);
  EXPECT_EQ(faults.last.kinds, kBlackBoxFaultBits);
  EXPECT_EQ(faults.last.number[2], 2);  // command_nonfinite
  EXPECT_EQ(faults.last.last_utime[2], 2'002'000);
  EXPECT_EQ(faults.last.number[0], 0);
  EXPECT_EQ(faults.last.last_utime[0], -1);
  EXPECT_EQ(faults.last.last_cause_utime, 2'002'000);
  EXPECT_STREQ(reinterpret_cast<const char*>(faults.last.last_cause),
               "command_nonfinite: the command held a NaN/Inf; damping was sent");
}

// Issue 13, black box: a black-box request (lcmt_mode_request 7) is acked, raises the flag the
// runtime's main thread dumps on, and never reaches the safety state machine's queue.
TEST_F(TelemetryTest, BlackBoxRequestRaisesTheDumpFlagAndIsNotQueued) {
  TelemetryService service(config_, slots_.get());
  std::string error;
  ASSERT_TRUE(service.Start(&error)) << error;
  lcm::LCM tx(TestUrl());
  aclmlcm::lcmt_mode_request box{};
  box.utime = WallMicros();
  box.seq = 1;
  box.robot = -1;
  box.request = static_cast<std::int8_t>(OperatorRequest::kBlackBox);
  ASSERT_EQ(tx.publish(kChannelModeRequest, &box), 0);
  Drain(10);
  service.Stop();
  ASSERT_EQ(inbox_.acks.size(), 1u);
  EXPECT_TRUE(inbox_.acks[0].accepted) << reinterpret_cast<const char*>(inbox_.acks[0].text);
  EXPECT_TRUE(slots_->black_box_requested.load());
  ModeCommand m;
  EXPECT_NE(slots_->mode_requests.Pop(&m), base::RtStatus::kOk);
  EXPECT_FALSE(slots_->stop_requested.load());
}

// Issue 13, acks that lie: a mode request dropped because the queue is full is refused
// (kQueueFull), never acked "accepted"; a stop still gets through (the latched flag).
TEST_F(TelemetryTest, DroppedModeRequestIsNotAckedAccepted) {
  TelemetryService service(config_, slots_.get());
  std::string error;
  ASSERT_TRUE(service.Start(&error)) << error;
  ModeCommand filler{};
  while (slots_->mode_requests.Push(filler) == base::RtStatus::kOk) {
  }
  lcm::LCM tx(TestUrl());
  aclmlcm::lcmt_mode_request stand{};
  stand.utime = WallMicros();
  stand.seq = 1;
  stand.robot = -1;
  stand.request = static_cast<std::int8_t>(OperatorRequest::kStand);
  ASSERT_EQ(tx.publish(kChannelModeRequest, &stand), 0);
  Drain(10);
  aclmlcm::lcmt_mode_request stop = stand;
  stop.seq = 2;
  stop.request = static_cast<std::int8_t>(OperatorRequest::kStop);
  ASSERT_EQ(tx.publish(kChannelModeRequest, &stop), 0);
  Drain(10);
  service.Stop();
  ASSERT_EQ(inbox_.acks.size(), 2u);
  EXPECT_FALSE(inbox_.acks[0].accepted);
  EXPECT_EQ(inbox_.acks[0].reason, static_cast<std::int8_t>(CommandRefusal::kQueueFull));
  EXPECT_TRUE(inbox_.acks[1].accepted);
  EXPECT_TRUE(slots_->stop_requested.load());
}

// Issue 13, acks that lie: a goal the plan source will not act on (the reference source, or
// no plan yet) is refused with kIgnored, not acked "accepted".
TEST_F(TelemetryTest, GoalThatNothingActsOnIsNotAckedAccepted) {
  TelemetryService service(config_, slots_.get());
  std::string error;
  ASSERT_TRUE(service.Start(&error)) << error;
  lcm::LCM tx(TestUrl());
  aclmlcm::lcmt_goal_command g = Goal(1, 1.0);
  ASSERT_EQ(tx.publish(kChannelGoal, &g), 0);  // before the first plan
  Drain(10);
  slots_->goal_state.store(TelemetrySlots::kGoalsUnsupported);
  g.seq = 2;
  ASSERT_EQ(tx.publish(kChannelGoal, &g), 0);
  Drain(10);
  service.Stop();
  ASSERT_EQ(inbox_.acks.size(), 2u);
  for (const auto& a : inbox_.acks) {
    EXPECT_FALSE(a.accepted);
    EXPECT_EQ(a.reason, static_cast<std::int8_t>(CommandRefusal::kIgnored));
  }
  EXPECT_NE(std::strstr(reinterpret_cast<const char*>(inbox_.acks[0].text), "no plan"), nullptr);
  EXPECT_NE(std::strstr(reinterpret_cast<const char*>(inbox_.acks[1].text), "does not follow goals"), nullptr);
  GoalCommand out;
  EXPECT_EQ(slots_->goals.Pop(&out), base::RtStatus::kEmpty);
}

// Issue 13, authenticated commands over LCM: with require_signed (--hal can), a movement
// command without a MAC is refused and a stop without a key is accepted; signed commands are
// acted on once, a replay and a wrong key are refused, and a signed stop with a bad MAC is
// still a stop.
TEST_F(TelemetryTest, SignedCommandsAreVerifiedAndAStopNeedsNoKey) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("aclm_telemetry_auth_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string key_file = (dir / "team.key").string();
  std::string error;
  ASSERT_TRUE(CreateCommandKey(key_file, &error)) << error;
  CommandKey key;
  ASSERT_TRUE(LoadCommandKey(key_file, &key, &error)) << error;
  CommandKey wrong = key;
  wrong.bytes[0] ^= 0x80;
  config_.commands.key_file = key_file;
  config_.require_signed = true;
  config_.limits.min_interval = 0.0;  // the rate limit is not what this test is about
  TelemetryService service(config_, slots_.get());
  ASSERT_TRUE(service.Start(&error)) << error;
  slots_->goal_state.store(TelemetrySlots::kGoalsReady);
  lcm::LCM tx(TestUrl());
  auto send_signed = [&](const SignedCommand& c) {
    aclmlcm::lcmt_signed_command msg{};
    ToLcm(c, &msg);
    ASSERT_EQ(tx.publish(kChannelSignedCommand, &msg), 0);
    Drain(10);
  };
  ModeCommand stand{WallMicros(), 5, -1, static_cast<int>(OperatorRequest::kStand)};

  // 0: an unsigned stand is refused.
  aclmlcm::lcmt_mode_request plain{};
  plain.utime = stand.utime;
  plain.seq = 5;
  plain.robot = -1;
  plain.request = static_cast<std::int8_t>(OperatorRequest::kStand);
  ASSERT_EQ(tx.publish(kChannelModeRequest, &plain), 0);
  Drain(10);
  // 1: an unsigned stop, from a sender with no key, is accepted.
  plain.seq = 6;
  plain.request = static_cast<std::int8_t>(OperatorRequest::kStop);
  ASSERT_EQ(tx.publish(kChannelModeRequest, &plain), 0);
  Drain(10);
  // 2: the signed stand is accepted; 3: the same message again is a replay.
  SignedCommand c;
  ASSERT_TRUE(MakeSignedMode(key, "op@laptop", stand, &c));
  send_signed(c);
  send_signed(c);
  // 4: signed with the wrong key.
  stand.seq = 7;
  ASSERT_TRUE(MakeSignedMode(wrong, "op@laptop", stand, &c));
  send_signed(c);
  // 5: a signed goal is accepted and queued.
  GoalCommand g;
  g.utime = WallMicros();
  g.seq = 8;
  g.position[0] = 1.0;
  g.position[2] = 0.8;
  ASSERT_TRUE(MakeSignedGoal(key, "op@laptop", g, &c));
  send_signed(c);
  // 6: a stop with a broken MAC is still a stop.
  ModeCommand stop{WallMicros(), 9, -1, static_cast<int>(OperatorRequest::kStop)};
  ASSERT_TRUE(MakeSignedMode(wrong, "stranger", stop, &c));
  send_signed(c);
  service.Stop();

  ASSERT_EQ(inbox_.acks.size(), 7u);
  auto text = [&](int i) { return std::string(reinterpret_cast<const char*>(inbox_.acks[static_cast<std::size_t>(i)].text)); };
  auto reason = [&](int i) { return static_cast<CommandRefusal>(inbox_.acks[static_cast<std::size_t>(i)].reason); };
  EXPECT_EQ(reason(0), CommandRefusal::kUnauthenticated) << text(0);
  EXPECT_TRUE(inbox_.acks[1].accepted) << text(1);
  EXPECT_TRUE(inbox_.acks[2].accepted) << text(2);
  EXPECT_EQ(reason(3), CommandRefusal::kDuplicate) << text(3);
  EXPECT_EQ(reason(4), CommandRefusal::kBadMac) << text(4);
  EXPECT_TRUE(inbox_.acks[5].accepted) << text(5);
  EXPECT_EQ(inbox_.acks[5].command_type, 1);
  EXPECT_TRUE(inbox_.acks[6].accepted) << text(6);
  EXPECT_EQ(service.counters().auth_failures.load(), 2u);
  // What reached the control side: stop (1), stand (2), stop (6); the goal (5).
  int stands = 0, stops = 0;
  ModeCommand m;
  while (slots_->mode_requests.Pop(&m) == base::RtStatus::kOk) {
    stands += m.request == static_cast<int>(OperatorRequest::kStand) ? 1 : 0;
    stops += m.request == static_cast<int>(OperatorRequest::kStop) ? 1 : 0;
  }
  EXPECT_EQ(stands, 1);
  EXPECT_EQ(stops, 2);
  GoalCommand out;
  ASSERT_EQ(slots_->goals.Pop(&out), base::RtStatus::kOk);
  EXPECT_EQ(out.seq, 8);
  EXPECT_DOUBLE_EQ(out.position[0], 1.0);
  EXPECT_EQ(slots_->goals.Pop(&out), base::RtStatus::kEmpty);
  std::filesystem::remove_all(dir);
}

// A key file that others may read stops the service from starting (and so `aclm run --hal
// can`, which refuses to run without its command channel).
TEST(Telemetry, KeyFileReadableByOthersIsAStartError) {
  const std::string key_file =
      (std::filesystem::temp_directory_path() / ("aclm_open_key_" + std::to_string(::getpid()))).string();
  std::filesystem::remove(key_file);
  std::string error;
  ASSERT_TRUE(CreateCommandKey(key_file, &error)) << error;
  ASSERT_EQ(::chmod(key_file.c_str(), 0644), 0);
  TelemetrySlots slots;
  TelemetryServiceOptions config;
  config.telemetry.lcm_url = "memq://";
  config.commands.key_file = key_file;
  TelemetryService service(config, &slots);
  EXPECT_FALSE(service.Start(&error));
  EXPECT_NE(error.find("0644"), std::string::npos) << error;
  std::filesystem::remove(key_file);
}

}  // namespace
}  // namespace aclm::firmware
