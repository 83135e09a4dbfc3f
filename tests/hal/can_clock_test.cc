// The lockstep CAN clock (simulated time over real descriptors) and the emulator's ideal
// position servo, the two pieces of `aclm run --hal can --clock sim`.
#include "aclm/hal/can/can_clock.h"

#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <poll.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

#include "aclm/testing/alloc_guard.h"
#include "can_rig.h"

namespace aclm::testing {
namespace {

// An epoll descriptor watching one eventfd: readable exactly while the eventfd holds a count.
struct Readable {
  int ep = -1, ev = -1;
  Readable() {
    ep = epoll_create1(EPOLL_CLOEXEC);
    ev = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    epoll_event e{};
    e.events = EPOLLIN;
    EXPECT_EQ(epoll_ctl(ep, EPOLL_CTL_ADD, ev, &e), 0);
  }
  ~Readable() {
    close(ev);
    close(ep);
  }
  void Set() {
    const std::uint64_t one = 1;
    EXPECT_EQ(write(ev, &one, sizeof(one)), static_cast<ssize_t>(sizeof(one)));
  }
  void Clear() {
    std::uint64_t v = 0;
    (void)read(ev, &v, sizeof(v));
  }
};

TEST(LockstepCanClock, TimeStandsStillWhileSomethingIsReadable) {
  Readable r;
  hcan::LockstepCanClock c(1'000, 50'000'000, 1'000'000'000);
  r.Set();
  EXPECT_TRUE(c.WaitReadable(r.ep, 5'000));
  EXPECT_EQ(c.NowNs(), 1'000);
  EXPECT_EQ(c.grace_expiries(), 0u);
}

TEST(LockstepCanClock, NothingWithinTheGraceJumpsToTheDeadline) {
  Readable r;
  hcan::LockstepCanClock c(1'000, 1'000'000, 1'000'000'000);  // 1 ms grace
  EXPECT_FALSE(c.WaitReadable(r.ep, 7'000));
  EXPECT_EQ(c.NowNs(), 7'000);
  EXPECT_EQ(c.grace_expiries(), 1u);
  // At (or past) the deadline: no wait at all, the readiness as it is.
  EXPECT_FALSE(c.WaitReadable(r.ep, 7'000));
  EXPECT_EQ(c.grace_expiries(), 1u);
  r.Set();
  EXPECT_TRUE(c.WaitReadable(r.ep, 7'000));
}

TEST(LockstepCanClock, AdvanceNeverGoesBackwards) {
  hcan::LockstepCanClock c(10, 1'000'000, 1'000'000'000);
  c.AdvanceTo(20);
  EXPECT_EQ(c.NowNs(), 20);
  c.AdvanceTo(15);
  EXPECT_EQ(c.NowNs(), 20);
}

// Each expired grace lasts at least the grace (ppoll never returns early on a timeout), so a
// silent peer is declared absent after at most absent/grace expiries; later waits jump at
// once until something is readable again.
TEST(LockstepCanClock, SilentPeerIsAbsentAfterTheWallBudget) {
  Readable r;
  hcan::LockstepCanClock c(0, 1'000'000, 3'000'000);  // 1 ms grace, absent after 3 ms
  std::int64_t deadline = 0;
  for (int i = 0; i < 20; ++i) {
    deadline += 1'000;
    EXPECT_FALSE(c.WaitReadable(r.ep, deadline));
    EXPECT_EQ(c.NowNs(), deadline);
  }
  EXPECT_LE(c.grace_expiries(), 3u);
  EXPECT_GE(c.grace_expiries(), 1u);
  const std::uint64_t before = c.grace_expiries();
  r.Set();
  EXPECT_TRUE(c.WaitReadable(r.ep, deadline + 1'000));  // a frame: the peer is back
  r.Clear();
  EXPECT_FALSE(c.WaitReadable(r.ep, deadline + 2'000));
  EXPECT_EQ(c.grace_expiries(), before + 1);  // waited in real time again
}

// The emulator's ideal position servo: joints sit at the commanded q_des although a torque
// law with this feed-forward would drive them far away; without kp the torque law applies.
TEST(MotorEmulatorServo, JointsFollowTheCommandedPosition) {
  sim_hal::EmulatorConfig e;
  e.position_servo = true;
  for (int j = 0; j < hal::kJoints; ++j) e.joints[static_cast<std::size_t>(j)].q0 = 0.1;
  CanRig rig(DefaultCanConfig(), e);
  ASSERT_EQ(rig.hal->Activate(), hal::HalStatus::kOk);
  hal::RobotCommand cmd;
  for (int j = 0; j < hal::kJoints; ++j) {
    cmd.joints[static_cast<std::size_t>(j)] = hal::JointCommand{-0.4 + 0.05 * j, 0.0, 30.0, 1.0, 20.0};
  }
  for (int i = 0; i < 300; ++i) (void)rig.Step(cmd);  // past the bumpless ramp (10 ticks)
  for (int j = 0; j < hal::kJoints; ++j) {
    EXPECT_NEAR(rig.emu->joint_q(j), -0.4 + 0.05 * j, 1e-3) << hal::kJointNames[static_cast<std::size_t>(j)];
  }
  hal::RobotState s;
  (void)rig.hal->Read(&s);
  for (int j = 0; j < hal::kJoints; ++j) {
    EXPECT_NEAR(s.joints[static_cast<std::size_t>(j)].q, -0.4 + 0.05 * j, 2e-3) << j;  // through the codec
  }
  // Zero gains (passive): the torque law (τ = 0 without kp, kd, τ_ff) keeps the joints still.
  hal::RobotCommand passive;
  for (int i = 0; i < 50; ++i) (void)rig.Step(passive);
  for (int j = 0; j < hal::kJoints; ++j) EXPECT_NEAR(rig.emu->joint_q(j), -0.4 + 0.05 * j, 0.05) << j;
}

// The backend on a LockstepCanClock against the emulator on its own thread (wall clock) over
// socket pairs — the shape of `aclm run --hal can --clock sim`, without AF_CAN: every tick
// served on simulated time however the emulator thread is scheduled; one tick under the
// allocation guard; a silent emulator costs one grace per tick and shows as missing replies.
struct ThreadedEmulator {
  std::vector<std::unique_ptr<hcan::FdCanTransport>> near, far;
  std::unique_ptr<sim_hal::MotorEmulator> emu;
  std::atomic<bool> stop{false}, silent{false};
  std::thread thread;
  explicit ThreadedEmulator(const hcan::CanBackendConfig& cfg) {
    std::vector<hcan::CanTransport*> f;
    for (std::size_t b = 0; b < cfg.map.buses.size(); ++b) {
      std::unique_ptr<hcan::FdCanTransport> a, c;
      std::string err;
      EXPECT_TRUE(hcan::MakeSeqpacketPair(&a, &c, &err)) << err;
      f.push_back(c.get());
      near.push_back(std::move(a));
      far.push_back(std::move(c));
    }
    sim_hal::EmulatorConfig e;
    e.map = cfg.map;
    e.watchdog_ns = 60'000'000'000;
    emu = std::make_unique<sim_hal::MotorEmulator>(e, f.data(), static_cast<int>(f.size()));
    thread = std::thread([this] {
      hcan::MonotonicCanClock wall;
      std::vector<pollfd> fds;
      for (auto& t : far) fds.push_back(pollfd{t->fd(), POLLIN, 0});
      while (!stop.load()) {
        emu->faults().silent = silent.load();
        (void)emu->Pump(wall.NowNs());
        const timespec ts{0, 200'000};
        (void)ppoll(fds.data(), fds.size(), &ts, nullptr);
      }
    });
  }
  ~ThreadedEmulator() {
    stop.store(true);
    thread.join();
  }
  std::vector<hcan::CanTransport*> Near() {
    std::vector<hcan::CanTransport*> n;
    for (auto& t : near) n.push_back(t.get());
    return n;
  }
};

TEST(LockstepCanClock, BackendOnSimulatedTimeAgainstAnEmulatorThread) {
  ASSERT_TRUE(HooksInstalled());
  const hcan::CanBackendConfig cfg = DefaultCanConfig();
  ThreadedEmulator e(cfg);
  // 1 s grace (a reply later than that in wall time would be a missing one), absent after 1 s.
  hcan::LockstepCanClock clock(1'000'000'000, 1'000'000'000, 1'000'000'000);
  std::vector<hcan::CanTransport*> n = e.Near();
  hcan::CanRobotHal hal(cfg, n.data(), static_cast<int>(n.size()), &clock);
  ASSERT_EQ(hal.Activate(), hal::HalStatus::kOk);
  const std::int64_t period = 2'000'000;
  std::int64_t t = clock.NowNs();
  hal::RobotCommand cmd;
  for (hal::JointCommand& j : cmd.joints) j = hal::JointCommand{0.1, 0.0, 20.0, 1.0, 0.0};
  for (int i = 0; i < 200; ++i) {
    t += period;
    clock.AdvanceTo(t);
    ASSERT_EQ(hal.Write(cmd), hal::HalStatus::kOk) << i;
    EXPECT_EQ(clock.NowNs(), t) << "simulated time moved inside a served tick " << i;
  }
  hal::RobotState s;
  t += period;
  clock.AdvanceTo(t);
  hal::HalStatus w;
  std::int64_t allocs;
  {
    AllocGuard guard;
    w = hal.Write(cmd);
    (void)hal.Read(&s);
    clock.AdvanceTo(t + 1);
    allocs = guard.allocations();
  }
  EXPECT_EQ(allocs, 0);
  EXPECT_EQ(w, hal::HalStatus::kOk);
  EXPECT_EQ(s.stamp_ns, t);
  EXPECT_EQ(clock.grace_expiries(), 0u);
  std::uint64_t missing = 0, late = 0;
  for (int m = 0; m < hal.motor_count(); ++m) missing += hal.counters().motor[static_cast<std::size_t>(m)].missing;
  for (int b = 0; b < hal.bus_count(); ++b) late += hal.counters().bus[static_cast<std::size_t>(b)].rx_late;
  EXPECT_EQ(missing, 0u);
  EXPECT_EQ(late, 0u);

  // Silent drivers: one grace of wall time, then the peer counts as absent; the tick jumps to
  // the bus deadlines and every motor misses its reply.
  e.silent.store(true);
  const std::uint64_t before = clock.grace_expiries();
  t = clock.NowNs() + period;
  clock.AdvanceTo(t);
  (void)hal.Write(cmd);
  EXPECT_GT(clock.grace_expiries(), before);
  EXPECT_GT(clock.NowNs(), t);                                  // jumped to a bus deadline
  EXPECT_LE(clock.NowNs(), t + hal.bus_deadline_ns(0) + period);  // never past the deadlines
  std::uint64_t missing_after = 0;
  for (int m = 0; m < hal.motor_count(); ++m) missing_after += hal.counters().motor[static_cast<std::size_t>(m)].missing;
  EXPECT_EQ(missing_after, static_cast<std::uint64_t>(hal.motor_count()));
  e.silent.store(false);
  (void)hal.Deactivate();
}

}  // namespace
}  // namespace aclm::testing
