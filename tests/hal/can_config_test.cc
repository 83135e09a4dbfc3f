// The CAN configuration files: the shipped map loads and equals the built-in default; bad
// files fail with file, line, key and range.
#include "aclm/firmware/config/can_config.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "aclm/firmware/config/toml_reader.h"

namespace aclm::firmware {
namespace {

std::string ShippedPath() {
  const char* src = std::getenv("ACLM_SOURCE_DIR");
  return std::string(src != nullptr ? src : ".") + "/firmware/config/can/b1-z1.toml";
}

std::string ReadFile(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string ErrorOf(const std::string& text) {
  try {
    (void)ParseCanConfig(text, "can/test.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(CanConfig, ShippedMapEqualsTheBuiltInDefault) {
  const hal::can::CanBackendConfig c = LoadCanConfig(ShippedPath());
  const hal::can::BusMap d = hal::can::DefaultB1Z1BusMap("can");
  ASSERT_EQ(c.map.buses.size(), d.buses.size());
  ASSERT_EQ(c.map.motors.size(), d.motors.size());
  ASSERT_EQ(c.map.models.size(), d.models.size());
  for (std::size_t i = 0; i < d.buses.size(); ++i) EXPECT_EQ(c.map.buses[i].interface, d.buses[i].interface);
  for (std::size_t i = 0; i < d.motors.size(); ++i) {
    EXPECT_EQ(c.map.motors[i].joint, d.motors[i].joint) << i;
    EXPECT_EQ(c.map.motors[i].bus, d.motors[i].bus) << i;
    EXPECT_EQ(c.map.motors[i].can_id, d.motors[i].can_id) << i;
    EXPECT_EQ(c.map.motors[i].model, d.motors[i].model) << i;
    EXPECT_EQ(c.map.motors[i].direction, d.motors[i].direction) << i;
  }
  for (std::size_t i = 0; i < d.models.size(); ++i) {
    EXPECT_EQ(c.map.models[i].name, d.models[i].name);
    EXPECT_EQ(c.map.models[i].range.t_max, d.models[i].range.t_max);
    EXPECT_EQ(c.map.models[i].range.v_min, d.models[i].range.v_min);
    EXPECT_EQ(c.map.models[i].range.kd_max, d.models[i].range.kd_max);
  }
  EXPECT_TRUE(c.map.imu.enabled);
  EXPECT_EQ(c.map.imu.bus, 6);
  EXPECT_EQ(c.map.imu.request_id, 0x050u);
  EXPECT_EQ(c.collect_margin_ns, 300'000);
  EXPECT_EQ(c.kp_ramp_ticks, 250);
  EXPECT_EQ(c.loss_window_ticks, 250);
}

TEST(CanConfig, OverloadedBusRefusedWithItsLoad) {
  std::string text = ReadFile(ShippedPath());
  // Move the gripper onto can0 (id 4): 4 motors = 50 % is allowed, so also move arm_6 there.
  const std::string grip = "joint = \"gripper\"\nbus = \"can6\"\ncan_id = 2";
  const std::string arm6 = "joint = \"arm_6\"\nbus = \"can6\"\ncan_id = 1";
  ASSERT_NE(text.find(grip), std::string::npos);
  text.replace(text.find(grip), grip.size(), "joint = \"gripper\"\nbus = \"can0\"\ncan_id = 4");
  text.replace(text.find(arm6), arm6.size(), "joint = \"arm_6\"\nbus = \"can0\"\ncan_id = 5");
  const std::string e = ErrorOf(text);
  EXPECT_NE(e.find("can/test.toml"), std::string::npos) << e;
  EXPECT_NE(e.find("buses[0] (can0)"), std::string::npos) << e;
  EXPECT_NE(e.find("62.5 %"), std::string::npos) << e;
}

TEST(CanConfig, BadFieldsNameFileLineKeyAndRange) {
  const std::string base = ReadFile(ShippedPath());
  std::string t = base;
  t.replace(t.find("can_id = 3\nmodel = \"b1_calf\""), 10, "can_id = 300");
  std::string e = ErrorOf(t);
  EXPECT_NE(e.find("can/test.toml:"), std::string::npos) << e;
  EXPECT_NE(e.find("motors[2].can_id"), std::string::npos) << e;
  EXPECT_NE(e.find("[1, 255]"), std::string::npos) << e;

  t = base;
  t.replace(t.find("joint = \"lf_calf\""), 17, "joint = \"lf_knee\"");
  e = ErrorOf(t);
  EXPECT_NE(e.find("motors[2].joint"), std::string::npos) << e;

  t = base;
  t.replace(t.find("bus = \"can1\""), 12, "bus = \"can9\"");
  e = ErrorOf(t);
  EXPECT_NE(e.find("'can9' is not one of the buses"), std::string::npos) << e;

  t = base;
  t.replace(t.find("torque = [-100.0, 100.0]"), 24, "torque = [100.0, -100.0]");
  e = ErrorOf(t);
  EXPECT_NE(e.find("models[0].torque"), std::string::npos) << e;

  t = base;
  t.replace(t.find("loss_fraction = 0.10"), 20, "loss_fraction = 1.5");
  e = ErrorOf(t);
  EXPECT_NE(e.find("backend.loss_fraction"), std::string::npos) << e;

  t = base + "\n[extra]\nx = 1\n";
  e = ErrorOf(t);
  EXPECT_NE(e.find("extra"), std::string::npos) << e;
}

// Issue 13: a CAN config without [imu] used to disable the IMU silently; it is refused, and
// running without the IMU takes an explicit `enabled = false`.
TEST(CanConfig, MissingImuTableIsRefusedAndDisablingItIsExplicit) {
  const std::string base = ReadFile(ShippedPath());
  const std::size_t at = base.find("[imu]");
  ASSERT_NE(at, std::string::npos);
  std::size_t end = base.find("\n[", at + 1);
  if (end == std::string::npos) end = base.size();
  std::string without = base;
  without.erase(at, end - at);
  const std::string e = ErrorOf(without);
  EXPECT_NE(e.find("can/test.toml"), std::string::npos) << e;
  EXPECT_NE(e.find("missing [imu] table"), std::string::npos) << e;
  std::string disabled = without + "\n[imu]\nenabled = false\n";
  EXPECT_EQ(ErrorOf(disabled), "");
  EXPECT_FALSE(ParseCanConfig(disabled, "can/test.toml").map.imu.enabled);
}

TEST(CanConfig, InterfaceOverride) {
  hal::can::CanBackendConfig c = LoadCanConfig(ShippedPath());
  OverrideCanInterfaces(&c.map, SplitInterfaceList("vcan0,vcan1,vcan2,vcan3,vcan4,vcan5,vcan6"));
  EXPECT_EQ(c.map.buses[6].interface, "vcan6");
  EXPECT_THROW(OverrideCanInterfaces(&c.map, SplitInterfaceList("vcan0,vcan1")), ConfigError);
  EXPECT_THROW((void)SplitInterfaceList("vcan0,,vcan1"), ConfigError);
}

// One map for a team: robot i's buses move up by i × (bus count); robot 0 keeps its names.
TEST(CanConfig, RenumberedInterfacesForTeamRobots) {
  hal::can::BusMap m = LoadCanConfig(ShippedPath()).map;
  ASSERT_EQ(m.buses.size(), 7u);
  hal::can::BusMap r0 = m;
  RenumberCanInterfacesForRobot(&r0, 0);
  EXPECT_EQ(r0.buses[0].interface, "can0");
  hal::can::BusMap r1 = m;
  RenumberCanInterfacesForRobot(&r1, 1);
  EXPECT_EQ(r1.buses[0].interface, "can7");
  EXPECT_EQ(r1.buses[6].interface, "can13");
  hal::can::BusMap r2 = m;
  RenumberCanInterfacesForRobot(&r2, 2);
  EXPECT_EQ(r2.buses[3].interface, "can17");
  EXPECT_NO_THROW(CheckDistinctCanInterfaces({r0, r1, r2}));

  // A name without a bus number cannot be shifted: the error names it.
  hal::can::BusMap bad = m;
  bad.buses[2].interface = "leftleg";
  try {
    RenumberCanInterfacesForRobot(&bad, 1);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("'leftleg'"), std::string::npos) << e.what();
  }
}

TEST(CanConfig, OneInterfaceForTwoRobotsIsRefused) {
  const hal::can::BusMap m = LoadCanConfig(ShippedPath()).map;
  hal::can::BusMap r1 = m;
  RenumberCanInterfacesForRobot(&r1, 1);
  r1.buses[4].interface = "can2";  // robot 0's third bus
  try {
    CheckDistinctCanInterfaces({m, r1});
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("'can2'"), std::string::npos) << w;
    EXPECT_NE(w.find("robot 0 and robot 1"), std::string::npos) << w;
  }
}

}  // namespace
}  // namespace aclm::firmware
