#pragma once
// The bus map of one robot: which joint's motor sits on which CAN interface with which id,
// each motor's model (encoding ranges), the IMU's place, and the load check run at load time
// (docs/can.md "Bus map and load"). Start-up code: these structs own std::strings and
// vectors; the backend copies what it needs into fixed arrays when it is constructed.

#include <cstdint>
#include <string>
#include <vector>

#include "aclm/hal/can/mit_codec.h"

namespace aclm::hal::can {

inline constexpr int kMaxBuses = 8;
inline constexpr int kMaxMotors = 32;
inline constexpr std::uint32_t kMaxStandardId = 0x7FF;

struct MotorModel {
  std::string name;  // "b1_hip", "z1_joint", ...
  MotorRange range;
};

struct BusConfig {
  std::string interface;           // "can0", "vcan3"
  std::uint32_t bitrate = 1000000; // bit/s (nominal; classic CAN)
  std::uint32_t reply_id = 0x000;  // CAN id the drivers answer with (MIT: the master id)
};

struct MotorConfig {
  int joint = 0;                // 0 .. kJoints−1 (hal/types.h order)
  int bus = 0;                  // index into BusMap::buses
  std::uint32_t can_id = 1;     // 1 .. 255 (the reply carries it in byte 0)
  int model = 0;                // index into BusMap::models
  double direction = 1.0;       // +1 or −1: motor angle = direction · joint angle + offset
  double offset = 0.0;          // rad
};

struct ImuConfig {
  bool enabled = true;
  int bus = 0;
  std::uint32_t request_id = 0x050;
  std::uint32_t reply_base_id = 0x051;  // three consecutive ids
};

struct BusMap {
  std::vector<MotorModel> models;
  std::vector<BusConfig> buses;
  std::vector<MotorConfig> motors;
  ImuConfig imu;
  double control_rate_hz = 500.0;
  double max_bus_load = 0.5;            // refuse a map above this fraction
  double dual_tolerance_rad = 0.02;     // a joint's two motors must agree within this
};

// Worst-case length in bits of one classic CAN frame with an 11-bit id and `dlc` data bytes,
// including the worst-case stuff bits and the 3-bit inter-frame space:
//   stuffable = 34 + 8·dlc (SOF … CRC), stuff = ⌊(stuffable − 1) / 4⌋, fixed tail 13
//   → 135 bits for 8 bytes, 115 for 6, 65 for 1.
int WorstCaseFrameBits(int dlc) noexcept;

struct BusLoad {
  int frames_per_tick = 0;       // commands + replies (+ IMU request and its 3 replies)
  int bits_per_tick = 0;         // worst case
  double wire_time_ns = 0.0;     // bits_per_tick / bitrate
  double load = 0.0;             // wire time / control period
};

BusLoad ComputeBusLoad(const BusMap& map, int bus) noexcept;

// Checks every field and every bus's load; on failure returns false with *error naming the
// field and the allowed range ("motors[4].can_id = 300: allowed 1..255").
bool ValidateBusMap(const BusMap& map, std::string* error);

// The layout this project assumes for one B1 + Z1 (docs/can.md): seven 1 Mbit/s buses —
// one per leg (hip, thigh, calf = ids 1, 2, 3), arm joints 1, 2a, 2b on bus 4, joints 3, 4, 5
// on bus 5, joint 6, the gripper and the IMU on bus 6. Interfaces are prefix + index.
BusMap DefaultB1Z1BusMap(const std::string& interface_prefix = "can");

// The default motor models (FACTS.md: B1 and Z1 torque and speed limits, with margin).
std::vector<MotorModel> DefaultMotorModels();

}  // namespace aclm::hal::can
