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

// One map serving robot `robot` of a team (`aclm run --hal can` with one CAN config for several
// robots): every interface name <prefix><n> becomes <prefix><n + robot·B>, B = the map's bus
// count (can0..can6 → can7..can13 for robot 1). Robot 0 keeps its names. Throws ConfigError
// naming the interface when it has no trailing number.
void RenumberCanInterfacesForRobot(hal::can::BusMap* map, int robot);

// Throws ConfigError naming both robots and the interface when one interface appears in two
// robots' maps (their motor ids would collide on one bus).
void CheckDistinctCanInterfaces(const std::vector<hal::can::BusMap>& maps);

// Splits "a,b,c" (no empty items allowed; ConfigError otherwise).
std::vector<std::string> SplitInterfaceList(const std::string& list);

}  // namespace aclm::firmware
