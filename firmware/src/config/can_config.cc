#include "aclm/firmware/config/can_config.h"

#include <string>

#include "aclm/firmware/config/toml_reader.h"

namespace aclm::firmware {

namespace hcan = ::aclm::hal::can;

namespace {

std::pair<double, double> Range(TomlTable& t, std::string_view key, double lo, double hi) {
  const std::vector<double> v = t.Numbers(key, 2, 2, lo, hi);
  if (!(v[0] < v[1])) t.Fail(key, "expected [min, max] with min < max");
  return {v[0], v[1]};
}

int JointIndex(TomlTable& t, std::string_view key) {
  std::initializer_list<std::string_view> names = {
      "lf_hip", "lf_thigh", "lf_calf", "rf_hip", "rf_thigh", "rf_calf", "lh_hip",
      "lh_thigh", "lh_calf", "rh_hip", "rh_thigh", "rh_calf", "arm_1", "arm_2",
      "arm_3", "arm_4", "arm_5", "arm_6", "gripper"};
  const std::string s = t.String(key, names);
  for (int j = 0; j < hal::kJoints; ++j) {
    if (s == hal::kJointNames[static_cast<std::size_t>(j)]) return j;
  }
  t.Fail(key, "unknown joint '" + s + "'");
}

hcan::CanBackendConfig ParseRoot(TomlTable root) {
  hcan::CanBackendConfig c;
  hcan::BusMap& map = c.map;
  map.control_rate_hz = root.Number("control_rate_hz", 1.0, 10000.0, 500.0);
  map.max_bus_load = root.Number("max_bus_load", 0.01, 1.0, 0.5);
  map.dual_tolerance_rad = root.Number("dual_tolerance_rad", 1e-4, 1.0, 0.02);

  for (TomlTable& m : root.Tables("models", 1, 32)) {
    hcan::MotorModel model;
    model.name = m.String("name");
    for (const hcan::MotorModel& other : map.models) {
      if (other.name == model.name) m.Fail("name", "model '" + model.name + "' defined twice");
    }
    hcan::MotorRange& r = model.range;
    std::tie(r.p_min, r.p_max) = Range(m, "position", -100.0, 100.0);
    std::tie(r.v_min, r.v_max) = Range(m, "velocity", -1000.0, 1000.0);
    std::tie(r.kp_min, r.kp_max) = Range(m, "kp", 0.0, 10000.0);
    std::tie(r.kd_min, r.kd_max) = Range(m, "kd", 0.0, 1000.0);
    std::tie(r.t_min, r.t_max) = Range(m, "torque", -1000.0, 1000.0);
    m.Finish();
    map.models.push_back(model);
  }

  std::vector<TomlTable> buses = root.Tables("buses", 1, hcan::kMaxBuses);
  for (TomlTable& b : buses) {
    hcan::BusConfig bc;
    bc.interface = b.String("interface");
    if (bc.interface.empty() || bc.interface.size() > 15) b.Fail("interface", "expected 1..15 characters");
    for (const hcan::BusConfig& other : map.buses) {
      if (other.interface == bc.interface) b.Fail("interface", "'" + bc.interface + "' used by two buses");
    }
    bc.bitrate = static_cast<std::uint32_t>(b.Integer("bitrate", 10000, 1000000, 1000000));
    bc.reply_id = static_cast<std::uint32_t>(b.Integer("reply_id", 0, 0x7FF, 0));
    b.Finish();
    map.buses.push_back(bc);
  }
  auto bus_index = [&map](TomlTable& t, std::string_view key) {
    const std::string name = t.String(key);
    for (std::size_t i = 0; i < map.buses.size(); ++i) {
      if (map.buses[i].interface == name) return static_cast<int>(i);
    }
    std::string known;
    for (const hcan::BusConfig& b : map.buses) known += (known.empty() ? "" : ", ") + b.interface;
    t.Fail(key, "'" + name + "' is not one of the buses (" + known + ")");
  };

  for (TomlTable& m : root.Tables("motors", 1, hcan::kMaxMotors)) {
    hcan::MotorConfig mc;
    mc.joint = JointIndex(m, "joint");
    mc.bus = bus_index(m, "bus");
    mc.can_id = static_cast<std::uint32_t>(m.Integer("can_id", 1, 255));
    const std::string model = m.String("model");
    mc.model = -1;
    for (std::size_t i = 0; i < map.models.size(); ++i) {
      if (map.models[i].name == model) mc.model = static_cast<int>(i);
    }
    if (mc.model < 0) m.Fail("model", "unknown motor model '" + model + "'");
    mc.direction = static_cast<double>(m.Integer("direction", -1, 1, 1));
    if (mc.direction == 0.0) m.Fail("direction", "expected 1 or -1");
    mc.offset = m.Number("offset", -12.5, 12.5, 0.0);
    m.Finish();
    map.motors.push_back(mc);
  }

  // The IMU is required: a config without [imu] used to disable it silently. A robot run
  // without its IMU says so: [imu] enabled = false.
  if (!root.Has("imu")) {
    root.Fail("imu", "missing [imu] table: give the IMU's bus and ids, or [imu] enabled = false to run without it");
  }
  {
    TomlTable imu = root.Table("imu");
    map.imu.enabled = imu.Bool("enabled", true);
    if (map.imu.enabled || imu.Has("bus")) map.imu.bus = bus_index(imu, "bus");
    map.imu.request_id = static_cast<std::uint32_t>(imu.Integer("request_id", 0, 0x7FF, 0x050));
    map.imu.reply_base_id = static_cast<std::uint32_t>(imu.Integer("reply_base_id", 0, 0x7FD, 0x051));
    imu.Finish();
  }

  if (root.Has("backend")) {
    TomlTable be = root.Table("backend");
    c.collect_margin_ns = be.Integer("collect_margin_us", 0, 1000000, 300) * 1000;
    c.handshake_timeout_ns = be.Integer("handshake_timeout_ms", 1, 60000, 1000) * 1'000'000;
    c.kp_ramp_ticks = static_cast<int>(be.Integer("kp_ramp_ticks", 0, 100000, 250));
    c.damping_kd = be.Number("damping_kd", 0.0, 100.0, 1.0);
    c.stale_ticks = static_cast<int>(be.Integer("stale_ticks", 1, 1000, 2));
    c.damping_missing_ticks = static_cast<int>(be.Integer("damping_missing_ticks", 1, 100000, 10));
    c.loss_window_ticks = static_cast<int>(be.Integer("loss_window_ticks", 1, hcan::kMaxLossWindow, 250));
    c.loss_fraction = be.Number("loss_fraction", 1e-4, 0.9999, 0.10);
    c.dual_mismatch_ticks = static_cast<int>(be.Integer("dual_mismatch_ticks", 1, 100000, 3));
    c.exit_on_signal = be.Bool("exit_on_signal", true);
    c.driver_watchdog_ns = be.Integer("driver_watchdog_ms", 1, 10000, 20) * 1'000'000;
    be.Finish();
  }
  root.Finish();

  std::string why;
  if (!hcan::ValidateBackendConfig(c, &why)) root.Fail("backend", why);
  if (!hcan::ValidateBusMap(map, &why)) root.Fail(why.rfind("buses[", 0) == 0 ? "buses" : "motors", why);
  return c;
}

}  // namespace

hcan::CanBackendConfig LoadCanConfig(const std::string& path) {
  const TomlDocument doc = TomlDocument::Load(path);
  return ParseRoot(doc.Root());
}

hcan::CanBackendConfig ParseCanConfig(std::string_view text, const std::string& display_name) {
  const TomlDocument doc = TomlDocument::Parse(text, display_name);
  return ParseRoot(doc.Root());
}

void OverrideCanInterfaces(hcan::BusMap* map, const std::vector<std::string>& interfaces) {
  if (interfaces.size() != map->buses.size()) {
    throw ConfigError("--bus: " + std::to_string(interfaces.size()) + " interfaces given, the bus map has " +
                      std::to_string(map->buses.size()) + " buses");
  }
  for (std::size_t i = 0; i < interfaces.size(); ++i) map->buses[i].interface = interfaces[i];
  std::string why;
  if (!hcan::ValidateBusMap(*map, &why)) throw ConfigError("--bus: " + why);
}

std::vector<std::string> SplitInterfaceList(const std::string& list) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = list.find(',', start);
    const std::string item = list.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (item.empty()) throw ConfigError("--bus '" + list + "': empty interface name");
    out.push_back(item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

void RenumberCanInterfacesForRobot(hcan::BusMap* map, int robot) {
  if (robot <= 0) return;
  const int buses = static_cast<int>(map->buses.size());
  for (hcan::BusConfig& b : map->buses) {
    const std::string& name = b.interface;
    std::size_t digits = name.size();
    while (digits > 0 && name[digits - 1] >= '0' && name[digits - 1] <= '9') --digits;
    if (digits == name.size() || name.size() - digits > 6) {
      throw ConfigError("CAN interface '" + name + "' has no bus number to shift for robot " + std::to_string(robot) +
                        " (one CAN config for several robots needs names such as can0); give one CAN config per "
                        "robot (--can-config a,b,...) or --can-interfaces for every robot's buses");
    }
    const int n = std::stoi(name.substr(digits));
    b.interface = name.substr(0, digits) + std::to_string(n + robot * buses);
  }
  std::string why;
  if (!hcan::ValidateBusMap(*map, &why)) throw ConfigError("robot " + std::to_string(robot) + ": " + why);
}

void CheckDistinctCanInterfaces(const std::vector<hcan::BusMap>& maps) {
  for (std::size_t a = 0; a < maps.size(); ++a) {
    for (std::size_t b = a + 1; b < maps.size(); ++b) {
      for (const hcan::BusConfig& x : maps[a].buses) {
        for (const hcan::BusConfig& y : maps[b].buses) {
          if (x.interface == y.interface) {
            throw ConfigError("CAN interface '" + x.interface + "' serves robot " + std::to_string(a) + " and robot " +
                              std::to_string(b) + ": every robot needs its own buses");
          }
        }
      }
    }
  }
}

}  // namespace aclm::firmware
