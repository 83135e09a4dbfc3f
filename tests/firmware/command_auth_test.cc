// Authenticated commands (issue 13): the key file's checks, the MAC, the per-sender sequence
// kept across restarts, the time window — CommandAuthenticator and the lcmt_signed_command
// envelope, without LCM transport.
#include "aclm/firmware/core/command_auth.h"

#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "aclm/firmware/core/command_policy.h"
#include "aclm/firmware/core/signed_command.h"
#include "aclm/testing/alloc_guard.h"

namespace aclm::firmware {
namespace {

std::int64_t WallMicros() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000 + ts.tv_nsec / 1000;
}

class CommandAuthTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("aclm_auth_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    key_file_ = (dir_ / "team.key").string();
    seq_file_ = (dir_ / "team.seq").string();
    std::string error;
    ASSERT_TRUE(CreateCommandKey(key_file_, &error)) << error;
    ASSERT_TRUE(LoadCommandKey(key_file_, &key_, &error)) << error;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  SignedCommand Stand(std::int64_t seq, const CommandKey& key, const char* sender = "op@laptop") const {
    ModeCommand m;
    m.utime = WallMicros();
    m.seq = seq;
    m.robot = -1;
    m.request = static_cast<int>(OperatorRequest::kStand);
    SignedCommand c;
    EXPECT_TRUE(MakeSignedMode(key, sender, m, &c));
    return c;
  }

  std::filesystem::path dir_;
  std::string key_file_, seq_file_;
  CommandKey key_;
};

TEST_F(CommandAuthTest, KeyFileMustBePrivateAndHoldAKey) {
  struct stat st {};
  ASSERT_EQ(::stat(key_file_.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);  // keygen writes 0600
  std::string error;
  // Readable by the group: refused, naming the file, its mode and the fix.
  ASSERT_EQ(::chmod(key_file_.c_str(), 0640), 0);
  CommandKey k;
  EXPECT_FALSE(LoadCommandKey(key_file_, &k, &error));
  EXPECT_NE(error.find(key_file_), std::string::npos) << error;
  EXPECT_NE(error.find("0640"), std::string::npos) << error;
  EXPECT_NE(error.find("chmod 600"), std::string::npos) << error;
  ASSERT_EQ(::chmod(key_file_.c_str(), 0600), 0);
  EXPECT_TRUE(LoadCommandKey(key_file_, &k, &error)) << error;
  EXPECT_EQ(k.bytes, key_.bytes);
  // keygen never overwrites.
  EXPECT_FALSE(CreateCommandKey(key_file_, &error));
  EXPECT_NE(error.find("never overwritten"), std::string::npos) << error;
  // Missing, short, not hex.
  EXPECT_FALSE(LoadCommandKey((dir_ / "none.key").string(), &k, &error));
  EXPECT_NE(error.find("none.key"), std::string::npos) << error;
  const std::string bad = (dir_ / "bad.key").string();
  {
    std::ofstream(bad) << "abcd\n";
  }
  ASSERT_EQ(::chmod(bad.c_str(), 0600), 0);
  EXPECT_FALSE(LoadCommandKey(bad, &k, &error));
  EXPECT_NE(error.find("64 hex digits"), std::string::npos) << error;
  {
    std::ofstream(bad) << std::string(63, 'a') << "g\n";
  }
  EXPECT_FALSE(LoadCommandKey(bad, &k, &error));
  EXPECT_NE(error.find("not a hex digit"), std::string::npos) << error;
  EXPECT_FALSE(LoadCommandKey(dir_.string(), &k, &error));  // a directory
  EXPECT_NE(error.find("not a regular file"), std::string::npos) << error;
}

TEST_F(CommandAuthTest, SignedStandIsAcceptedOnceAndItsInnerMessageDecodes) {
  CommandAuthenticator auth;
  std::string error;
  ASSERT_TRUE(auth.Open(key_file_, seq_file_, {}, &error)) << error;
  const SignedCommand c = Stand(7, key_);
  ValidationResult r;
  std::int64_t allocations = -1;
  {
    testing::AllocGuard guard;  // the command thread's per-message path allocates nothing
    r = auth.Authenticate(c, WallMicros());
    allocations = guard.allocations();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_TRUE(r.ok()) << r.text;
  EXPECT_EQ(auth.sequences().Last("op@laptop"), 7);
  ModeCommand m;
  ASSERT_TRUE(DecodeSignedMode(c, &m));
  EXPECT_EQ(m.seq, 7);
  EXPECT_EQ(m.request, static_cast<int>(OperatorRequest::kStand));
  EXPECT_EQ(m.robot, -1);
  GoalCommand g;
  EXPECT_FALSE(DecodeSignedGoal(c, &g));  // the kind says mode request
}

TEST_F(CommandAuthTest, SignedGoalRoundTripsThroughTheEnvelope) {
  GoalCommand g;
  g.utime = WallMicros();
  g.seq = 4;
  g.position[0] = 1.5;
  g.position[1] = -0.25;
  g.position[2] = 0.8;
  g.yaw = 0.3;
  g.max_speed = 0.2;
  SignedCommand c;
  ASSERT_TRUE(MakeSignedGoal(key_, "op", g, &c));
  EXPECT_EQ(c.kind, kSignedGoal);
  EXPECT_TRUE(VerifyCommandMac(key_, c));
  GoalCommand out;
  ASSERT_TRUE(DecodeSignedGoal(c, &out));
  EXPECT_EQ(out.seq, 4);
  EXPECT_EQ(out.utime, g.utime);
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(out.position[i], g.position[i]) << i;
  EXPECT_DOUBLE_EQ(out.yaw, 0.3);
  EXPECT_DOUBLE_EQ(out.max_speed, 0.2);
  ModeCommand m;
  EXPECT_FALSE(DecodeSignedMode(c, &m));
}

TEST_F(CommandAuthTest, WrongKeyIsRefused) {
  CommandAuthenticator auth;
  std::string error;
  ASSERT_TRUE(auth.Open(key_file_, seq_file_, {}, &error)) << error;
  CommandKey other = key_;
  other.bytes[5] ^= 0x01;
  const ValidationResult r = auth.Authenticate(Stand(1, other), WallMicros());
  EXPECT_EQ(r.refusal, CommandRefusal::kBadMac) << r.text;
  EXPECT_EQ(auth.sequences().Last("op@laptop"), 0);  // a refused message moves nothing
}

TEST_F(CommandAuthTest, AlteredFieldsBreakTheMac) {
  CommandAuthenticator auth;
  std::string error;
  ASSERT_TRUE(auth.Open(key_file_, seq_file_, {}, &error)) << error;
  const SignedCommand good = Stand(1, key_);
  SignedCommand c = good;
  c.seq = 2;
  EXPECT_EQ(auth.Authenticate(c, WallMicros()).refusal, CommandRefusal::kBadMac);
  c = good;
  c.payload[c.payload_size - 1] ^= 0x01;  // stand → another request
  EXPECT_EQ(auth.Authenticate(c, WallMicros()).refusal, CommandRefusal::kBadMac);
  c = good;
  c.sender[0] = 'x';
  EXPECT_EQ(auth.Authenticate(c, WallMicros()).refusal, CommandRefusal::kBadMac);
  c = good;
  c.utime += 1;
  EXPECT_EQ(auth.Authenticate(c, WallMicros()).refusal, CommandRefusal::kBadMac);
  EXPECT_TRUE(auth.Authenticate(good, WallMicros()).ok());
}

TEST_F(CommandAuthTest, ReplayedMessageIsRefused) {
  CommandAuthenticator auth;
  std::string error;
  ASSERT_TRUE(auth.Open(key_file_, seq_file_, {}, &error)) << error;
  const SignedCommand c = Stand(3, key_);
  ASSERT_TRUE(auth.Authenticate(c, WallMicros()).ok());
  const ValidationResult r = auth.Authenticate(c, WallMicros());  // the same bytes again
  EXPECT_EQ(r.refusal, CommandRefusal::kDuplicate) << r.text;
  EXPECT_NE(std::strstr(r.text, "not newer than 3"), nullptr) << r.text;
}

TEST_F(CommandAuthTest, OldSequenceIsRefusedAlsoAfterARestart) {
  std::string error;
  {
    CommandAuthenticator auth;
    ASSERT_TRUE(auth.Open(key_file_, seq_file_, {}, &error)) << error;
    ASSERT_TRUE(auth.Authenticate(Stand(10, key_), WallMicros()).ok());
    EXPECT_EQ(auth.Authenticate(Stand(9, key_), WallMicros()).refusal, CommandRefusal::kDuplicate);
    // Another sender has its own order.
    EXPECT_TRUE(auth.Authenticate(Stand(2, key_, "second-op"), WallMicros()).ok());
  }
  // A restarted controller reads the file: the old seq is still old.
  CommandAuthenticator restarted;
  ASSERT_TRUE(restarted.Open(key_file_, seq_file_, {}, &error)) << error;
  EXPECT_EQ(restarted.sequences().Last("op@laptop"), 10);
  EXPECT_EQ(restarted.Authenticate(Stand(10, key_), WallMicros()).refusal, CommandRefusal::kDuplicate);
  EXPECT_EQ(restarted.Authenticate(Stand(2, key_, "second-op"), WallMicros()).refusal, CommandRefusal::kDuplicate);
  EXPECT_TRUE(restarted.Authenticate(Stand(11, key_), WallMicros()).ok());
}

TEST_F(CommandAuthTest, UtimeOutsideTheWindowIsRefused) {
  CommandAuthenticator auth;
  std::string error;
  CommandAuthSettings s;
  s.window_s = 2.0;
  ASSERT_TRUE(auth.Open(key_file_, seq_file_, s, &error)) << error;
  const SignedCommand c = Stand(1, key_);
  EXPECT_EQ(auth.Authenticate(c, c.utime + 3'000'000).refusal, CommandRefusal::kStale);  // 3 s old
  EXPECT_EQ(auth.Authenticate(c, c.utime - 3'000'000).refusal, CommandRefusal::kStale);  // from the future
  EXPECT_TRUE(auth.Authenticate(c, c.utime + 1'000'000).ok());
}

TEST_F(CommandAuthTest, BadSenderNamesAndAMalformedSequenceFileAreRefused) {
  SignedCommand c;
  EXPECT_FALSE(SetSender("", &c));
  EXPECT_FALSE(SetSender("a b", &c));
  EXPECT_FALSE(SetSender(std::string(32, 'a'), &c));
  EXPECT_TRUE(SetSender(std::string(31, 'a'), &c));
  ModeCommand m;
  EXPECT_FALSE(MakeSignedMode(key_, "no spaces", m, &c));
  {
    std::ofstream(seq_file_) << "op@laptop twelve\n";
  }
  CommandAuthenticator auth;
  std::string error;
  EXPECT_FALSE(auth.Open(key_file_, seq_file_, {}, &error));
  EXPECT_NE(error.find(seq_file_), std::string::npos) << error;
  EXPECT_NE(error.find("line 1"), std::string::npos) << error;
}

TEST_F(CommandAuthTest, SenderCounterGrowsAcrossRuns) {
  const std::string path = (dir_ / "me.seq").string();
  std::string error;
  EXPECT_EQ(NextSenderSeq(path, 1, &error), 1) << error;
  EXPECT_EQ(NextSenderSeq(path, 1, &error), 2) << error;
  EXPECT_EQ(NextSenderSeq(path, 40, &error), 40) << error;  // --seq after a lost counter
  EXPECT_EQ(NextSenderSeq(path, 1, &error), 41) << error;
}

// --hal can refuses unsigned movement commands unless --insecure-commands, which is printed
// loudly; the simulated HAL accepts them.
TEST(CommandPolicy, CanRequiresSignedCommandsUnlessInsecure) {
  CommandConfig cs;
  cs.key_file = "/k";
  cs.window_s = 3.0;
  TelemetryServiceOptions tc;
  ::testing::internal::CaptureStderr();
  ApplyCommandPolicy(cs, /*hal_can=*/true, /*insecure_commands=*/false, &tc);
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
  EXPECT_TRUE(tc.require_signed);
  EXPECT_EQ(tc.commands.key_file, "/k");
  EXPECT_DOUBLE_EQ(tc.commands.window_s, 3.0);
  ::testing::internal::CaptureStderr();
  ApplyCommandPolicy(cs, true, true, &tc);
  const std::string loud = ::testing::internal::GetCapturedStderr();
  EXPECT_FALSE(tc.require_signed);
  EXPECT_NE(loud.find("--insecure-commands"), std::string::npos) << loud;
  EXPECT_NE(loud.find("WITHOUT a MAC"), std::string::npos) << loud;
  ApplyCommandPolicy(cs, false, false, &tc);
  EXPECT_FALSE(tc.require_signed);
  ::testing::internal::CaptureStderr();
  ApplyCommandPolicy(CommandConfig{}, true, false, &tc);
  const std::string note = ::testing::internal::GetCapturedStderr();
  EXPECT_TRUE(tc.require_signed);
  EXPECT_NE(note.find("only a stop is accepted"), std::string::npos) << note;
}

}  // namespace
}  // namespace aclm::firmware
