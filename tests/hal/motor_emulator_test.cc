// The motor-driver emulator core on its own: driver semantics frame by frame (the backend's
// tests cover it in the closed loop).
#include "aclm/sim_hal/motor_emulator.h"

#include <gtest/gtest.h>
#include <linux/can/error.h>

#include <memory>

#include "aclm/hal/can/imu_frame.h"

namespace aclm::testing {
namespace {

namespace hcan = ::aclm::hal::can;

struct OneBus {
  std::unique_ptr<hcan::FdCanTransport> host, drv;
  std::unique_ptr<sim_hal::MotorEmulator> emu;
  hcan::BusMap map;
  explicit OneBus(sim_hal::EmulatorConfig ec = {}) {
    map.models = hcan::DefaultMotorModels();
    map.buses.push_back(hcan::BusConfig{"x", 1000000, 0});
    map.motors.push_back(hcan::MotorConfig{0, 0, 1, 0, 1.0, 0.0});
    map.motors.push_back(hcan::MotorConfig{1, 0, 2, 1, -1.0, 0.5});
    map.imu = hcan::ImuConfig{true, 0, 0x050, 0x051};
    std::string err;
    EXPECT_TRUE(hcan::MakeSeqpacketPair(&host, &drv, &err)) << err;
    ec.map = map;
    hcan::CanTransport* t = drv.get();
    emu = std::make_unique<sim_hal::MotorEmulator>(ec, &t, 1);
  }
  void Send(std::uint32_t id, const std::uint8_t* d, std::uint8_t len) {
    ASSERT_EQ(host->Send(hcan::MakeFrame(id, d, len)), hcan::TransportStatus::kOk);
  }
  int Receive(can_frame* out, int max) {
    int n = 0;
    std::int64_t stamp;
    while (n < max && host->Receive(&out[n], &stamp) == hcan::TransportStatus::kOk) ++n;
    return n;
  }
};

TEST(MotorEmulator, AnswersEveryWellFormedFrameIncludingSpecialOnes) {
  OneBus bus;
  std::uint8_t d[8];
  std::uint8_t len;
  hcan::DefaultMitCodec().EncodeSpecial(hcan::SpecialFrame::kEnterMotorMode, d, &len);
  bus.Send(1, d, len);
  ASSERT_EQ(hcan::DefaultMitCodec().EncodeCommand(bus.map.models[1].range, hal::JointCommand{0.5, 0, 0, 0, 0}, d, &len),
            hcan::CodecStatus::kOk);
  bus.Send(2, d, len);
  const std::uint8_t short_frame[3] = {1, 2, 3};
  bus.Send(1, short_frame, 3);  // wrong length: ignored, not answered
  bus.Send(0x7AA, d, 8);        // nobody's id
  (void)bus.emu->Pump(1'000'000);
  can_frame f[8];
  ASSERT_EQ(bus.Receive(f, 8), 2);
  EXPECT_EQ(f[0].can_id, 0u);
  EXPECT_EQ(f[0].can_dlc, 6);
  EXPECT_EQ(f[0].data[0], 1);
  EXPECT_EQ(f[1].data[0], 2);
  EXPECT_TRUE(bus.emu->motor(0).motor_mode);
  EXPECT_FALSE(bus.emu->motor(1).motor_mode);
  EXPECT_EQ(bus.emu->motor(0).wrong_length, 1u);
  EXPECT_EQ(bus.emu->counters().unknown_id, 1u);
  // Motor 2 (direction −1, offset 0.5) at joint angle 0 reads 0.5 in its own frame.
  hcan::MotorReply r;
  ASSERT_EQ(hcan::DefaultMitCodec().DecodeReply(bus.map.models[1].range, f[1].data, 6, &r), hcan::CodecStatus::kOk);
  EXPECT_NEAR(r.q, 0.5, 4e-4);
}

TEST(MotorEmulator, SetZeroReZeroesTheEncoder) {
  sim_hal::EmulatorConfig ec;
  ec.joints[0].q0 = 1.25;
  OneBus bus(ec);
  std::uint8_t d[8];
  std::uint8_t len;
  hcan::DefaultMitCodec().EncodeSpecial(hcan::SpecialFrame::kSetZero, d, &len);
  bus.Send(1, d, len);
  (void)bus.emu->Pump(1'000'000);
  can_frame f[2];
  ASSERT_EQ(bus.Receive(f, 2), 1);
  hcan::MotorReply r;
  ASSERT_EQ(hcan::DefaultMitCodec().DecodeReply(bus.map.models[0].range, f[0].data, 6, &r), hcan::CodecStatus::kOk);
  EXPECT_NEAR(r.q, 0.0, 4e-4);
  EXPECT_EQ(bus.emu->motor(0).zeros, 1u);
}

TEST(MotorEmulator, ImuAnswersThreeFramesWithCountingSeq) {
  OneBus bus;
  for (int i = 0; i < 3; ++i) {
    const std::uint8_t c = static_cast<std::uint8_t>(i);
    bus.Send(0x050, &c, 1);
  }
  (void)bus.emu->Pump(1'000'000);
  can_frame f[16];
  ASSERT_EQ(bus.Receive(f, 16), 9);
  for (int req = 0; req < 3; ++req) {
    hcan::ImuAssembly a;
    for (int p = 0; p < 3; ++p) {
      const can_frame& x = f[3 * req + p];
      ASSERT_EQ(x.can_id, 0x051u + static_cast<std::uint32_t>(p));
      ASSERT_TRUE(hcan::DecodeImuPart(static_cast<hcan::ImuPart>(p), x.data, x.can_dlc, &a));
    }
    hal::ImuState s;
    ASSERT_EQ(hcan::FinishImu(a, &s), hcan::ImuDecodeStatus::kOk);
    EXPECT_EQ(s.seq, static_cast<std::uint32_t>(req));
    EXPECT_NEAR(s.accel[2], 9.81, 5e-3);
  }
}

TEST(MotorEmulator, DropFractionAndDelayOnSimulatedTime) {
  sim_hal::EmulatorConfig ec;
  ec.faults.drop_fraction = 0.3;
  ec.faults.seed = 11;
  OneBus bus(ec);
  std::uint8_t d[8];
  std::uint8_t len;
  ASSERT_EQ(hcan::DefaultMitCodec().EncodeCommand(bus.map.models[0].range, hal::JointCommand{}, d, &len),
            hcan::CodecStatus::kOk);
  int replies = 0;
  constexpr int kFrames = 2000;
  for (int i = 0; i < kFrames; ++i) {
    bus.Send(1, d, len);
    (void)bus.emu->Pump(1'000'000 + i * 1000);
    can_frame f[4];
    replies += bus.Receive(f, 4);
  }
  EXPECT_NEAR(static_cast<double>(kFrames - replies) / kFrames, 0.3, 0.04);
  bus.emu->faults().drop_fraction = 0.0;
  bus.emu->faults().delay_ns = 500'000;
  bus.Send(1, d, len);
  const std::int64_t t0 = 10'000'000;
  const std::int64_t next = bus.emu->Pump(t0);
  EXPECT_EQ(next, t0 + 500'000);
  can_frame f[2];
  EXPECT_EQ(bus.Receive(f, 2), 0);
  (void)bus.emu->Pump(t0 + 499'999);
  EXPECT_EQ(bus.Receive(f, 2), 0);
  (void)bus.emu->Pump(t0 + 500'000);
  EXPECT_EQ(bus.Receive(f, 2), 1);
}

TEST(MotorEmulator, BusOffSendsErrorFramesAndSilence) {
  OneBus bus;
  std::uint8_t d[8];
  std::uint8_t len;
  ASSERT_EQ(hcan::DefaultMitCodec().EncodeCommand(bus.map.models[0].range, hal::JointCommand{}, d, &len),
            hcan::CodecStatus::kOk);
  bus.emu->InjectBusOff(0, 1'000'000, 2'000'000);
  can_frame f[4];
  ASSERT_EQ(bus.Receive(f, 4), 1);
  EXPECT_EQ(f[0].can_id, CAN_ERR_FLAG | CAN_ERR_BUSOFF);
  bus.Send(1, d, len);
  EXPECT_EQ(bus.emu->Pump(1'500'000), 3'000'000);  // next event: the restart
  EXPECT_EQ(bus.Receive(f, 4), 0);                  // silent while off
  (void)bus.emu->Pump(3'000'000);
  ASSERT_EQ(bus.Receive(f, 4), 1);
  EXPECT_EQ(f[0].can_id, CAN_ERR_FLAG | CAN_ERR_RESTARTED);
  bus.Send(1, d, len);
  (void)bus.emu->Pump(3'100'000);
  EXPECT_EQ(bus.Receive(f, 4), 1);
}

TEST(MotorEmulator, MotorModelFollowsThePdLaw) {
  OneBus bus;
  std::uint8_t d[8];
  std::uint8_t len;
  hcan::DefaultMitCodec().EncodeSpecial(hcan::SpecialFrame::kEnterMotorMode, d, &len);
  bus.Send(1, d, len);
  (void)bus.emu->Pump(0);
  ASSERT_EQ(hcan::DefaultMitCodec().EncodeCommand(bus.map.models[0].range, hal::JointCommand{0.4, 0, 20, 1, 0}, d, &len),
            hcan::CodecStatus::kOk);
  // Commands every 2 ms for 2 s (the watchdog stays fed).
  can_frame f[4];
  for (int i = 1; i <= 1000; ++i) {
    bus.Send(1, d, len);
    (void)bus.emu->Pump(i * 2'000'000LL);
    (void)bus.Receive(f, 4);
  }
  EXPECT_NEAR(bus.emu->joint_q(0), 0.4, 2e-3);
  EXPECT_NEAR(bus.emu->joint_dq(0), 0.0, 1e-2);
  EXPECT_EQ(bus.emu->motor(0).watchdog_trips, 0u);
}

}  // namespace
}  // namespace aclm::testing
