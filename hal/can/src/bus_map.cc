#include "aclm/hal/can/bus_map.h"

#include <cmath>
#include <cstdarg>
#include <cstdio>

#include "aclm/hal/can/imu_frame.h"

namespace aclm::hal::can {

namespace {

__attribute__((format(printf, 1, 2))) std::string Fmt(const char* fmt, ...) {
  char buf[320];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(buf, sizeof(buf), fmt, ap);
  va_end(ap);
  return buf;
}

}  // namespace

int WorstCaseFrameBits(int dlc) noexcept {
  const int stuffable = 34 + 8 * dlc;
  const int stuff = (stuffable - 1) / 4;
  return stuffable + stuff + 13;
}

BusLoad ComputeBusLoad(const BusMap& map, int bus) noexcept {
  BusLoad l;
  if (bus < 0 || bus >= static_cast<int>(map.buses.size())) return l;
  for (const MotorConfig& m : map.motors) {
    if (m.bus != bus) continue;
    l.frames_per_tick += 2;
    l.bits_per_tick += WorstCaseFrameBits(kCommandBytes) + WorstCaseFrameBits(kReplyBytes);
  }
  if (map.imu.enabled && map.imu.bus == bus) {
    l.frames_per_tick += 1 + kImuReplyFrames;
    l.bits_per_tick += WorstCaseFrameBits(kImuRequestBytes) + kImuReplyFrames * WorstCaseFrameBits(kImuReplyBytes);
  }
  const double bitrate = static_cast<double>(map.buses[static_cast<std::size_t>(bus)].bitrate);
  if (bitrate > 0.0) l.wire_time_ns = static_cast<double>(l.bits_per_tick) * 1e9 / bitrate;
  if (map.control_rate_hz > 0.0) l.load = l.wire_time_ns * 1e-9 * map.control_rate_hz;
  return l;
}

bool ValidateBusMap(const BusMap& map, std::string* error) {
  auto fail = [error](std::string msg) {
    if (error != nullptr) *error = std::move(msg);
    return false;
  };
  if (!(map.control_rate_hz > 0.0 && map.control_rate_hz <= 10000.0)) {
    return fail(Fmt("control_rate_hz = %g: allowed (0, 10000]", map.control_rate_hz));
  }
  if (!(map.max_bus_load > 0.0 && map.max_bus_load <= 1.0)) {
    return fail(Fmt("max_bus_load = %g: allowed (0, 1]", map.max_bus_load));
  }
  if (!(map.dual_tolerance_rad > 0.0 && std::isfinite(map.dual_tolerance_rad))) {
    return fail(Fmt("dual_tolerance_rad = %g: allowed > 0", map.dual_tolerance_rad));
  }
  if (map.models.empty()) return fail("models: at least one motor model is required");
  for (std::size_t i = 0; i < map.models.size(); ++i) {
    const MotorRange& r = map.models[i].range;
    if (!IsValidRange(r)) {
      return fail(Fmt("models.%s: every range needs finite min < max, kp_min and kd_min >= 0",
                      map.models[i].name.c_str()));
    }
  }
  if (map.buses.empty() || map.buses.size() > static_cast<std::size_t>(kMaxBuses)) {
    return fail(Fmt("buses: %zu given, allowed 1..%d", map.buses.size(), kMaxBuses));
  }
  for (std::size_t b = 0; b < map.buses.size(); ++b) {
    const BusConfig& bc = map.buses[b];
    if (bc.interface.empty() || bc.interface.size() > 15) {
      return fail(Fmt("buses[%zu].interface = \"%s\": allowed 1..15 characters", b, bc.interface.c_str()));
    }
    if (bc.bitrate < 10000 || bc.bitrate > 1000000) {
      return fail(Fmt("buses[%zu].bitrate = %u: allowed 10000..1000000 (classic CAN)", b, bc.bitrate));
    }
    if (bc.reply_id > kMaxStandardId) {
      return fail(Fmt("buses[%zu].reply_id = 0x%X: allowed 0x000..0x7FF", b, bc.reply_id));
    }
    for (std::size_t c = 0; c < b; ++c) {
      if (map.buses[c].interface == bc.interface) {
        return fail(Fmt("buses[%zu].interface = \"%s\": already used by buses[%zu]", b, bc.interface.c_str(), c));
      }
    }
  }
  if (map.motors.empty() || map.motors.size() > static_cast<std::size_t>(kMaxMotors)) {
    return fail(Fmt("motors: %zu given, allowed 1..%d", map.motors.size(), kMaxMotors));
  }
  for (std::size_t i = 0; i < map.motors.size(); ++i) {
    const MotorConfig& m = map.motors[i];
    if (m.joint < 0 || m.joint >= kJoints) {
      return fail(Fmt("motors[%zu].joint = %d: allowed 0..%d", i, m.joint, kJoints - 1));
    }
    if (m.bus < 0 || m.bus >= static_cast<int>(map.buses.size())) {
      return fail(Fmt("motors[%zu].bus = %d: allowed 0..%zu", i, m.bus, map.buses.size() - 1));
    }
    if (m.can_id < 1 || m.can_id > 0xFF) {
      return fail(Fmt("motors[%zu].can_id = %u: allowed 1..255", i, m.can_id));
    }
    if (m.can_id == map.buses[static_cast<std::size_t>(m.bus)].reply_id) {
      return fail(Fmt("motors[%zu].can_id = %u: equals the bus's reply_id", i, m.can_id));
    }
    if (m.model < 0 || m.model >= static_cast<int>(map.models.size())) {
      return fail(Fmt("motors[%zu].model = %d: allowed 0..%zu", i, m.model, map.models.size() - 1));
    }
    if (m.direction != 1.0 && m.direction != -1.0) {
      return fail(Fmt("motors[%zu].direction = %g: allowed 1 or -1", i, m.direction));
    }
    if (!std::isfinite(m.offset) || std::fabs(m.offset) > 12.5) {
      return fail(Fmt("motors[%zu].offset = %g: allowed -12.5..12.5 rad", i, m.offset));
    }
    int same_joint = 0;
    for (std::size_t j = 0; j < map.motors.size(); ++j) {
      if (map.motors[j].joint == m.joint) ++same_joint;
      if (j < i && map.motors[j].bus == m.bus && map.motors[j].can_id == m.can_id) {
        return fail(Fmt("motors[%zu].can_id = %u: already used on bus %d by motors[%zu]", i, m.can_id, m.bus, j));
      }
    }
    if (same_joint > 2) {
      return fail(Fmt("motors[%zu].joint = %d (%s): at most two motors may drive one joint", i, m.joint,
                      kJointNames[static_cast<std::size_t>(m.joint)]));
    }
    if (map.imu.enabled && m.bus == map.imu.bus &&
        (m.can_id == map.imu.request_id ||
         (m.can_id >= map.imu.reply_base_id && m.can_id < map.imu.reply_base_id + kImuReplyFrames))) {
      return fail(Fmt("motors[%zu].can_id = %u: collides with the IMU's ids", i, m.can_id));
    }
  }
  if (map.imu.enabled) {
    if (map.imu.bus < 0 || map.imu.bus >= static_cast<int>(map.buses.size())) {
      return fail(Fmt("imu.bus = %d: allowed 0..%zu", map.imu.bus, map.buses.size() - 1));
    }
    if (map.imu.request_id > kMaxStandardId || map.imu.reply_base_id + kImuReplyFrames - 1 > kMaxStandardId) {
      return fail("imu.request_id/reply_base_id: allowed 0x000..0x7FF (reply_base_id+2 too)");
    }
    const std::uint32_t reply = map.buses[static_cast<std::size_t>(map.imu.bus)].reply_id;
    if (map.imu.request_id == reply ||
        (reply >= map.imu.reply_base_id && reply < map.imu.reply_base_id + kImuReplyFrames) ||
        (map.imu.request_id >= map.imu.reply_base_id &&
         map.imu.request_id < map.imu.reply_base_id + kImuReplyFrames)) {
      return fail("imu.request_id/reply_base_id: collide with each other or with the bus's reply_id");
    }
  }
  for (std::size_t b = 0; b < map.buses.size(); ++b) {
    const BusLoad l = ComputeBusLoad(map, static_cast<int>(b));
    if (l.load > map.max_bus_load) {
      return fail(Fmt("buses[%zu] (%s): worst-case load %.1f %% (%d frames, %d bits per tick at %g Hz, "
                      "%u bit/s) exceeds max_bus_load %.1f %%",
                      b, map.buses[b].interface.c_str(), 100.0 * l.load, l.frames_per_tick,
                      l.bits_per_tick, map.control_rate_hz, map.buses[b].bitrate, 100.0 * map.max_bus_load));
    }
  }
  return true;
}

std::vector<MotorModel> DefaultMotorModels() {
  // Encoding ranges: position ±12.5 rad (MIT default); velocity and torque cover the joint's
  // rated speed and torque (FACTS.md) with margin; kp 0..500, kd 0..10 (B1) / 0..5 (Z1).
  std::vector<MotorModel> m;
  m.push_back({"b1_hip", MotorRange{-12.5, 12.5, -25.0, 25.0, 0.0, 500.0, 0.0, 10.0, -100.0, 100.0}});
  m.push_back({"b1_thigh", MotorRange{-12.5, 12.5, -30.0, 30.0, 0.0, 500.0, 0.0, 10.0, -100.0, 100.0}});
  m.push_back({"b1_calf", MotorRange{-12.5, 12.5, -20.0, 20.0, 0.0, 500.0, 0.0, 10.0, -150.0, 150.0}});
  m.push_back({"z1_joint", MotorRange{-12.5, 12.5, -10.0, 10.0, 0.0, 500.0, 0.0, 5.0, -33.0, 33.0}});
  m.push_back({"z1_gripper", MotorRange{-12.5, 12.5, -10.0, 10.0, 0.0, 500.0, 0.0, 5.0, -33.0, 33.0}});
  return m;
}

BusMap DefaultB1Z1BusMap(const std::string& prefix) {
  BusMap map;
  map.models = DefaultMotorModels();
  for (int b = 0; b < 7; ++b) map.buses.push_back(BusConfig{prefix + std::to_string(b), 1000000, 0x000});
  for (int foot = 0; foot < kFeet; ++foot) {
    for (int j = 0; j < 3; ++j) {
      map.motors.push_back(MotorConfig{LegJoint(foot, j), foot, static_cast<std::uint32_t>(j + 1), j, 1.0, 0.0});
    }
  }
  constexpr int kZ1 = 3, kGrip = 4;
  map.motors.push_back(MotorConfig{ArmJoint(0), 4, 1, kZ1, 1.0, 0.0});
  map.motors.push_back(MotorConfig{ArmJoint(1), 4, 2, kZ1, 1.0, 0.0});
  map.motors.push_back(MotorConfig{ArmJoint(1), 4, 3, kZ1, -1.0, 0.0});  // mirrored second motor
  map.motors.push_back(MotorConfig{ArmJoint(2), 5, 1, kZ1, 1.0, 0.0});
  map.motors.push_back(MotorConfig{ArmJoint(3), 5, 2, kZ1, 1.0, 0.0});
  map.motors.push_back(MotorConfig{ArmJoint(4), 5, 3, kZ1, 1.0, 0.0});
  map.motors.push_back(MotorConfig{ArmJoint(5), 6, 1, kZ1, 1.0, 0.0});
  map.motors.push_back(MotorConfig{kGripperJoint, 6, 2, kGrip, 1.0, 0.0});
  map.imu = ImuConfig{true, 6, 0x050, 0x051};
  return map;
}

}  // namespace aclm::hal::can
