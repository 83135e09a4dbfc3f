// Team forming over LCM UDP multicast on loopback (firmware/plan/team_forming.h): a team forms
// only when every robot has joined with the coordinator's team file; clock offsets come out
// of the probes; another team file, a taken index and a process joining a formed team are
// refused with the reason. Each end runs in a thread with its own socket, as processes would.
#include "aclm/firmware/plan/team_forming.h"

#include <gtest/gtest.h>
#include <time.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <thread>

#include "aclm/base/periodic_timer.h"

namespace aclm::firmware {
namespace {

TeamFormingConfig Config(int robots, const std::string& team_file) {
  TeamFormingConfig c;
  c.net.group = "239.255.76.72";
  c.net.port = 7700 + static_cast<int>(::getpid() % 200);
  c.channel_prefix = "ACLM_TEAM_TEST_" + std::to_string(::getpid());
  c.robots = robots;
  c.team_hash = TeamFileHash(team_file);
  c.call_period = 0.02;
  return c;
}

struct Joined {
  bool ok = false;
  std::string why;
  double offset_s = 0.0;
};

// Robot i's process: joins within timeout_s, its clock off by clock_offset_ns.
std::thread Join(const TeamFormingConfig& c, int i, std::int64_t clock_offset_ns, double timeout_s, Joined* out) {
  std::string error;
  std::shared_ptr<TeamJoiner> j(TeamJoiner::Open(c, i, &error).release());
  EXPECT_TRUE(j) << error;
  if (j) j->clock_offset_ns = clock_offset_ns;
  return std::thread([j, timeout_s, out] {
    if (!j) return;
    out->ok = j->Join(timeout_s, &out->why);
    out->offset_s = j->offset_s();
  });
}

TEST(TeamForming, TheTeamFormsWhenEveryRobotHasJoinedAndKnowsTheirClockOffsets) {
  const TeamFormingConfig c = Config(2, "[team]\nrobots = 2\n");
  std::string error;
  auto caller = TeamCaller::Open(c, &error);
  ASSERT_TRUE(caller) << error;
  // Robot 0 alone: no team.
  Joined j0, j1;
  std::thread t0 = Join(c, 0, 0, 5.0, &j0);
  std::string why;
  EXPECT_FALSE(caller->Form(0.3, &why));
  EXPECT_NE(why.find("robot(s) 1 have not joined"), std::string::npos) << why;
  EXPECT_TRUE(caller->robot(0).joined);
  // Robot 1 comes up, on a computer whose clock is 250 ms ahead.
  std::thread t1 = Join(c, 1, 250'000'000, 5.0, &j1);
  ASSERT_TRUE(caller->Form(3.0, &why)) << why;
  t0.join();
  t1.join();
  ASSERT_TRUE(j0.ok) << j0.why;
  ASSERT_TRUE(j1.ok) << j1.why;
  for (int i = 0; i < 2; ++i) {
    const RobotClock& r = caller->robot(i);
    EXPECT_GT(r.probes, 0) << i;
    EXPECT_GE(r.round_trip_s, 0.0) << i;
    // Within half the round trip, and the µs on the wire.
    EXPECT_NEAR(r.offset_s, i == 1 ? 0.25 : 0.0, r.round_trip_s / 2 + 2e-6) << i;
  }
  EXPECT_NEAR(j1.offset_s, caller->robot(1).offset_s, 1e-6);  // robot 1 was told its offset
  EXPECT_NEAR(j0.offset_s, caller->robot(0).offset_s, 1e-6);
  EXPECT_EQ(caller->refusals(), 0);
}

TEST(TeamForming, ARobotWithAnotherTeamFileIsRefusedAndTheTeamDoesNotForm) {
  const TeamFormingConfig c = Config(2, "[team]\nrobots = 2\n");
  TeamFormingConfig other = c;
  other.team_hash = TeamFileHash("[team]\nrobots = 2\n# edited\n");
  std::string error;
  auto caller = TeamCaller::Open(c, &error);
  ASSERT_TRUE(caller) << error;
  Joined j0, j1;
  std::thread t0 = Join(c, 0, 0, 1.0, &j0);
  std::thread t1 = Join(other, 1, 0, 1.0, &j1);
  std::string why;
  EXPECT_FALSE(caller->Form(0.5, &why));
  t1.join();
  EXPECT_FALSE(j1.ok);
  EXPECT_NE(j1.why.find("another team file"), std::string::npos) << j1.why;
  EXPECT_NE(why.find("robot 1: it loaded another team file"), std::string::npos) << why;
  EXPECT_FALSE(caller->robot(1).joined);
  t0.join();
  EXPECT_FALSE(j0.ok);  // no team was announced
}

// A team of one robot, formed: its caller (null and a failure if it did not form).
std::unique_ptr<TeamCaller> FormedTeamOfOne(const TeamFormingConfig& c) {
  std::string error;
  auto caller = TeamCaller::Open(c, &error);
  EXPECT_TRUE(caller) << error;
  if (!caller) return nullptr;
  Joined first;
  std::thread t0 = Join(c, 0, 0, 3.0, &first);
  std::string why;
  const bool formed = caller->Form(3.0, &why);
  t0.join();
  EXPECT_TRUE(formed) << why;
  EXPECT_TRUE(first.ok) << first.why;
  return formed && first.ok ? std::move(caller) : nullptr;
}

TEST(TeamForming, ALateJoinerIsRefusedOnceTheTeamIsFormed) {
  const TeamFormingConfig c = Config(1, "[team]\nrobots = 1\n");
  auto caller = FormedTeamOfOne(c);
  ASSERT_TRUE(caller);
  Joined late, stranger;
  // A second process claiming robot 0 (a restarted one), and one claiming a robot the team
  // does not have: both refused while the team runs.
  std::thread t1 = Join(c, 0, 0, 2.0, &late);
  std::thread t2 = Join(c, 3, 0, 2.0, &stranger);
  EXPECT_GE(caller->Serve(0.5), 2);
  t1.join();
  t2.join();
  EXPECT_FALSE(late.ok);
  EXPECT_NE(late.why.find("already formed"), std::string::npos) << late.why;
  EXPECT_FALSE(stranger.ok);
  EXPECT_NE(stranger.why.find("no robot of that index"), std::string::npos) << stranger.why;
  EXPECT_TRUE(caller->formed());
}

// The coordinator's monitor polls: Serve(0.0) every 20 ms handles what waits and returns at
// once (a zero wait once handled nothing: the late process waited out its own timeout).
TEST(TeamForming, APollingServeRefusesALateJoiner) {
  const TeamFormingConfig c = Config(1, "[team]\nrobots = 1\n");
  auto caller = FormedTeamOfOne(c);
  ASSERT_TRUE(caller);
  Joined late;
  std::thread t1 = Join(c, 0, 0, 2.0, &late);
  int refused = 0;
  for (int i = 0; i < 100 && refused == 0; ++i) {  // up to 2 s of the monitor's 20 ms polls
    refused += caller->Serve(0.0);
    const timespec ts{0, 20'000'000};
    nanosleep(&ts, nullptr);
  }
  t1.join();
  EXPECT_GE(refused, 1);  // (its answers to the team's clock probes are refused as well)
  EXPECT_FALSE(late.ok);
  EXPECT_NE(late.why.find("already formed"), std::string::npos) << late.why;
}

// Once formed, the coordinator's probes follow each member's clock: a robot whose clock gains
// 2000 µs/s (fault injection) is seen, and sees itself, moving away by about that; a robot
// with a steady clock is not.
TEST(TeamForming, TheFormedTeamFollowsADriftingClock) {
  TeamFormingConfig c = Config(2, "[team]\nrobots = 2\n");
  c.track_period = 0.02;
  std::string error;
  auto caller = TeamCaller::Open(c, &error);
  ASSERT_TRUE(caller) << error;
  std::array<std::unique_ptr<TeamJoiner>, 2> j;
  std::array<Joined, 2> joined;
  std::array<std::thread, 2> t;
  for (int i = 0; i < 2; ++i) {
    j[static_cast<std::size_t>(i)] = TeamJoiner::Open(c, i, &error);
    ASSERT_TRUE(j[static_cast<std::size_t>(i)]) << error;
    TeamJoiner* p = j[static_cast<std::size_t>(i)].get();
    Joined* out = &joined[static_cast<std::size_t>(i)];
    t[static_cast<std::size_t>(i)] = std::thread([p, out] { out->ok = p->Join(3.0, &out->why); });
  }
  std::string why;
  ASSERT_TRUE(caller->Form(3.0, &why)) << why;
  for (auto& th : t) th.join();
  ASSERT_TRUE(joined[0].ok && joined[1].ok) << joined[0].why << joined[1].why;
  const double start0 = j[0]->offset_s(), start1 = j[1]->offset_s();
  const std::int64_t from = base::MonotonicNowNs();
  j[1]->drift_ppm = 2000.0;
  j[1]->drift_from_ns = from;
  // 1.5 s of the parts' monitors: the coordinator's and both robots', 5 ms apart.
  while (base::MonotonicNowNs() - from < 1'500'000'000) {
    (void)caller->Serve(0.0);
    (void)j[0]->Follow();
    (void)j[1]->Follow();
    const timespec ts{0, 5'000'000};
    nanosleep(&ts, nullptr);
  }
  const double gained = 2000e-6 * static_cast<double>(base::MonotonicNowNs() - from) * 1e-9;  // ≈ 3 ms
  EXPECT_GT(caller->track(1).count, 30);
  // The filter keeps the best of the last 8 probes (160 ms here): at most 0.32 ms behind.
  EXPECT_NEAR(caller->track(1).offset_s - caller->robot(1).offset_s, gained, 0.5e-3);
  EXPECT_NEAR(j[1]->offset_s() - start1, gained, 0.6e-3);  // one more announcement behind
  EXPECT_GT(j[1]->updates(), 10);
  EXPECT_NEAR(j[0]->offset_s() - start0, 0.0, 0.3e-3);
  EXPECT_NEAR(caller->track(0).offset_s - caller->robot(0).offset_s, 0.0, 0.3e-3);
}

TEST(TeamForming, TheHashIsOfTheText) {
  EXPECT_EQ(TeamFileHash(""), 0xcbf29ce484222325ull);  // FNV-1a 64's offset basis
  EXPECT_NE(TeamFileHash("a"), TeamFileHash("b"));
  EXPECT_EQ(TeamFileHash("robots = 2"), TeamFileHash(std::string("robots = 2")));
  std::string error;
  TeamFormingConfig c = Config(9, "");
  EXPECT_FALSE(TeamCaller::Open(c, &error));
  EXPECT_NE(error.find("robots = 9"), std::string::npos) << error;
}

}  // namespace
}  // namespace aclm::firmware
