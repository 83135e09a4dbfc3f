#pragma once
// CAN configuration files (firmware/config/can/*.toml, docs/can.md "Configuration"): motor
// models, bus map, IMU placement and the backend's fault-ladder settings, read into the plain
// structs of hal/can. Every error names the file, line, key and allowed range (toml_reader.h);
// the bus-load check runs at load and refuses a map above max_bus_load. Start-up code.

#include <string>
#include <string_view>
#include <vector>

#include "aclm/hal/can/can_backend.h"

namespace aclm::firmware {

// Throws ConfigError.
hal::can::CanBackendConfig LoadCanConfig(const std::string& path);
hal::can::CanBackendConfig ParseCanConfig(std::string_view text, const std::string& display_name);

// Replaces the buses' interface names in order (e.g. from `--bus vcan0,vcan1,…`). Throws
// ConfigError when the count differs from the map's.
void OverrideCanInterfaces(hal::can::BusMap* map, const std::vector<std::string>& interfaces);

// Splits "a,b,c" (no empty items allowed; ConfigError otherwise).
std::vector<std::string> SplitInterfaceList(const std::string& list);

}  // namespace aclm::firmware
