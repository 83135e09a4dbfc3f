// Bus map validation and the worst-case bus-load check.
#include "aclm/hal/can/bus_map.h"

#include <gtest/gtest.h>

namespace aclm::hal::can {
namespace {

TEST(BusLoad, WorstCaseFrameBitsHandComputed) {
  // 34 + 8n stuffable bits, ⌊(34 + 8n − 1)/4⌋ stuff bits, 13 fixed (CRC delimiter, ACK, EOF, IFS).
  EXPECT_EQ(WorstCaseFrameBits(8), 98 + 24 + 13);  // 135
  EXPECT_EQ(WorstCaseFrameBits(6), 82 + 20 + 13);  // 115
  EXPECT_EQ(WorstCaseFrameBits(1), 42 + 10 + 13);  // 65
  EXPECT_EQ(WorstCaseFrameBits(0), 34 + 8 + 13);   // 55
}

TEST(BusLoad, DefaultB1Z1MapLoads) {
  const BusMap map = DefaultB1Z1BusMap("vcan");
  std::string err;
  ASSERT_TRUE(ValidateBusMap(map, &err)) << err;
  ASSERT_EQ(map.buses.size(), 7u);
  ASSERT_EQ(map.motors.size(), 20u);  // 12 leg + 7 arm (joint 2 twice) + gripper
  // A leg bus: 3 × (135 + 115) = 750 bits per 2 ms tick at 1 Mbit/s = 37.5 %.
  const BusLoad leg = ComputeBusLoad(map, 0);
  EXPECT_EQ(leg.frames_per_tick, 6);
  EXPECT_EQ(leg.bits_per_tick, 750);
  EXPECT_NEAR(leg.wire_time_ns, 750000.0, 1e-6);  // 750 bits at 1 bit/µs
  EXPECT_NEAR(leg.load, 0.375, 1e-12);
  // Bus 6: two motors (500) + IMU request (65) + three 8-byte replies (405) = 970 → 48.5 %.
  const BusLoad last = ComputeBusLoad(map, 6);
  EXPECT_EQ(last.frames_per_tick, 8);
  EXPECT_EQ(last.bits_per_tick, 970);
  EXPECT_NEAR(last.load, 0.485, 1e-12);
}

BusMap OneBus(int motors) {
  BusMap map;
  map.models = DefaultMotorModels();
  map.buses.push_back(BusConfig{"vcan0", 1000000, 0});
  for (int i = 0; i < motors; ++i) map.motors.push_back(MotorConfig{i, 0, static_cast<std::uint32_t>(i + 1), 0, 1.0, 0.0});
  map.imu.enabled = false;
  return map;
}

TEST(BusLoad, FourMotorsAtExactlyHalfAcceptedFiveRefused) {
  std::string err;
  EXPECT_TRUE(ValidateBusMap(OneBus(4), &err)) << err;  // 1000 bits / 2000 = 50.0 %: not above
  EXPECT_NEAR(ComputeBusLoad(OneBus(4), 0).load, 0.5, 1e-12);
  EXPECT_FALSE(ValidateBusMap(OneBus(5), &err));         // 62.5 %
  EXPECT_NE(err.find("buses[0]"), std::string::npos) << err;
  EXPECT_NE(err.find("62.5"), std::string::npos) << err;
  EXPECT_NE(err.find("max_bus_load"), std::string::npos) << err;
}

TEST(BusLoad, LowerControlRateOrFasterBitrateAdmitsMore) {
  BusMap map = OneBus(5);
  map.control_rate_hz = 250.0;  // 1250 bits per 4000 → 31 %
  std::string err;
  EXPECT_TRUE(ValidateBusMap(map, &err)) << err;
  map = OneBus(5);
  map.buses[0].bitrate = 500000;
  EXPECT_FALSE(ValidateBusMap(map, &err));
}

TEST(BusMapValidation, FieldErrorsNameTheField) {
  std::string err;
  BusMap m = OneBus(3);
  m.motors[1].can_id = 300;
  EXPECT_FALSE(ValidateBusMap(m, &err));
  EXPECT_NE(err.find("motors[1].can_id"), std::string::npos) << err;
  m = OneBus(3);
  m.motors[2].can_id = 1;  // duplicate on bus 0
  EXPECT_FALSE(ValidateBusMap(m, &err));
  EXPECT_NE(err.find("already used"), std::string::npos) << err;
  m = OneBus(3);
  m.motors[0].joint = 19;
  EXPECT_FALSE(ValidateBusMap(m, &err));
  EXPECT_NE(err.find("motors[0].joint"), std::string::npos) << err;
  m = OneBus(3);
  m.motors[0].bus = 1;
  EXPECT_FALSE(ValidateBusMap(m, &err));
  m = OneBus(3);
  m.motors[0].direction = 0.5;
  EXPECT_FALSE(ValidateBusMap(m, &err));
  EXPECT_NE(err.find("direction"), std::string::npos) << err;
  m = OneBus(3);
  for (MotorConfig& mc : m.motors) mc.joint = 4;  // three motors on one joint
  EXPECT_FALSE(ValidateBusMap(m, &err));
  EXPECT_NE(err.find("at most two"), std::string::npos) << err;
  m = OneBus(3);
  m.models[0].range.kp_min = -1.0;
  EXPECT_FALSE(ValidateBusMap(m, &err));
  EXPECT_NE(err.find("models.b1_hip"), std::string::npos) << err;
  m = OneBus(3);
  m.buses[0].bitrate = 2000000;
  EXPECT_FALSE(ValidateBusMap(m, &err));
  EXPECT_NE(err.find("buses[0].bitrate"), std::string::npos) << err;
  m = OneBus(2);
  m.imu = ImuConfig{true, 0, 0x002, 0x051};  // request id = motor 2's id
  EXPECT_FALSE(ValidateBusMap(m, &err));
  EXPECT_NE(err.find("IMU"), std::string::npos) << err;
  m = OneBus(2);
  m.motors[0].can_id = 0;  // reply id of the bus / invalid
  EXPECT_FALSE(ValidateBusMap(m, &err));
}

}  // namespace
}  // namespace aclm::hal::can
