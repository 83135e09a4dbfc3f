#pragma once
// Data types of the hardware abstraction layer, shared by every backend (MuJoCo, SocketCAN)
// and by the whole-body controller. Plain fixed-size structs: no allocation, trivially
// copyable, so they pass through triple buffers and SPSC rings unchanged.

#include <array>
#include <cmath>
#include <cstdint>

#include "aclm/base/team_size.h"

namespace aclm::hal {

// Joint order of one robot, fixed across the project (docs/conventions.md):
//   0..11  legs, foot-major LF, RF, LH, RH; per leg hip (abduction), thigh, calf (knee)
//   12..17 Z1 arm joints 1..6
//   18     Z1 gripper
inline constexpr int kLegJoints = 12;
inline constexpr int kArmJoints = 6;
inline constexpr int kGripperJoint = kLegJoints + kArmJoints;  // index 18
inline constexpr int kJoints = kLegJoints + kArmJoints + 1;    // 19
using aclm::kFeet;
using aclm::kMaxRobots;

inline constexpr int LegJoint(int foot, int joint_in_leg) { return 3 * foot + joint_in_leg; }
inline constexpr int ArmJoint(int j) { return kLegJoints + j; }

// Stable names, used in logs, config keys and telemetry.
inline constexpr std::array<const char*, kJoints> kJointNames = {
    "lf_hip", "lf_thigh", "lf_calf", "rf_hip", "rf_thigh", "rf_calf",
    "lh_hip", "lh_thigh", "lh_calf", "rh_hip", "rh_thigh", "rh_calf",
    "arm_1",  "arm_2",    "arm_3",   "arm_4",  "arm_5",    "arm_6",  "gripper"};
inline constexpr std::array<const char*, kFeet> kFootNames = {"LF", "RF", "LH", "RH"};

// Status codes of every HAL call. Stable values (logged, published).
enum class [[nodiscard]] HalStatus : std::int32_t {
  kOk = 0,
  kNotActive = 1,       // the backend is not in the active state; nothing was sent
  kStale = 2,           // the call completed but at least one joint's data is stale
  kFault = 3,           // the robot is in the fault state (latched until ResetFault)
  kInvalidCommand = 4,  // a non-finite or out-of-range command was refused before sending
  kIoError = 5,         // the transport failed (socket error, bus-off)
  kTimeout = 6,         // a blocking start-up step (handshake) ran out of time
  kInvalidRobot = 7,    // robot index out of range
};

constexpr const char* ToString(HalStatus s) noexcept {
  switch (s) {
    case HalStatus::kOk: return "ok";
    case HalStatus::kNotActive: return "not active";
    case HalStatus::kStale: return "stale";
    case HalStatus::kFault: return "fault";
    case HalStatus::kInvalidCommand: return "invalid command";
    case HalStatus::kIoError: return "I/O error";
    case HalStatus::kTimeout: return "timeout";
    case HalStatus::kInvalidRobot: return "invalid robot";
  }
  return "unknown";
}

// Lifecycle of one robot's HAL: inactive → active → fault (→ inactive after ResetFault).
enum class Lifecycle : std::uint8_t { kInactive = 0, kActive = 1, kFault = 2 };

constexpr const char* ToString(Lifecycle l) noexcept {
  switch (l) {
    case Lifecycle::kInactive: return "inactive";
    case Lifecycle::kActive: return "active";
    case Lifecycle::kFault: return "fault";
  }
  return "unknown";
}

// Per-joint status bits.
enum JointStatusBits : std::uint32_t {
  kJointValid = 1u << 0,    // a fresh reading arrived for this tick
  kJointStale = 1u << 1,    // no reply for ≥ 2 ticks
  kJointFault = 1u << 2,    // driver-reported or backend-detected fault
  kJointDisabled = 1u << 3, // not mapped / not enabled in this configuration
};

struct JointState {
  double q = 0.0;        // rad (gripper: rad)
  double dq = 0.0;       // rad/s
  double tau_est = 0.0;  // N·m, as reported by the driver (or the simulated actuator)
  std::uint32_t status = 0;
};

struct ImuState {
  std::array<double, 4> quat_wxyz{1.0, 0.0, 0.0, 0.0};  // orientation of the trunk in world
  std::array<double, 3> gyro{};   // rad/s, trunk frame
  std::array<double, 3> accel{};  // m/s², trunk frame, specific force (includes −g)
  std::uint32_t seq = 0;          // sequence counter of the IMU source
  bool valid = false;
};

struct RobotState {
  std::int64_t stamp_ns = 0;  // time of the reading on the run's clock (sim or monotonic)
  std::uint64_t seq = 0;      // increments on every Read()
  std::array<JointState, kJoints> joints{};
  ImuState imu{};
};

// Motor-driver form of a joint command: τ = kp (q_des − q) + kd (dq_des − dq) + τ_ff.
struct JointCommand {
  double q_des = 0.0;
  double dq_des = 0.0;
  double kp = 0.0;
  double kd = 0.0;
  double tau_ff = 0.0;
};

struct RobotCommand {
  std::int64_t stamp_ns = 0;
  std::array<JointCommand, kJoints> joints{};
};

// A command is sendable only if every number is finite and the gains are non-negative.
// Backends refuse anything else with kInvalidCommand (never a NaN to a motor).
inline bool IsSendable(const RobotCommand& cmd) noexcept {
  for (const JointCommand& j : cmd.joints) {
    if (!std::isfinite(j.q_des) || !std::isfinite(j.dq_des) || !std::isfinite(j.kp) ||
        !std::isfinite(j.kd) || !std::isfinite(j.tau_ff) || j.kp < 0.0 || j.kd < 0.0) {
      return false;
    }
  }
  return true;
}

// The damping command: kp = 0, the given kd, zero torque. Safe for any state.
inline RobotCommand DampingCommand(double kd) noexcept {
  RobotCommand c;
  for (JointCommand& j : c.joints) j = JointCommand{0.0, 0.0, 0.0, kd, 0.0};
  return c;
}

}  // namespace aclm::hal
