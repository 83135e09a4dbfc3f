// The CAN backend against the motor-driver emulator over the socketpair transport, on
// simulated time: lifecycle, bumpless start, one frame per motor per tick, closed loop, and
// every rung of the fault ladder.
#include <gtest/gtest.h>
#include <linux/can/error.h>
#include <sys/socket.h>

#include <cmath>
#include <csignal>
#include <limits>
#include <string>
#include <vector>

#include "aclm/base/check.h"
#include "aclm/hal/can/imu_frame.h"
#include "aclm/hal/can/shutdown_signal.h"
#include "aclm/testing/alloc_guard.h"
#include "can_rig.h"

namespace aclm::testing {
namespace {

using hal::HalStatus;
using hal::JointCommand;
using hal::Lifecycle;
using hal::RobotCommand;
using hal::RobotState;

RobotCommand Hold(double q, double kp, double kd) {
  RobotCommand c;
  for (JointCommand& j : c.joints) j = JointCommand{q, 0.0, kp, kd, 0.0};
  return c;
}

int Count(const RobotState& s, std::uint32_t bit) {
  int n = 0;
  for (const hal::JointState& j : s.joints) n += (j.status & bit) != 0 ? 1 : 0;
  return n;
}

constexpr int kMappedJoints = hal::kJoints;  // the default map drives all 19

TEST(CanBackend, InactivePollsWithZeroGains) {
  CanRig rig(DefaultCanConfig());
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kInactive);
  EXPECT_EQ(rig.Step(Hold(0.5, 100.0, 2.0)), HalStatus::kNotActive);
  RobotState s;
  EXPECT_EQ(rig.hal->Read(&s), HalStatus::kOk);
  EXPECT_EQ(Count(s, hal::kJointValid), kMappedJoints);
  for (int m = 0; m < rig.emu->motor_count(); ++m) {
    const sim_hal::EmulatedMotor& em = rig.emu->motor(m);
    EXPECT_FALSE(em.motor_mode) << m;
    EXPECT_EQ(em.commands, 1u) << m;
    EXPECT_EQ(em.cmd.kp, 0.0) << m;
    EXPECT_EQ(em.cmd.kd, 0.0) << m;
    EXPECT_NEAR(em.cmd.tau_ff, 0.0, 0.05) << m;  // within one torque LSB of zero
    EXPECT_EQ(em.enters, 0u);
  }
  EXPECT_TRUE(s.imu.valid);
  EXPECT_NEAR(s.imu.accel[2], 9.81, 5e-3);
  EXPECT_NEAR(s.imu.quat_wxyz[0], 1.0, 1e-4);
}

TEST(CanBackend, HandshakeEntersMotorModeOnceAndNeverSetsZero) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kActive);
  EXPECT_EQ(rig.hal->counters().handshakes, 1u);
  for (int m = 0; m < rig.emu->motor_count(); ++m) {
    EXPECT_TRUE(rig.emu->motor(m).motor_mode) << m;
    EXPECT_EQ(rig.emu->motor(m).enters, 1u) << m;
  }
  for (int i = 0; i < 50; ++i) ASSERT_EQ(rig.Step(Hold(0.0, 10.0, 1.0)), HalStatus::kOk);
  ASSERT_EQ(rig.hal->Deactivate(), HalStatus::kOk);
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kInactive);
  for (int m = 0; m < rig.emu->motor_count(); ++m) {
    EXPECT_FALSE(rig.emu->motor(m).motor_mode) << m;
    EXPECT_EQ(rig.emu->motor(m).exits, 1u) << m;
    EXPECT_EQ(rig.emu->motor(m).zeros, 0u) << m;  // set-zero is never sent
  }
}

TEST(CanBackend, HandshakeTimesOutWhenAMotorNeverAnswers) {
  CanRig rig(DefaultCanConfig());
  rig.emu->faults().silent = true;
  rig.emu->faults().silent_bus = 3;
  const std::int64_t t0 = rig.clock.NowNs();
  EXPECT_EQ(rig.hal->Activate(), HalStatus::kTimeout);
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kInactive);
  EXPECT_EQ(rig.hal->counters().handshake_timeouts, 1u);
  // Simulated time: at least the configured timeout passed, and not much more (one attempt).
  EXPECT_GE(rig.clock.NowNs() - t0, rig.hal->config().handshake_timeout_ns);
  EXPECT_LE(rig.clock.NowNs() - t0, rig.hal->config().handshake_timeout_ns + 2 * rig.period_ns);
  for (int m = 0; m < rig.emu->motor_count(); ++m) EXPECT_FALSE(rig.emu->motor(m).motor_mode) << m;  // exit sent
}

TEST(CanBackend, BumplessStartHoldsMeasuredPositionAndRampsKp) {
  hal::can::CanBackendConfig cfg = DefaultCanConfig();
  cfg.kp_ramp_ticks = 20;
  CanRig rig(cfg);
  for (int j = 0; j < hal::kJoints; ++j) rig.emu->set_joint_q(j, 0.1 * (j % 7) - 0.3);
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  const RobotCommand cmd = Hold(0.8, 200.0, 2.0);
  const hal::can::MotorCodec& codec = hal::can::DefaultMitCodec();
  double prev_kp = -1.0;
  for (int tick = 0; tick <= cfg.kp_ramp_ticks + 2; ++tick) {
    ASSERT_EQ(rig.Step(cmd), HalStatus::kOk) << tick;
    for (int m = 0; m < rig.hal->motor_count(); ++m) {
      const hal::can::MotorConfig& mc = cfg.map.motors[static_cast<std::size_t>(m)];
      const hal::can::MotorRange& r = cfg.map.models[static_cast<std::size_t>(mc.model)].range;
      const can_frame& f = rig.hal->last_sent(m);
      JointCommand sent;
      ASSERT_EQ(codec.DecodeCommand(r, f.data, f.can_dlc, &sent), hal::can::CodecStatus::kOk);
      const double share = (mc.joint == hal::ArmJoint(1)) ? 0.5 : 1.0;
      const double q_meas = mc.direction * (0.1 * (mc.joint % 7) - 0.3);
      const double lsb_p = hal::can::Lsb(r.p_min, r.p_max, 16), lsb_kp = hal::can::Lsb(r.kp_min, r.kp_max, 12);
      if (tick == 0) {
        // First active command: q_des = measured (≤ 1 LSB on the wire plus one reply LSB), kp = 0.
        EXPECT_NEAR(sent.q_des, q_meas, 2 * lsb_p + 1e-9) << m;
        EXPECT_EQ(sent.kp, 0.0) << m;
      }
      const double a = std::min(1.0, static_cast<double>(tick) / cfg.kp_ramp_ticks);
      EXPECT_NEAR(sent.kp, a * 200.0 * share, lsb_kp + 1e-9) << "tick " << tick << " motor " << m;
    }
    const can_frame& f0 = rig.hal->last_sent(0);
    JointCommand s0;
    ASSERT_EQ(codec.DecodeCommand(cfg.map.models[0].range, f0.data, 8, &s0), hal::can::CodecStatus::kOk);
    EXPECT_GE(s0.kp, prev_kp);
    prev_kp = s0.kp;
  }
  EXPECT_DOUBLE_EQ(rig.hal->ramp(0), 1.0);
}

TEST(CanBackend, ExactlyOneCommandAndOneReplyPerMotorPerTick) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  std::vector<std::uint64_t> rx0, rep0;
  for (int m = 0; m < rig.emu->motor_count(); ++m) {
    rx0.push_back(rig.emu->motor(m).rx_frames);
    rep0.push_back(rig.hal->counters().motor[static_cast<std::size_t>(m)].replies);
  }
  const std::uint64_t imu0 = rig.emu->counters().imu_requests;
  constexpr int kTicks = 100;
  for (int i = 0; i < kTicks; ++i) ASSERT_EQ(rig.Step(Hold(0.0, 20.0, 1.0)), HalStatus::kOk);
  for (int m = 0; m < rig.emu->motor_count(); ++m) {
    EXPECT_EQ(rig.emu->motor(m).rx_frames - rx0[static_cast<std::size_t>(m)], static_cast<std::uint64_t>(kTicks)) << m;
    EXPECT_EQ(rig.hal->counters().motor[static_cast<std::size_t>(m)].replies - rep0[static_cast<std::size_t>(m)],
              static_cast<std::uint64_t>(kTicks)) << m;
  }
  EXPECT_EQ(rig.emu->counters().imu_requests - imu0, static_cast<std::uint64_t>(kTicks));
  for (int b = 0; b < rig.hal->bus_count(); ++b) {
    EXPECT_EQ(rig.hal->counters().bus[static_cast<std::size_t>(b)].rx_duplicate, 0u);
    EXPECT_EQ(rig.hal->counters().bus[static_cast<std::size_t>(b)].deadline_misses, 0u);
  }
}

TEST(CanBackend, ClosedLoopTracksAPositionTarget) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  const RobotCommand cmd = Hold(0.3, 40.0, 1.5);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(rig.Step(cmd), HalStatus::kOk) << i;
  RobotState s;
  ASSERT_EQ(rig.hal->Read(&s), HalStatus::kOk);
  for (int j = 0; j < hal::kJoints; ++j) {
    EXPECT_NEAR(s.joints[static_cast<std::size_t>(j)].q, 0.3, 2e-3) << hal::kJointNames[static_cast<std::size_t>(j)];
    EXPECT_NEAR(rig.emu->joint_q(j), 0.3, 2e-3) << j;
    EXPECT_NEAR(s.joints[static_cast<std::size_t>(j)].dq, 0.0, 0.05) << j;
  }
  EXPECT_EQ(s.seq, rig.hal->counters().ticks);
}

TEST(CanBackend, StaleAfterTwoMissingTicksThenDampingAfterTenLatched) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  const RobotCommand cmd = Hold(0.0, 30.0, 1.0);
  for (int i = 0; i < 20; ++i) ASSERT_EQ(rig.Step(cmd), HalStatus::kOk);
  rig.emu->faults().silent = true;
  rig.emu->faults().silent_bus = 2;  // LH leg
  RobotState s;
  EXPECT_EQ(rig.Step(cmd), HalStatus::kOk);  // one missing tick: not yet stale
  EXPECT_EQ(rig.hal->Read(&s), HalStatus::kOk);
  EXPECT_EQ(s.joints[static_cast<std::size_t>(hal::LegJoint(2, 0))].status & hal::kJointValid, 0u);
  EXPECT_EQ(s.joints[static_cast<std::size_t>(hal::LegJoint(2, 0))].status & hal::kJointStale, 0u);
  EXPECT_EQ(rig.Step(cmd), HalStatus::kStale);  // second missing tick: stale
  ASSERT_EQ(rig.hal->Read(&s), HalStatus::kStale);
  EXPECT_EQ(Count(s, hal::kJointStale), 3);
  EXPECT_NE(s.joints[static_cast<std::size_t>(hal::LegJoint(2, 2))].status & hal::kJointStale, 0u);
  for (int i = 3; i < 10; ++i) EXPECT_EQ(rig.Step(cmd), HalStatus::kStale) << i;
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kActive);
  HalStatus tenth;
  std::int64_t allocs;
  {
    AllocGuard guard;  // the tick that latches damping also writes the rung's text
    tenth = rig.Step(cmd);
    allocs = guard.allocations();
  }
  EXPECT_EQ(allocs, 0);
  EXPECT_EQ(tenth, HalStatus::kFault);  // tenth missing tick
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kFault);
  EXPECT_STREQ(rig.hal->counters().fault_reason, "missing");
  EXPECT_EQ(rig.hal->counters().damping_entries, 1u);
  // The rung in words: which motor (an LH leg motor on bus 2), how many ticks, the limit.
  const std::string detail = rig.hal->counters().fault_detail.data();
  EXPECT_NE(detail.find("rung missing: motor "), std::string::npos) << detail;
  EXPECT_NE(detail.find("(lh_"), std::string::npos) << detail;
  EXPECT_NE(detail.find("bus 2"), std::string::npos) << detail;
  EXPECT_NE(detail.find("10 consecutive ticks without a reply, limit 10"), std::string::npos) << detail;
  // Damping from now on, to every motor that can hear it: kp = 0, kd = damping_kd, τ = 0.
  rig.emu->faults().silent = false;
  EXPECT_EQ(rig.Step(cmd), HalStatus::kFault);
  for (int m = 0; m < rig.emu->motor_count(); ++m) {
    const sim_hal::EmulatedMotor& em = rig.emu->motor(m);
    const double share = rig.hal->config().map.motors[static_cast<std::size_t>(m)].joint == hal::ArmJoint(1) ? 0.5 : 1.0;
    EXPECT_EQ(em.cmd.kp, 0.0) << m;
    EXPECT_NEAR(em.cmd.kd, rig.hal->config().damping_kd * share, 0.01) << m;
    EXPECT_NEAR(em.cmd.tau_ff, 0.0, 0.1) << m;
  }
  // Latched: healthy replies do not clear it.
  for (int i = 0; i < 20; ++i) EXPECT_EQ(rig.Step(cmd), HalStatus::kFault);
  EXPECT_EQ(rig.hal->Activate(), HalStatus::kFault);
  ASSERT_EQ(rig.hal->ResetFault(), HalStatus::kOk);
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kInactive);
  for (int m = 0; m < rig.emu->motor_count(); ++m) EXPECT_FALSE(rig.emu->motor(m).motor_mode) << m;
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  EXPECT_EQ(rig.Step(cmd), HalStatus::kOk);
}

TEST(CanBackend, LossAboveTenPercentOverTheWindowLatchesDamping) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  rig.emu->faults().drop_fraction = 0.3;
  rig.emu->faults().seed = 7;
  const RobotCommand cmd = Hold(0.0, 10.0, 1.0);
  int ticks = 0;
  while (rig.hal->lifecycle() == Lifecycle::kActive && ticks < 250) {
    (void)rig.Step(cmd);
    ++ticks;
  }
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kFault);
  EXPECT_STREQ(rig.hal->counters().fault_reason, "loss");
  EXPECT_NE(std::string(rig.hal->counters().fault_detail.data()).find("ticks missing in the loss window, limit 25"),
            std::string::npos)
      << rig.hal->counters().fault_detail.data();
  const int m = rig.hal->counters().fault_motor;
  ASSERT_GE(m, 0);
  EXPECT_GT(rig.hal->counters().motor[static_cast<std::size_t>(m)].window_losses, 25);  // > 10 % of 250
  EXPECT_LT(rig.hal->counters().motor[static_cast<std::size_t>(m)].consecutive_missing, 10);
}

TEST(CanBackend, LowLossIsToleratedWithoutDamping) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  rig.emu->faults().drop_fraction = 0.02;
  rig.emu->faults().seed = 3;
  const RobotCommand cmd = Hold(0.0, 10.0, 1.0);
  for (int i = 0; i < 1000; ++i) (void)rig.Step(cmd);
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kActive);
  std::uint64_t missing = 0;
  for (int m = 0; m < rig.hal->motor_count(); ++m) missing += rig.hal->counters().motor[static_cast<std::size_t>(m)].missing;
  EXPECT_GT(missing, 0u);  // the fault really was injected
}

TEST(CanBackend, CollectNeverWaitsPastTheBusDeadline) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  rig.emu->faults().silent = true;  // nobody answers: every bus waits until its deadline
  rig.clock.Advance(rig.period_ns);
  const std::int64_t t0 = rig.clock.NowNs();
  (void)rig.hal->Write(Hold(0.0, 1.0, 0.1));
  std::int64_t max_deadline = 0;
  for (int b = 0; b < rig.hal->bus_count(); ++b) max_deadline = std::max(max_deadline, rig.hal->bus_deadline_ns(b));
  EXPECT_EQ(rig.clock.NowNs() - t0, max_deadline);  // simulated ns: exactly the latest deadline
  for (int b = 0; b < rig.hal->bus_count(); ++b) EXPECT_EQ(rig.hal->counters().bus[static_cast<std::size_t>(b)].deadline_misses, 1u);
  // Leg bus: 750 bits at 1 Mbit/s = 750 µs + the 300 µs margin.
  EXPECT_EQ(rig.hal->bus_deadline_ns(0), 750'000 + 300'000);
}

TEST(CanBackend, DelayedRepliesWithinTheDeadlineAreFineBeyondItAreLate) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  const RobotCommand cmd = Hold(0.0, 10.0, 1.0);
  rig.emu->faults().delay_ns = 200'000;  // 200 µs < the 1.05 ms leg-bus deadline
  for (int i = 0; i < 20; ++i) ASSERT_EQ(rig.Step(cmd), HalStatus::kOk);
  rig.emu->faults().delay_ns = 1'500'000;  // beyond every bus's deadline, within the period
  EXPECT_EQ(rig.Step(cmd), HalStatus::kOk);
  EXPECT_EQ(rig.Step(cmd), HalStatus::kStale);
  std::uint64_t late = 0;
  for (int b = 0; b < rig.hal->bus_count(); ++b) late += rig.hal->counters().bus[static_cast<std::size_t>(b)].rx_late;
  EXPECT_GE(late, static_cast<std::uint64_t>(rig.hal->motor_count()));  // the first tick's replies, drained late
  rig.emu->faults().delay_ns = 0;
  EXPECT_EQ(rig.Step(cmd), HalStatus::kOk);  // recovered before the damping rung
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kActive);
}

TEST(CanBackend, BusOffMarksBusStaleAndRecoversWithAFreshHandshake) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  const RobotCommand cmd = Hold(0.2, 20.0, 1.0);
  for (int i = 0; i < 30; ++i) ASSERT_EQ(rig.Step(cmd), HalStatus::kOk);
  const int bus = 1;  // RF leg
  rig.emu->InjectBusOff(bus, rig.clock.NowNs(), 3 * rig.period_ns);
  EXPECT_EQ(rig.Step(cmd), HalStatus::kIoError);
  const hal::can::CanBusCounters& bc = rig.hal->counters().bus[bus];
  EXPECT_EQ(bc.bus_off_events, 1u);
  EXPECT_EQ(bc.state, hal::can::BusState::kBusOff);
  RobotState s;
  (void)rig.hal->Read(&s);
  for (int j = 0; j < 3; ++j) EXPECT_NE(s.joints[static_cast<std::size_t>(hal::LegJoint(1, j))].status & hal::kJointStale, 0u);
  EXPECT_NE(s.joints[static_cast<std::size_t>(hal::LegJoint(0, 0))].status & hal::kJointValid, 0u);  // other buses fine
  int ticks = 0;
  while (bc.state != hal::can::BusState::kOk && ticks < 8) {
    (void)rig.Step(cmd);
    ++ticks;
  }
  EXPECT_EQ(bc.state, hal::can::BusState::kOk);
  EXPECT_EQ(bc.recoveries, 1u);
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kActive);  // recovered within the 10-tick rung
  for (int m = 0; m < rig.emu->motor_count(); ++m) {
    const bool on_bus = rig.hal->config().map.motors[static_cast<std::size_t>(m)].bus == bus;
    // A fresh handshake on that bus only: enter frames every tick until all answered.
    if (on_bus) {
      EXPECT_GE(rig.emu->motor(m).enters, 2u) << m;
      EXPECT_TRUE(rig.emu->motor(m).motor_mode) << m;
    } else {
      EXPECT_EQ(rig.emu->motor(m).enters, 1u) << m;
    }
  }
  EXPECT_LT(rig.hal->ramp(hal::LegJoint(1, 0)), 1.0);    // bumpless restart of that leg
  EXPECT_DOUBLE_EQ(rig.hal->ramp(hal::LegJoint(0, 0)), 1.0);
  EXPECT_EQ(rig.Step(cmd), HalStatus::kOk);
  EXPECT_GT(bc.error_frames, 1u);  // bus-off and restarted
}

TEST(CanBackend, LongBusOffEndsInDamping) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  const RobotCommand cmd = Hold(0.0, 20.0, 1.0);
  rig.emu->InjectBusOff(0, rig.clock.NowNs(), 50 * rig.period_ns);  // restart-ms 100
  for (int i = 0; i < 10; ++i) (void)rig.Step(cmd);
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kFault);
  for (int i = 0; i < 60; ++i) (void)rig.Step(cmd);
  EXPECT_EQ(rig.hal->counters().bus[0].recoveries, 1u);  // the bus came back, damping stays latched
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kFault);
}

TEST(CanBackend, MalformedFramesAreCountedAndIgnored) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  rig.emu->faults().garbage_every = 3;
  const RobotCommand cmd = Hold(0.0, 10.0, 1.0);
  for (int i = 0; i < 50; ++i) ASSERT_EQ(rig.Step(cmd), HalStatus::kOk) << i;
  // And bytes that are not a can_frame at all, straight into bus 0's wire.
  const char junk[5] = {1, 2, 3, 4, 5};
  ASSERT_EQ(send(rig.far[0]->fd(), junk, sizeof(junk), 0), 5);
  ASSERT_EQ(rig.Step(cmd), HalStatus::kOk);
  std::uint64_t wrong_len = 0, unknown = 0, bad = 0;
  for (int b = 0; b < rig.hal->bus_count(); ++b) {
    const hal::can::CanBusCounters& c = rig.hal->counters().bus[static_cast<std::size_t>(b)];
    wrong_len += c.rx_wrong_length;
    unknown += c.rx_unknown_id;
    bad += c.rx_bad_frame;
  }
  EXPECT_GT(wrong_len, 0u);
  EXPECT_GT(unknown, 0u);
  EXPECT_GT(bad, 1u);  // remote frames + the 5-byte junk
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kActive);
  RobotState s;
  EXPECT_EQ(rig.hal->Read(&s), HalStatus::kOk);
  EXPECT_EQ(Count(s, hal::kJointValid), kMappedJoints);
}

TEST(CanBackend, EnobufsIsCountedAndNotRetried) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  const RobotCommand cmd = Hold(0.0, 10.0, 1.0);
  const std::uint64_t rx_before = rig.emu->motor(3).rx_frames;  // RF hip, bus 1, first on the bus
  rig.near[1]->InjectSendFailures(1, hal::can::TransportStatus::kNoBuffers);
  EXPECT_EQ(rig.Step(cmd), HalStatus::kOk);  // one missing tick is not yet stale
  EXPECT_EQ(rig.hal->counters().bus[1].tx_enobufs, 1u);
  EXPECT_EQ(rig.emu->motor(3).rx_frames, rx_before);  // nothing sent, no retry within the tick
  EXPECT_EQ(rig.hal->counters().motor[3].consecutive_missing, 1);
  EXPECT_EQ(rig.Step(cmd), HalStatus::kOk);
  EXPECT_EQ(rig.emu->motor(3).rx_frames, rx_before + 1);
}

TEST(CanBackend, DualMotorJointDisagreementIsAFault) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  const RobotCommand cmd = Hold(0.0, 10.0, 1.0);
  rig.emu->faults().dual_skew_rad = 0.01;  // within the 0.02 rad tolerance
  for (int i = 0; i < 10; ++i) ASSERT_EQ(rig.Step(cmd), HalStatus::kOk);
  rig.emu->faults().dual_skew_rad = 0.05;
  RobotState s;
  (void)rig.Step(cmd);
  (void)rig.hal->Read(&s);
  EXPECT_NE(s.joints[static_cast<std::size_t>(hal::ArmJoint(1))].status & hal::kJointFault, 0u);
  EXPECT_EQ(s.joints[static_cast<std::size_t>(hal::ArmJoint(0))].status & hal::kJointFault, 0u);
  (void)rig.Step(cmd);
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kActive);
  EXPECT_EQ(rig.Step(cmd), HalStatus::kFault);  // third disagreeing tick
  EXPECT_STREQ(rig.hal->counters().fault_reason, "dual mismatch");
  EXPECT_NE(std::string(rig.hal->counters().fault_detail.data()).find("rung dual mismatch: motor "), std::string::npos);
  EXPECT_NE(std::string(rig.hal->counters().fault_detail.data()).find("(arm_2"), std::string::npos)
      << rig.hal->counters().fault_detail.data();
  EXPECT_NE(std::string(rig.hal->counters().fault_detail.data()).find("3 consecutive ticks the two motors disagree, limit 3"),
            std::string::npos);
}

TEST(CanBackend, NonFiniteCommandIsRefusedAndNothingSent) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  RobotCommand cmd = Hold(0.0, 10.0, 1.0);
  ASSERT_EQ(rig.Step(cmd), HalStatus::kOk);
  const std::uint64_t before = rig.emu->counters().rx_frames;
  cmd.joints[5].tau_ff = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(rig.Step(cmd), HalStatus::kInvalidCommand);
  cmd.joints[5].tau_ff = 0.0;
  cmd.joints[7].kp = -1.0;
  EXPECT_EQ(rig.Step(cmd), HalStatus::kInvalidCommand);
  EXPECT_EQ(rig.emu->counters().rx_frames, before);
  EXPECT_EQ(rig.hal->counters().invalid_commands, 2u);
}

TEST(CanBackend, ShutdownSignalSendsExitFramesToEveryMotor) {
  hal::can::InstallShutdownSignalHandlers();
  hal::can::ClearShutdownRequest();
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  const RobotCommand cmd = Hold(0.0, 10.0, 1.0);
  ASSERT_EQ(rig.Step(cmd), HalStatus::kOk);
  ASSERT_EQ(std::raise(SIGTERM), 0);
  EXPECT_TRUE(hal::can::ShutdownRequested());
  EXPECT_EQ(rig.Step(cmd), HalStatus::kNotActive);
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kInactive);
  EXPECT_EQ(rig.hal->counters().exits_on_signal, 1u);
  for (int m = 0; m < rig.emu->motor_count(); ++m) {
    EXPECT_EQ(rig.emu->motor(m).exits, 1u) << m;
    EXPECT_FALSE(rig.emu->motor(m).motor_mode) << m;
  }
  hal::can::ClearShutdownRequest();
}

TEST(CanBackend, DriverWatchdogDropsMotorModeWhenCommandsStop) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  ASSERT_EQ(rig.Step(Hold(0.0, 10.0, 1.0)), HalStatus::kOk);
  rig.clock.Advance(30'000'000);  // 30 ms without a frame > 25 ms watchdog
  (void)rig.emu->Pump(rig.clock.NowNs());
  for (int m = 0; m < rig.emu->motor_count(); ++m) {
    EXPECT_FALSE(rig.emu->motor(m).motor_mode) << m;
    EXPECT_EQ(rig.emu->motor(m).watchdog_trips, 1u) << m;
  }
}

// Issue 13: after a gap longer than the drivers' watchdog (they left motor mode), the next
// command tick sends enter-motor-mode again and ramps the joints back in (it used to keep
// sending commands to motors that ignore them: `ready` stayed true).
TEST(CanBackend, MotorsReEnterMotorModeAfterAWatchdogGap) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  const RobotCommand cmd = Hold(0.0, 10.0, 1.0);
  for (int i = 0; i < 5; ++i) ASSERT_EQ(rig.Step(cmd), HalStatus::kOk);
  EXPECT_EQ(rig.hal->counters().watchdog_reentries, 0u);
  rig.clock.Advance(30'000'000);  // a stalled loop: 30 ms without a frame
  (void)rig.emu->Pump(rig.clock.NowNs());
  for (int m = 0; m < rig.emu->motor_count(); ++m) ASSERT_FALSE(rig.emu->motor(m).motor_mode) << m;
  std::vector<std::uint64_t> enters0;
  for (int m = 0; m < rig.emu->motor_count(); ++m) enters0.push_back(rig.emu->motor(m).enters);
  (void)rig.Step(cmd);
  EXPECT_EQ(rig.hal->counters().watchdog_reentries, static_cast<std::uint64_t>(rig.hal->motor_count()));
  for (int m = 0; m < rig.emu->motor_count(); ++m) {
    EXPECT_EQ(rig.emu->motor(m).enters, enters0[static_cast<std::size_t>(m)] + 1) << m;
  }
  for (int m = 0; m < rig.emu->motor_count(); ++m) EXPECT_TRUE(rig.emu->motor(m).motor_mode) << m;
  EXPECT_LT(rig.hal->ramp(0), 0.5);  // bumpless again
  for (int i = 0; i < 15; ++i) EXPECT_EQ(rig.Step(cmd), HalStatus::kOk) << i;
  EXPECT_DOUBLE_EQ(rig.hal->ramp(0), 1.0);
  EXPECT_EQ(rig.hal->counters().watchdog_reentries, static_cast<std::uint64_t>(rig.hal->motor_count()));
}

// A peer beside the emulator that answers IMU requests itself with a fixed or advancing seq
// (the emulator's IMU is moved to another request id so it stays silent). It injects the three
// reply frames once per backend tick, while the backend collects.
class ImuPeer : public hal::can::ManualCanClock::Peer {
 public:
  ImuPeer(CanRig* rig, bool frozen) : rig_(rig), frozen_(frozen) {}
  // The peer is declared after the rig, so it dies first; the rig's CanRobotHal still ticks
  // the clock in its destructor (the exit frames). Hand the clock back to the emulator, or that
  // tick calls a destroyed peer (found by ASan+UBSan: "invalid vptr" in ManualCanClock::WaitReadable).
  ~ImuPeer() override { rig_->clock.set_peer(rig_->emu.get()); }
  ImuPeer(const ImuPeer&) = delete;
  ImuPeer& operator=(const ImuPeer&) = delete;
  std::int64_t Pump(std::int64_t now_ns) noexcept override {
    const std::int64_t next = rig_->emu->Pump(now_ns);
    const std::uint64_t tick = rig_->hal->counters().ticks;  // the tick in progress is tick + 1
    if (!armed_ || tick == last_tick_) return next;
    last_tick_ = tick;
    hal::ImuState s;
    s.accel = {0.0, 0.0, 9.81};
    s.seq = frozen_ ? 7u : static_cast<std::uint32_t>(100 + tick);
    const hal::can::ImuConfig& imu = rig_->hal->config().map.imu;
    for (int part = 0; part < hal::can::kImuReplyFrames; ++part) {
      std::uint8_t d[8];
      hal::can::EncodeImuPart(static_cast<hal::can::ImuPart>(part), s, d);
      (void)rig_->far[static_cast<std::size_t>(imu.bus)]->Send(
          hal::can::MakeFrame(imu.reply_base_id + static_cast<std::uint32_t>(part), d, 8));
    }
    ++injected_;
    return next;
  }
  bool armed_ = false;  // set after Activate
  std::uint64_t last_tick_ = ~std::uint64_t{0};
  int injected_ = 0;

 private:
  CanRig* rig_;
  bool frozen_;
};

sim_hal::EmulatorConfig EmulatorWithoutImu() {
  sim_hal::EmulatorConfig e;
  e.map = DefaultCanConfig().map;
  e.map.imu.request_id = 0x7F0;  // never requested: the emulator's IMU stays silent
  return e;
}

// Issue 13: a frozen IMU (every sample with the same seq) was accepted as fresh. The first
// sample is taken; repeats are rejected and counted, and the IMU goes stale.
TEST(CanBackend, FrozenImuSamplesAreRejected) {
  CanRig rig(DefaultCanConfig(), EmulatorWithoutImu());
  ImuPeer peer(&rig, /*frozen=*/true);
  rig.clock.set_peer(&peer);
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  peer.armed_ = true;
  const RobotCommand cmd = Hold(0.0, 10.0, 1.0);
  const std::uint64_t samples0 = rig.hal->counters().imu_samples;
  HalStatus last = HalStatus::kOk;
  for (int i = 0; i < 6; ++i) last = rig.Step(cmd);
  EXPECT_GE(peer.injected_, 5);
  EXPECT_LE(rig.hal->counters().imu_samples - samples0, 1u);
  EXPECT_GE(rig.hal->counters().imu_frozen, 4u);
  RobotState st;
  EXPECT_EQ(rig.hal->Read(&st), HalStatus::kStale);
  EXPECT_EQ(last, HalStatus::kStale);
  EXPECT_FALSE(st.imu.valid);
}

// The same peer with an advancing seq: every sample accepted (the check is not a false alarm).
TEST(CanBackend, AdvancingImuSamplesAreAccepted) {
  CanRig rig(DefaultCanConfig(), EmulatorWithoutImu());
  ImuPeer peer(&rig, /*frozen=*/false);
  rig.clock.set_peer(&peer);
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  peer.armed_ = true;
  const std::uint64_t samples0 = rig.hal->counters().imu_samples;
  for (int i = 0; i < 6; ++i) EXPECT_EQ(rig.Step(Hold(0.0, 10.0, 1.0)), HalStatus::kOk) << i;
  EXPECT_EQ(rig.hal->counters().imu_samples - samples0, 6u);
  EXPECT_EQ(rig.hal->counters().imu_frozen, 0u);
}

// Issue 13: IMU replies in a tick whose request did not go out are not this tick's sample:
// counted as unrequested, not accepted.
TEST(CanBackend, UnrequestedImuFramesAreNotAccepted) {
  CanRig rig(DefaultCanConfig(), EmulatorWithoutImu());
  ImuPeer peer(&rig, /*frozen=*/false);
  rig.clock.set_peer(&peer);
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  peer.armed_ = true;
  const RobotCommand cmd = Hold(0.0, 10.0, 1.0);
  ASSERT_EQ(rig.Step(cmd), HalStatus::kOk);
  const std::uint64_t samples0 = rig.hal->counters().imu_samples;
  // Every send on the IMU's bus fails this tick (its motors and the IMU request).
  const int imu_bus = rig.hal->config().map.imu.bus;
  rig.near[static_cast<std::size_t>(imu_bus)]->InjectSendFailures(8, hal::can::TransportStatus::kNoBuffers);
  (void)rig.Step(cmd);
  EXPECT_EQ(rig.hal->counters().imu_samples, samples0);
  EXPECT_EQ(rig.hal->counters().imu_unrequested, 3u);
}

// Issue 13: no code installed the safe-stop handler, so a failed ACLM_DEMAND aborted without
// damping. With InstallCanSafeStop, the dying process sends every motor a damping frame
// first: the emulator (in this, the parent process, on the other end of the socket pairs)
// receives kp = 0, kd = damping_kd from the child that died.
TEST(CanBackendDeathTest, FailedDemandSendsDampingBeforeTheProcessEnds) {
  GTEST_FLAG_SET(death_test_style, "fast");  // fork: the child shares the socket pairs
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  for (int i = 0; i < 3; ++i) ASSERT_EQ(rig.Step(Hold(0.2, 40.0, 1.0)), HalStatus::kOk);
  (void)rig.emu->Pump(rig.clock.NowNs());
  for (int m = 0; m < rig.emu->motor_count(); ++m) ASSERT_GT(rig.emu->motor(m).cmd.kp, 0.0) << m;
  hcan::CanRobotHal* hals[1] = {rig.hal.get()};
  EXPECT_DEATH(
      {
        hcan::InstallCanSafeStop(hals, 1);
        ACLM_DEMAND(false, "test demand");
      },
      "safe stop: damping sent to every CAN motor");
  rig.clock.Advance(rig.period_ns);
  (void)rig.emu->Pump(rig.clock.NowNs());
  for (int m = 0; m < rig.emu->motor_count(); ++m) {
    const double share = rig.hal->config().map.motors[static_cast<std::size_t>(m)].joint == hal::ArmJoint(1) ? 0.5 : 1.0;
    EXPECT_EQ(rig.emu->motor(m).cmd.kp, 0.0) << m;
    EXPECT_NEAR(rig.emu->motor(m).cmd.kd, rig.hal->config().damping_kd * share, 0.01) << m;
  }
  hcan::InstallCanSafeStop(nullptr, 0);  // this process: the default handler again
}

// A peer beside the emulator that, once armed, sends one forged reply for motor 0 (another
// position) while the backend collects: a second, different answer from that motor.
class SpoofPeer : public hal::can::ManualCanClock::Peer {
 public:
  explicit SpoofPeer(CanRig* rig) : rig_(rig) {}
  ~SpoofPeer() override { rig_->clock.set_peer(rig_->emu.get()); }  // as ~ImuPeer
  SpoofPeer(const SpoofPeer&) = delete;
  SpoofPeer& operator=(const SpoofPeer&) = delete;
  std::int64_t Pump(std::int64_t now_ns) noexcept override {
    const std::int64_t next = rig_->emu->Pump(now_ns);
    if (!armed_) return next;
    armed_ = false;
    const hcan::BusMap& map = rig_->hal->config().map;
    const hcan::MotorConfig& mc = map.motors[0];
    hcan::MotorReply forged;
    forged.motor_id = static_cast<std::uint8_t>(mc.can_id);
    forged.q = 2.5;  // far from where the joint is
    std::uint8_t d[8];
    std::uint8_t len = 0;
    (void)hcan::DefaultMitCodec().EncodeReply(map.models[static_cast<std::size_t>(mc.model)].range, forged, d, &len);
    (void)rig_->far[static_cast<std::size_t>(mc.bus)]->Send(
        hcan::MakeFrame(map.buses[static_cast<std::size_t>(mc.bus)].reply_id, d, len));
    return next;
  }
  bool armed_ = false;

 private:
  CanRig* rig_;
};

// Issue 13: a spoofed motor reply was not detected (the first of two replies was used, the
// second only counted as a duplicate). Two different replies from one motor in one tick are a
// conflict: counted, and neither is used (the joint reads not valid, with kJointFault).
TEST(CanBackend, ConflictingRepliesFromOneMotorAreDetectedAndNotUsed) {
  CanRig rig(DefaultCanConfig());
  SpoofPeer peer(&rig);
  rig.clock.set_peer(&peer);
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  const RobotCommand cmd = Hold(0.0, 10.0, 1.0);
  for (int i = 0; i < 5; ++i) ASSERT_EQ(rig.Step(cmd), HalStatus::kOk);
  const hcan::MotorConfig& mc = rig.hal->config().map.motors[0];
  RobotState before;
  (void)rig.hal->Read(&before);
  const double q_before = before.joints[static_cast<std::size_t>(mc.joint)].q;
  peer.armed_ = true;
  (void)rig.Step(cmd);
  RobotState s;
  (void)rig.hal->Read(&s);
  const hal::JointState& j = s.joints[static_cast<std::size_t>(mc.joint)];
  EXPECT_EQ(rig.hal->counters().bus[static_cast<std::size_t>(mc.bus)].rx_conflicting, 1u);
  EXPECT_EQ(j.status & hal::kJointValid, 0u);
  EXPECT_NE(j.status & hal::kJointFault, 0u);
  EXPECT_NEAR(j.q, q_before, 0.01) << "the forged position was used";
  EXPECT_EQ(rig.hal->counters().motor[0].consecutive_missing, 0) << "a conflict is not a missing reply";
  // The next tick is clean again.
  EXPECT_EQ(rig.Step(cmd), HalStatus::kOk);
  (void)rig.hal->Read(&s);
  EXPECT_NE(s.joints[static_cast<std::size_t>(mc.joint)].status & hal::kJointValid, 0u);
}

TEST(CanBackend, FullTickAllocatesNothingAndServesEveryMotor) {
  CanRig rig(DefaultCanConfig());
  ASSERT_TRUE(HooksInstalled());
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  const RobotCommand cmd = Hold(0.1, 20.0, 1.0);
  for (int i = 0; i < 5; ++i) ASSERT_EQ(rig.Step(cmd), HalStatus::kOk);
  const std::uint64_t ticks0 = rig.hal->counters().ticks;
  std::vector<std::uint64_t> replies0;
  for (int m = 0; m < rig.hal->motor_count(); ++m) replies0.push_back(rig.hal->counters().motor[static_cast<std::size_t>(m)].replies);
  rig.clock.Advance(rig.period_ns);
  RobotState s;
  HalStatus write_status, read_status;
  std::int64_t allocs;
  {
    AllocGuard guard;
    (void)rig.emu->Pump(rig.clock.NowNs());
    write_status = rig.hal->Write(cmd);
    read_status = rig.hal->Read(&s);
    allocs = guard.allocations();
  }
  EXPECT_EQ(allocs, 0);
  EXPECT_EQ(write_status, HalStatus::kOk);
  EXPECT_EQ(read_status, HalStatus::kOk);
  EXPECT_EQ(rig.hal->counters().ticks, ticks0 + 1);
  EXPECT_EQ(Count(s, hal::kJointValid), kMappedJoints);
  for (int m = 0; m < rig.hal->motor_count(); ++m) {
    EXPECT_EQ(rig.hal->counters().motor[static_cast<std::size_t>(m)].replies, replies0[static_cast<std::size_t>(m)] + 1) << m;
  }
  EXPECT_TRUE(s.imu.valid);
}

}  // namespace
}  // namespace aclm::testing

namespace aclm::testing {
namespace {

TEST(CanBackend, DestroyingAnActiveBackendSendsExitFrames) {
  CanRig rig(DefaultCanConfig());
  ASSERT_EQ(rig.hal->Activate(), hal::HalStatus::kOk);
  rig.hal.reset();
  for (int m = 0; m < rig.emu->motor_count(); ++m) {
    EXPECT_EQ(rig.emu->motor(m).exits, 1u) << m;
    EXPECT_FALSE(rig.emu->motor(m).motor_mode) << m;
  }
}

}  // namespace
}  // namespace aclm::testing
