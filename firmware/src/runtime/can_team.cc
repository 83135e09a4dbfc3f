// The CAN team set-up of the runtime (runtime/can_team.h, docs/runtime.md).
#include "aclm/firmware/runtime/can_team.h"

#include <algorithm>
#include <exception>
#include <utility>

#include "aclm/firmware/config/can_config.h"
#include "aclm/firmware/config/config.h"

namespace aclm::firmware {

bool LoadTeamCanConfigs(const CanTeamConfig& o, int robots, std::vector<hal::can::CanBackendConfig>* out,
                        std::string* error) {
  out->clear();
  try {
    const std::vector<std::string> names = SplitInterfaceList(o.can_config);
    if (names.size() != 1 && static_cast<int>(names.size()) != robots) {
      *error = "--can-config '" + o.can_config + "': " + std::to_string(names.size()) +
               " CAN configs for " + std::to_string(robots) + " robots (give one, or one per robot)";
      return false;
    }
    const ConfigSearchPath search = ConfigSearchPath::ForThisProcess(o.config_dirs);
    for (int i = 0; i < robots; ++i) {
      std::string path = names.size() == 1 ? names[0] : names[static_cast<std::size_t>(i)];
      if (path.find('/') == std::string::npos && path.find(".toml") == std::string::npos) {
        path = search.Find("can", path);
      }
      out->push_back(LoadCanConfig(path));
      if (names.size() == 1 && o.can_interfaces.empty()) RenumberCanInterfacesForRobot(&out->back().map, i);
    }
    if (!o.can_interfaces.empty()) {
      const std::vector<std::string> all = SplitInterfaceList(o.can_interfaces);
      std::size_t need = 0;
      for (const hal::can::CanBackendConfig& c : *out) need += c.map.buses.size();
      if (all.size() != need) {
        *error = "--can-interfaces: " + std::to_string(all.size()) + " interfaces given, the " +
                 std::to_string(robots) + " robot(s) have " + std::to_string(need) + " buses in all";
        return false;
      }
      std::size_t k = 0;
      for (hal::can::CanBackendConfig& c : *out) {
        const std::vector<std::string> mine(all.begin() + static_cast<std::ptrdiff_t>(k),
                                            all.begin() + static_cast<std::ptrdiff_t>(k + c.map.buses.size()));
        k += c.map.buses.size();
        OverrideCanInterfaces(&c.map, mine);
      }
    }
    std::vector<hal::can::BusMap> maps;
    for (const hal::can::CanBackendConfig& c : *out) maps.push_back(c.map);
    CheckDistinctCanInterfaces(maps);
  } catch (const std::exception& e) {
    *error = std::string("--can-config: ") + e.what();
    return false;
  }
  return true;
}

CanRobotSummary SummarizeCan(const hal::can::CanRobotHal& h, const hal::can::LockstepCanClock* clock) {
  CanRobotSummary s;
  const hal::can::CanCounters& c = h.counters();
  s.valid = true;
  s.motors = h.motor_count();
  s.buses = h.bus_count();
  s.ticks = c.ticks;
  for (int b = 0; b < h.bus_count(); ++b) {
    const hal::can::CanBusCounters& bc = c.bus[static_cast<std::size_t>(b)];
    s.tx_frames += bc.tx_frames;
    s.tx_failures += bc.tx_enobufs + bc.tx_errors;
    s.rx_frames += bc.rx_frames;
    s.late += bc.rx_late;
    s.duplicate += bc.rx_duplicate;
    s.wrong_length += bc.rx_wrong_length;
    s.unknown_id += bc.rx_unknown_id;
    s.bad_frame += bc.rx_bad_frame;
    s.deadline_misses += bc.deadline_misses;
    s.error_frames += bc.error_frames;
    s.bus_off += bc.bus_off_events;
  }
  for (int m = 0; m < h.motor_count(); ++m) {
    s.replies += c.motor[static_cast<std::size_t>(m)].replies;
    s.missing += c.motor[static_cast<std::size_t>(m)].missing;
  }
  s.damping_entries = c.damping_entries;
  s.handshakes = c.handshakes;
  s.handshake_timeouts = c.handshake_timeouts;
  s.invalid_commands = c.invalid_commands;
  s.imu_samples = c.imu_samples;
  s.imu_missing = c.imu_missing;
  s.grace_expiries = clock != nullptr ? clock->grace_expiries() : 0;
  s.fault_motor = c.fault_motor;
  s.fault_reason = c.fault_reason != nullptr ? c.fault_reason : "";
  std::replace(s.fault_reason.begin(), s.fault_reason.end(), ' ', '_');  // one key=value token
  return s;
}

CanTeam::CanTeam(std::vector<hal::can::CanBackendConfig> configs) : configs_(std::move(configs)) {
  for (hal::can::CanBackendConfig& c : configs_) c.exit_on_signal = false;
  clocks_.resize(configs_.size());
  hals_.resize(configs_.size());
}

CanTeam::~CanTeam() { ReleaseSafeStop(); }

bool CanTeam::Open(bool lockstep, const CanLockstepSettings& settings, std::string* error, int only) {
  for (std::size_t i = 0; i < configs_.size(); ++i) {
    if (only >= 0 && static_cast<int>(i) != only) continue;
    hal::can::CanClock* clock = &wall_clock_;
    if (lockstep) {
      clocks_[i] = std::make_unique<hal::can::LockstepCanClock>(settings.start_ns, settings.grace_ns,
                                                                settings.absent_ns);
      clock = clocks_[i].get();
    }
    std::string e;
    hals_[i] = hal::can::CanRobotHal::OpenSocketCan(configs_[i], clock, &e);
    if (!hals_[i]) {
      *error = "robot " + std::to_string(i) + ": " + e;
      return false;
    }
  }
  return true;
}

void CanTeam::InstallSafeStop() noexcept {
  std::array<hal::can::CanRobotHal*, hal::kMaxRobots> hals{};
  const std::size_t n = std::min(hals_.size(), hals.size());
  for (std::size_t i = 0; i < n; ++i) hals[i] = hals_[i].get();
  hal::can::InstallCanSafeStop(hals.data(), static_cast<int>(n));
  safe_stop_installed_ = true;
}

void CanTeam::ReleaseSafeStop() noexcept {
  if (!safe_stop_installed_) return;
  hal::can::InstallCanSafeStop(nullptr, 0);
  safe_stop_installed_ = false;
}

void CanTeam::AdvanceTo(std::int64_t t_ns) noexcept {
  for (auto& c : clocks_) {
    if (c) c->AdvanceTo(t_ns);
  }
}

CanRobotSummary CanTeam::Summary(int i) const {
  const auto k = static_cast<std::size_t>(i);
  if (!hals_[k]) return CanRobotSummary{};
  return SummarizeCan(*hals_[k], clocks_[k].get());
}

}  // namespace aclm::firmware
