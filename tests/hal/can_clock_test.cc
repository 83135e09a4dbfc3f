// The lockstep CAN clock (simulated time over real descriptors) and the emulator's ideal
// position servo, the two pieces of `aclm run --hal can --clock sim`.
#include "aclm/hal/can/can_clock.h"

#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdint>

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

}  // namespace
}  // namespace aclm::testing
