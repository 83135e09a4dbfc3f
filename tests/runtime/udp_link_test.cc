// The ADMM iterates between processes over LCM UDP multicast (firmware/plan/udp_link.h):
// two robot processes, each opening its own windows, answer a coordinator process bit for bit
// as one process does; LCM's
// own client decodes the datagrams; an answer that never comes waits the deadline and is
// counted; Send and Receive allocate nothing. Loopback only (ttl 0), a group and port of the
// test's own, channels named after the test's process.
#include "aclm/firmware/plan/udp_link.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <aclmlcm/lcmt_admm_coupling.hpp>
#include <algorithm>
#include <array>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <vector>

#include "aclm/base/periodic_timer.h"
#include "aclm/planning/admm.h"
#include "aclm/planning/standard_problems.h"
#include "aclm/testing/alloc_guard.h"

namespace aclm::firmware {
namespace {

using planning::AdmmRobot;
using planning::AdmmTeam;
using planning::IterateStamp;
using planning::LinkDirection;
using planning::WindowMode;
constexpr int kN = 50;
constexpr int kDown = planning::kCouplingValues<kN>;
constexpr int kUp = planning::kIterateValues<kN>;

UdpLinkConfig Config(double deadline) {
  UdpLinkConfig c;
  c.net.group = "239.255.76.71";
  c.net.port = 7700 + static_cast<int>(::getpid() % 200);
  // Channels of this process and test alone (no other test's robot hears them).
  static int test = 0;
  c.channel_prefix = "ACLM_TEST_" + std::to_string(::getpid()) + "_" + std::to_string(++test);
  c.deadline = deadline;
  return c;
}

struct Scene {
  planning::Terrain terrain = planning::StandardFlatTerrain();
  planning::WaypointReference ref;
  planning::GaitParams gp;
  Scene() {
    planning::PayloadPose wp[2];
    wp[1].position = planning::Vec3(1.0, 0, 0);
    ref.Set(wp, 2, 0.0, planning::ReferenceParams{});
  }
};

// Every robot's "estimator" in these tests: its reference state at the window's start, the
// same in every process.
struct Measurer {
  const AdmmTeam<2, kN>* team;
  const Scene* scene;
  int robot;
  static void Measure(void* self, double t, planning::RobotOcpState* x) {
    const auto* m = static_cast<const Measurer*>(self);
    planning::RobotReferenceAt(m->team->team, m->robot, m->scene->ref, m->scene->terrain, t, x);
  }
};

// The team's clock in these tests: the window each period opens (what team time, or the
// simulator's lockstep, tells every process in a deployment), written to each robot process.
struct Tick {
  double t;
  std::int64_t solve;
  WindowMode mode;
};

// Robot i's process: opens a window at every tick and sends its warm start, answers every
// coupling; ends when the ticks end. Exit 0 after at least one window; 2: the link did not
// open.
[[noreturn]] void RobotProcess(int i, const UdpLinkConfig& config, int ready_fd, int tick_fd) {
  Scene scene;
  auto team = planning::MakeFlatTeam<2, kN>(&scene.terrain, scene.ref, scene.gp, 0.02);
  AdmmRobot<kN>& r = team->robots[static_cast<std::size_t>(i)];
  Measurer m{team.get(), &scene, i};
  r.measure = &Measurer::Measure;
  r.measure_context = &m;
  std::string error;
  auto link = UdpLink::Open(config, UdpLinkRole::kRobot, i, 2, kN, &error);
  const char byte = link ? 'y' : 'n';
  (void)!::write(ready_fd, &byte, 1);
  if (!link) ::_exit(2);
  int windows = 0;
  for (;;) {
    pollfd p{tick_fd, POLLIN, 0};
    if (::poll(&p, 1, 0) > 0) {
      Tick tick{};
      if (::read(tick_fd, &tick, sizeof(tick)) != static_cast<ssize_t>(sizeof(tick))) break;  // the clock stopped
      r.OpenWindow(tick.t, tick.mode, tick.solve);
      link->Send(LinkDirection::kToCoordinator, IterateStamp{tick.solve, -1, i}, r.iterate_tx.data(), kUp);
      ++windows;
    }
    IterateStamp s;
    if (link->WaitCoupling(0.002, &s, r.coupling_in.data(), kDown)) {
      if (r.Answer(s, r.coupling_in.data(), team->settings)) link->Send(LinkDirection::kToCoordinator, s, r.iterate_tx.data(), kUp);
    }
  }
  ::_exit(windows > 0 ? 0 : 3);
}

TEST(UdpLink, TwoRobotProcessesGiveTheOneProcessPlanBitForBit) {
  // The robots' processes first, before this process starts any thread.
  const UdpLinkConfig config = Config(5.0);  // no miss on a loaded machine: Receive returns on arrival
  std::array<pid_t, 2> pid{-1, -1};
  std::array<int, 2> tick_fd{-1, -1};
  // Whatever happens below, the clock stops and the robot processes end with the test.
  struct Reap {
    std::array<pid_t, 2>* pid;
    std::array<int, 2>* fd;
    ~Reap() {
      for (int& f : *fd) {
        if (f >= 0) ::close(f);
        f = -1;
      }
      for (pid_t& p : *pid) {
        if (p > 0) {
          ::kill(p, SIGKILL);
          (void)::waitpid(p, nullptr, 0);
        }
        p = -1;
      }
    }
  } reap{&pid, &tick_fd};
  for (int i = 0; i < 2; ++i) {
    int fds[2], ticks[2];
    ASSERT_EQ(::pipe(fds), 0);
    ASSERT_EQ(::pipe(ticks), 0);
    pid[static_cast<std::size_t>(i)] = ::fork();
    ASSERT_GE(pid[static_cast<std::size_t>(i)], 0);
    if (pid[static_cast<std::size_t>(i)] == 0) {
      ::close(fds[0]);
      ::close(ticks[1]);
      for (int j = 0; j < i; ++j) ::close(tick_fd[static_cast<std::size_t>(j)]);  // the sibling's clock is not ours
      RobotProcess(i, config, fds[1], ticks[0]);
    }
    ::close(fds[1]);
    ::close(ticks[0]);
    tick_fd[static_cast<std::size_t>(i)] = ticks[1];
    char byte = 0;
    ASSERT_EQ(::read(fds[0], &byte, 1), 1);
    ::close(fds[0]);
    ASSERT_EQ(byte, 'y') << "robot " << i << "'s link did not open";
  }
  Scene scene;
  // The coordinator here, both robots remote; and the same team in one process.
  auto a = planning::MakeFlatTeam<2, kN>(&scene.terrain, scene.ref, scene.gp, 0.02);
  auto b = planning::MakeFlatTeam<2, kN>(&scene.terrain, scene.ref, scene.gp, 0.02);
  std::string error;
  auto link = UdpLink::Open(config, UdpLinkRole::kCoordinator, 0, 2, kN, &error);
  ASSERT_TRUE(link) << error;
  a->link = link.get();
  a->remote = {true, true};
  std::array<Measurer, 2> mb{Measurer{b.get(), &scene, 0}, Measurer{b.get(), &scene, 1}};
  for (int i = 0; i < 2; ++i) {
    b->robots[static_cast<std::size_t>(i)].measure = &Measurer::Measure;
    b->robots[static_cast<std::size_t>(i)].measure_context = &mb[static_cast<std::size_t>(i)];
  }
  for (int w = 0; w < 3; ++w) {
    const double t = 0.02 * w;
    const WindowMode mode = w > 0 ? WindowMode::kShift : WindowMode::kRestart;
    for (AdmmTeam<2, kN>* team : {a.get(), b.get()}) {
      if (w > 0) team->ShiftCoordinator(0.02);
      team->OpenWindow(t, mode);
    }
    const Tick tick{t, w + 1, mode};
    for (int fd : tick_fd) ASSERT_EQ(::write(fd, &tick, sizeof(tick)), static_cast<ssize_t>(sizeof(tick)));
    const planning::AdmmStatus sa = a->Solve(), sb = b->Solve();
    ASSERT_EQ(sa, sb) << "window " << w;
    EXPECT_EQ(a->stats.iterates_missed, 0) << "window " << w;
    EXPECT_EQ(a->stats.iterations, b->stats.iterations);
    EXPECT_EQ(a->stats.residual, b->stats.residual) << "window " << w;
    for (int k = 0; k <= kN; ++k) ASSERT_EQ(a->PayloadX(k), b->PayloadX(k)) << "window " << w << " node " << k;
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(a->peers[static_cast<std::size_t>(i)].iterate_rx, b->peers[static_cast<std::size_t>(i)].iterate_rx)
          << "window " << w << " robot " << i;
    }
  }
  // Per window R warm starts, then one answer per coupling; nothing else came.
  EXPECT_GT(link->counts(LinkDirection::kToRobot).sent, 3 * 2);
  EXPECT_EQ(link->counts(LinkDirection::kToCoordinator).accepted, link->counts(LinkDirection::kToRobot).sent + 3 * 2);
  EXPECT_EQ(link->counts(LinkDirection::kToCoordinator).refused_malformed, 0);
  for (int& fd : tick_fd) {  // the clock stops: the robot processes end
    ::close(fd);
    fd = -1;
  }
  for (pid_t& p : pid) {
    int status = 0;
    ASSERT_EQ(::waitpid(p, &status, 0), p);
    p = -1;
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "robot process status " << status;
  }
}

TEST(UdpLink, ARobotEndAndACoordinatorEndExchangeWithoutAllocating) {
  const UdpLinkConfig config = Config(1.0);
  std::string error;
  auto coordinator = UdpLink::Open(config, UdpLinkRole::kCoordinator, 0, 2, kN, &error);
  ASSERT_TRUE(coordinator) << error;
  auto robot = UdpLink::Open(config, UdpLinkRole::kRobot, 1, 2, kN, &error);
  ASSERT_TRUE(robot) << error;
  std::vector<double> down(kDown), up(kUp), got_down(kDown, 0.0), got_up(kUp, 0.0);
  for (int j = 0; j < kDown; ++j) down[static_cast<std::size_t>(j)] = 0.25 * j - 7.0;
  for (int j = 0; j < kUp; ++j) up[static_cast<std::size_t>(j)] = 3.0 - 0.5 * j;
  down[kDown - 1] = 1.0;  // the window mode
  up[kUp - 1] = 0.0;      // the SQP status
  IterateStamp s{4, -1, 1}, got{};
  {
    aclm::testing::AllocGuard guard;
    coordinator->Send(LinkDirection::kToRobot, s, down.data(), kDown);
    ASSERT_TRUE(robot->WaitCoupling(1.0, &got, got_down.data(), kDown));
    robot->Send(LinkDirection::kToCoordinator, got, up.data(), kUp);
    ASSERT_TRUE(coordinator->Receive(LinkDirection::kToCoordinator, s, got_up.data(), kUp));
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_EQ(got.solve, 4);
  EXPECT_EQ(got.iteration, -1);
  EXPECT_EQ(got_down, down);
  EXPECT_EQ(got_up, up);
  // The coordinator does not read couplings (its own, looped back), nor robot 1 robot 0's.
  EXPECT_EQ(coordinator->counts(LinkDirection::kToRobot).accepted, 0);
  coordinator->Send(LinkDirection::kToRobot, IterateStamp{4, 0, 0}, down.data(), kDown);
  EXPECT_FALSE(robot->WaitCoupling(0.05, &got, got_down.data(), kDown));
}

TEST(UdpLink, AnAnswerThatNeverComesWaitsTheDeadlineAndIsCounted) {
  const UdpLinkConfig config = Config(0.02);
  std::string error;
  auto coordinator = UdpLink::Open(config, UdpLinkRole::kCoordinator, 0, 2, kN, &error);
  ASSERT_TRUE(coordinator) << error;
  std::vector<double> down(kDown, 0.0), up(kUp, 5.0);
  const std::int64_t t0 = base::MonotonicNowNs();
  coordinator->Send(LinkDirection::kToRobot, IterateStamp{1, 0, 0}, down.data(), kDown);
  {
    aclm::testing::AllocGuard guard;
    EXPECT_FALSE(coordinator->Receive(LinkDirection::kToCoordinator, IterateStamp{1, 0, 0}, up.data(), kUp));
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_GE(base::MonotonicNowNs() - t0, 20'000'000);  // it waited the deadline (a lower bound)
  EXPECT_EQ(up[0], 5.0);                               // untouched
  EXPECT_EQ(coordinator->counts(LinkDirection::kToCoordinator).missed, 1);
}

TEST(UdpLink, ALostMessageIsMissedAtOnceAndTheDrawsRepeat) {
  // Every message lost (loss 1): the receiver gets the markers and misses at once, not after
  // its 5 s deadline; the robot end learns its coupling was lost. Then loss 0.5: the same
  // seed loses the same messages.
  UdpLinkConfig config = Config(5.0);
  config.loss = 1.0;
  std::string error;
  auto coordinator = UdpLink::Open(config, UdpLinkRole::kCoordinator, 0, 2, kN, &error);
  ASSERT_TRUE(coordinator) << error;
  auto robot = UdpLink::Open(config, UdpLinkRole::kRobot, 1, 2, kN, &error);
  ASSERT_TRUE(robot) << error;
  std::vector<double> down(kDown, 1.0), up(kUp, 2.0), got_down(kDown, 0.0), got_up(kUp, 9.0);
  down[kDown - 1] = 1.0;
  up[kUp - 1] = 0.0;
  const std::int64_t t0 = base::MonotonicNowNs();
  IterateStamp s{3, 0, 1}, got{};
  bool lost = false;
  {
    aclm::testing::AllocGuard guard;
    coordinator->Send(LinkDirection::kToRobot, s, down.data(), kDown);
    ASSERT_TRUE(robot->WaitCoupling(1.0, &got, got_down.data(), kDown, &lost));
    robot->Send(LinkDirection::kToCoordinator, got, up.data(), kUp);
    EXPECT_FALSE(coordinator->Receive(LinkDirection::kToCoordinator, s, got_up.data(), kUp));
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_LT(base::MonotonicNowNs() - t0, 2'000'000'000);  // at once, not the 5 s deadline
  EXPECT_TRUE(lost);
  EXPECT_EQ(got.solve, 3);
  EXPECT_EQ(got.iteration, 0);
  EXPECT_EQ(got_down[0], 0.0);  // untouched
  EXPECT_EQ(got_up[0], 9.0);
  EXPECT_EQ(coordinator->counts(LinkDirection::kToRobot).lost, 1);
  EXPECT_EQ(robot->counts(LinkDirection::kToCoordinator).lost, 1);
  EXPECT_EQ(coordinator->counts(LinkDirection::kToCoordinator).missed, 1);
  // The draws: two ends with one seed lose the same messages of 200.
  config.loss = 0.5;
  std::array<std::vector<bool>, 2> seen;
  for (auto& v : seen) {
    auto c = UdpLink::Open(config, UdpLinkRole::kCoordinator, 0, 2, kN, &error);
    ASSERT_TRUE(c) << error;
    for (int k = 0; k < 200; ++k) {
      const std::int64_t before = c->counts(LinkDirection::kToRobot).lost;
      c->Send(LinkDirection::kToRobot, IterateStamp{10 + k, 0, 0}, down.data(), kDown);
      v.push_back(c->counts(LinkDirection::kToRobot).lost != before);
    }
  }
  EXPECT_EQ(seen[0], seen[1]);
  const auto n = std::count(seen[0].begin(), seen[0].end(), true);
  EXPECT_GT(n, 70);
  EXPECT_LT(n, 130);
}

// The degraded-link guard at the coordinator's end (MissGuard, as the simulated network's):
// a robot whose iterates all miss is degraded once its share passes miss_limit (0.5: after 22
// misses, 1 − (31/32)^22 = 0.503), stays degraded while it answers again until the share is
// below half the limit (hysteresis), then clears; the other robot is never named.
TEST(UdpLink, ARobotWhoseIteratesMissTooOftenIsDegradedUntilItsShareIsBelowHalfTheLimit) {
  UdpLinkConfig config = Config(5.0);
  config.miss_limit = 0.5;
  std::string error;
  auto coordinator = UdpLink::Open(config, UdpLinkRole::kCoordinator, 0, 2, kN, &error);
  ASSERT_TRUE(coordinator) << error;
  UdpLinkConfig lossy = config;
  lossy.loss = 1.0;
  auto dropping = UdpLink::Open(lossy, UdpLinkRole::kRobot, 1, 2, kN, &error);
  ASSERT_TRUE(dropping) << error;
  auto answering = UdpLink::Open(config, UdpLinkRole::kRobot, 1, 2, kN, &error);
  ASSERT_TRUE(answering) << error;
  std::vector<double> up(kUp, 1.0), got(kUp, 0.0);
  std::int64_t solve = 1;
  auto exchange = [&](UdpLink* from) {
    const IterateStamp s{solve++, 0, 1};
    from->Send(LinkDirection::kToCoordinator, s, up.data(), kUp);
    return coordinator->Receive(LinkDirection::kToCoordinator, s, got.data(), kUp);
  };
  double share = -1.0;
  int misses = 0;
  while (coordinator->DegradedRobot(&share) < 0 && misses < 100) {
    EXPECT_FALSE(exchange(dropping.get()));
    ++misses;
  }
  EXPECT_EQ(misses, 22);
  EXPECT_EQ(coordinator->DegradedRobot(&share), 1);
  EXPECT_GT(share, 0.5);
  EXPECT_LT(share, 0.51);
  for (int k = 0; k < 10; ++k) EXPECT_TRUE(exchange(answering.get()));
  EXPECT_EQ(coordinator->DegradedRobot(&share), 1);  // 0.37: below the limit, above half of it
  EXPECT_LT(share, 0.4);
  int answers = 10;
  {
    aclm::testing::AllocGuard guard;
    while (coordinator->DegradedRobot(&share) == 1 && answers < 100) {
      EXPECT_TRUE(exchange(answering.get()));
      ++answers;
    }
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_GE(answers, 21);  // 0.503 · (31/32)^m < 0.25 at m = 22 (rounding may make it 21 or 23)
  EXPECT_LE(answers, 23);
  EXPECT_EQ(coordinator->DegradedRobot(&share), -1);
  EXPECT_EQ(share, 0.0);
}

TEST(UdpLink, LcmsOwnClientDecodesTheDatagrams) {
  const UdpLinkConfig config = Config(0.5);
  std::string error;
  auto coordinator = UdpLink::Open(config, UdpLinkRole::kCoordinator, 0, 2, kN, &error);
  ASSERT_TRUE(coordinator) << error;
  // Robot 1's couplings go to the group + 2 (udp_link.h): an LCM client listening there.
  in_addr base{};
  ASSERT_EQ(inet_pton(AF_INET, config.net.group.c_str(), &base), 1);
  in_addr robot1{};
  robot1.s_addr = htonl(ntohl(base.s_addr) + 2);
  char group[INET_ADDRSTRLEN] = {};
  ASSERT_NE(inet_ntop(AF_INET, &robot1, group, sizeof(group)), nullptr);
  lcm::LCM lcm("udpm://" + std::string(group) + ":" + std::to_string(config.net.port) + "?ttl=0");
  ASSERT_TRUE(lcm.good());
  struct Sink {
    int got = 0;
    aclmlcm::lcmt_admm_coupling last{};
    void On(const lcm::ReceiveBuffer*, const std::string&, const aclmlcm::lcmt_admm_coupling* m) {
      ++got;
      last = *m;
    }
  } sink;
  lcm::Subscription* sub = lcm.subscribe(coordinator->Channel(LinkDirection::kToRobot, 1), &Sink::On, &sink);
  std::vector<double> down(kDown, 0.5);
  down[kDown - 2] = 1.25;  // the window start
  down[kDown - 1] = 2.0;   // restart
  coordinator->Send(LinkDirection::kToRobot, IterateStamp{9, -1, 1}, down.data(), kDown);
  for (int k = 0; k < 20 && sink.got == 0; ++k) lcm.handleTimeout(100);
  lcm.unsubscribe(sub);
  ASSERT_EQ(sink.got, 1);
  EXPECT_EQ(sink.last.solve, 9);
  EXPECT_EQ(sink.last.iteration, -1);
  EXPECT_EQ(sink.last.robot, 1);
  EXPECT_EQ(sink.last.nodes, kN);
  EXPECT_EQ(sink.last.window_start, 1.25);
  EXPECT_EQ(sink.last.window_mode, 2);
  EXPECT_EQ(sink.last.payload_pose[3][2], 0.5);
  EXPECT_EQ(coordinator->Channel(LinkDirection::kToRobot, 1), config.channel_prefix + "_COUPLING_1");
}

TEST(UdpLink, BadSetUpIsRefusedWithTheReason) {
  std::string error;
  UdpLinkConfig c = Config(0.002);
  c.net.group = "10.0.0.1";
  EXPECT_FALSE(UdpLink::Open(c, UdpLinkRole::kCoordinator, 0, 2, kN, &error));
  EXPECT_NE(error.find("not an IPv4 multicast address"), std::string::npos) << error;
  c.net.group = "239.255.255.250";  // no room for a group per robot after it
  EXPECT_FALSE(UdpLink::Open(c, UdpLinkRole::kCoordinator, 0, 2, kN, &error));
  EXPECT_NE(error.find("15 more after it"), std::string::npos) << error;
  EXPECT_FALSE(UdpLink::Open(Config(0.002), UdpLinkRole::kRobot, 2, 2, kN, &error));
  EXPECT_NE(error.find("robot 2 is not in [0, 1]"), std::string::npos) << error;
  EXPECT_FALSE(UdpLink::Open(Config(0.002), UdpLinkRole::kCoordinator, 0, 2, 101, &error));
  EXPECT_NE(error.find("nodes = 101"), std::string::npos) << error;
  c = Config(0.0);
  EXPECT_FALSE(UdpLink::Open(c, UdpLinkRole::kCoordinator, 0, 2, kN, &error));
  EXPECT_NE(error.find("deadline"), std::string::npos) << error;
}

}  // namespace
}  // namespace aclm::firmware
