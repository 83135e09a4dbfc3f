#pragma once
// The configuration files of firmware/config/ — robots, payloads, terrains, scenarios — and
// their loaders. These files are the one description that the planner, the WBC and the
// simulator all read (docs/configuration.md lists every key with its range and unit).
// Start-up code: loaders allocate and throw ConfigError with file, line, key and range.

#include <array>
#include <string>
#include <vector>

#include "aclm/control/estimation/payload_identifier.h"
#include "aclm/firmware/config/link_config.h"
#include "aclm/firmware/config/safety_config.h"
#include "aclm/firmware/config/telemetry_config.h"
#include "aclm/firmware/config/toml_reader.h"
#include "aclm/firmware/config/tuning.h"

namespace aclm::firmware {

using Vec2 = std::array<double, 2>;
using Vec3 = std::array<double, 3>;
using Mat3 = std::array<Vec3, 3>;

// robots/<name>.toml — one team member: B1 legs + Z1 arm.
struct RobotConfig {
  std::string name;
  std::string description;
  std::string mjcf;             // model file under sim_hal/models/, e.g. "b1_z1.xml"
  // Combined B1 + Z1 rigid body for the planner (FACTS.md: the authors' configuration).
  double mass = 0;              // kg
  Mat3 inertia{};               // kg·m², about the combined CoM, trunk axes
  double com_height = 0;        // m, nominal standing height of the CoM above the ground
  std::array<Vec3, 4> hip_offsets{};   // m, trunk frame, LF RF LH RH
  std::array<Vec2, 4> nominal_feet{};  // m, (x, y) in the trunk frame, LF RF LH RH
  Vec3 arm_base{};              // m, Z1 base on the trunk
  double arm_reach = 0;         // m, shoulder to grasp point at full extension
  double friction_coeff = 0.5;  // foot–ground
  double collision_radius = 0;  // m, radius of the CBF obstacle-avoidance spheres
  std::vector<Vec3> collision_spheres{Vec3{0.0, 0.0, 0.0}};  // centres from the CoM, body frame
};

struct HandleConfig {
  Vec3 offset{};  // m, payload frame
  double yaw = 0; // rad, handle frame about the payload z axis
};

// payloads/<name>.toml — the carried object.
struct PayloadConfig {
  std::string name;
  std::string description;
  std::string shape;     // "box" | "table" | "stretcher" | "frame" (geometry for the sim)
  Vec3 size{};           // m, bounding box of the body
  double mass = 0;       // kg
  Mat3 inertia{};        // kg·m², about the CoM, payload axes
  std::vector<HandleConfig> handles;  // one per robot, robot i holds handle i
  double collision_radius = 0;        // m, radius of the CBF obstacle-avoidance spheres
  std::vector<Vec3> collision_spheres{Vec3{0.0, 0.0, 0.0}};  // centres from the CoM, payload frame
};

// terrains/<name>.toml — ground as primitives; the planner's height map and the sim's
// geometry are both built from these.
// Heights compose as: base plane, then each primitive in file order overrides the height
// inside its footprint (box/annulus: top surface; slope: the ramp; gap: base − depth).
struct TerrainPrimitive {
  std::string type;      // "box" (platform/step/wall), "slope", "gap", "annulus"
  Vec3 center{};         // m. box: centre of the top face's footprint at z = base (x, y, base);
                         // slope: middle of the ramp's lower edge; gap: centre; annulus: centre
  Vec3 size{};           // m. box: length, width, height; slope: length (run), width, —;
                         // gap: length, width, depth; annulus: inner radius, outer radius, height
  double yaw = 0;        // rad
  double angle = 0;      // rad, slope inclination (slope only)
};
struct ObstacleConfig {
  std::string type;      // "cylinder" (vertical, infinite for the CBF) | "sphere"
  Vec3 center{};         // m (cylinder: x, y, base z)
  double radius = 0;     // m
  double height = 0;     // m (cylinder, for the sim geometry)
};
struct TerrainConfig {
  std::string name;
  std::string description;
  double ground_height = 0;          // m, the base plane
  double friction_coeff = 0.5;
  std::vector<TerrainPrimitive> primitives;
  std::vector<ObstacleConfig> obstacles;
  bool perceptive = false;           // use convex foothold regions (the paper's perceptive mode)
};

struct WaypointConfig {
  Vec3 position{};  // m, payload CoM in world
  double yaw = 0;   // rad, unwrapped
};

// [mpc]: the horizon and rate, and the solver's planning::AdmmSettings itself (one struct for
// the file's keys and the solver): `admm_iterations` is admm.max_iterations,
// `sqp_iterations` admm.sqp.max_iterations, `rho` and `tolerance` (the consensus residual ε)
// admm.rho and admm.tolerance.
struct MpcConfig {
  double horizon = 1.0;          // s
  double dt = 0.01;              // s (N = horizon / dt)
  double rate_hz = 100;          // MPC solve rate
  double latency = 0.005;        // s, modelled compute latency under --clock sim
  planning::AdmmSettings admm{};
};

// [gait]: planning::GaitParams itself (one struct for the file's table, the planner and the
// WBC reference's swing timing). Its TOML keys (`type`, `cycle`, `swing`, `phase_offset`,
// `swing_apex`, …) are in TuningKeys() (tuning.h) and config.cc; `swing` is swing_duration,
// `swing_apex` is swing_clearance.

// [safety] — the state machine's thresholds: SafetyConfig (config/safety_config.h).

// [telemetry], [commands]: TelemetryConfig, CommandConfig (config/telemetry_config.h).

// [model_error]: deliberate errors of the payload model that the planner and the WBC use
// against the payload that the simulator carries (issue 12 part 2, the paper's robustness
// study). Relative: modelled = true × (1 + error), so 0.5 is a model 50 % heavier (or with
// 50 % more inertia) than the real payload and −0.3 one 30 % lighter. ModelledPayload()
// applies them; MakeSceneSpec() reads the true payload. Both 0 (the default): no error.
struct ModelErrorConfig {
  double payload_mass = 0.0;     // relative, [−0.9, 4]
  double payload_inertia = 0.0;  // relative, [−0.9, 4], every entry of the inertia matrix
};

// [wrench] mode: which part of the handle wrench the team plans and tracks (issue 12 part 3,
// the paper's "force-only vs full wrench" ablation).
//   full      the MPC optimises and the WBC tracks force and torque at every handle (default)
//   force     handle torques held at zero: the robot subproblem's handle torque box shrunk to
//             ±kDisabledHandleTorque about every handle axis (the authors' own bound on the
//             handle's z axis, FACTS.md) and the WBC's wrench task asks for zero torque
//   torque_x  torque only about the handle's x axis (the robot–payload alignment axis): the
//             box shrunk about y and z; the WBC tracks the planned torque (x only)
// The payload subproblem has no torque box: its τ̄ follow the robots' through the consensus
// (docs/results/ablation.md says what that leaves).
enum class HandleWrenchMode { kFull, kForce, kTorqueX };

// [identification]: online identification of the payload's mass, CoM and inertia from the
// hands' wrenches (issue 12 part 4, docs/estimation.md "Payload identification"); the planner
// takes the identified mass and inertia once the mass counts as identified. Off unless the
// scenario enables it or `aclm run --identify-payload`. The other keys are the
// PayloadIdSettings of control/estimation/payload_identifier.h, by the same names.
struct IdentificationConfig {
  bool enabled = false;
  control::estimation::PayloadIdSettings settings{};
};
const char* ToString(HandleWrenchMode m);  // "full" | "force" | "torque_x"
bool ParseHandleWrenchMode(const std::string& text, HandleWrenchMode* mode);  // false if unknown
inline constexpr double kDisabledHandleTorque = 0.01;  // N·m, the box of a disabled axis

// scenarios/<name>.toml — a whole run: team, payload, terrain, goal, durations.
struct ScenarioConfig {
  std::string name;
  std::string description;
  std::string robot;       // robots/<robot>.toml
  int robots = 2;          // team size 1..8 (≥ 2 for a carry)
  std::string payload;     // payloads/<payload>.toml ("" for no payload)
  std::string terrain;     // terrains/<terrain>.toml
  double duration = 10;    // s
  Vec3 start_position{};   // m, payload CoM at start
  double start_yaw = 0;    // rad
  // Each robot's CoM pose in the payload frame: x, y, z (m) and yaw (rad); robot i holds
  // handle i.
  std::vector<std::array<double, 4>> formation;
  std::vector<WaypointConfig> waypoints;
  double speed = 0.3;      // m/s command speed
  double yaw_rate = 0.3;   // rad/s
  double speed_ramp = 0.5;  // s: the reference's speed ramps from and to rest (planning::ReferenceParams::ramp_time)
  // m: the reference waits for a held-up team. 0: off (the reference runs on its schedule).
  // > 0: when the payload lags the reference by more than this along the path, the reference
  // slows, and it stops at twice this lag (docs/planning.md "Reference").
  double reference_lag = 0.0;
  MpcConfig mpc;
  planning::GaitParams gait;
  SafetyConfig safety;
  TelemetryConfig telemetry;
  CommandConfig commands;
  TuningConfig tuning;     // [weights], [barrier], [wbc] (tuning.h)
  ModelErrorConfig model_error;  // [model_error]
  HandleWrenchMode wrench_mode = HandleWrenchMode::kFull;  // [wrench] mode
  IdentificationConfig identification;  // [identification]
  LinkConfig link;                      // [link]: how the ADMM iterates travel (link_config.h)
};

// What is wrong with a [link] table for a team of `robots` ("" if nothing): the delay range,
// the partition's robot and window.
// `key` (optional) receives the [link] key the error is about.
std::string LinkConfigError(const LinkConfig& link, int robots, const char** key = nullptr);

// Where configuration files are found, in order: the directories given with --config-dir,
// then `config/` next to the aclm binary, then the site's directory (/etc/aclm for a binary
// in /usr/bin), then the shipped tree (`../share/aclm/config` relative to the binary) —
// aclm/base/install_dirs.h, docs/deployment.md.
class ConfigSearchPath {
 public:
  // `exe_path`: argv[0] or /proc/self/exe; `extra_dirs` are searched first.
  ConfigSearchPath(std::vector<std::string> extra_dirs, const std::string& exe_path);
  static ConfigSearchPath ForThisProcess(std::vector<std::string> extra_dirs = {});
  // `extra_dirs`, then `<d>/experimental` for every directory d of ForThisProcess(extra_dirs):
  // the search path of a command that also reads the experimental tier (scenarios that do
  // not yet work in physics, e.g. the whole obstacle course; not listed, not run by `aclm run`
  // or `aclm experiment terrains` unless its directory is given: docs/configuration.md).
  static std::vector<std::string> WithExperimental(std::vector<std::string> extra_dirs);
  // Full path of `<kind>/<name>.toml` (kind: robots, payloads, terrains, scenarios);
  // ConfigError listing the places searched if absent.
  std::string Find(const std::string& kind, const std::string& name) const;
  // Names (file stems) of every `<kind>/*.toml` found, sorted, first occurrence wins.
  std::vector<std::string> List(const std::string& kind) const;
  const std::vector<std::string>& dirs() const { return dirs_; }

 private:
  std::vector<std::string> dirs_;
};

RobotConfig LoadRobot(const std::string& path);
PayloadConfig LoadPayload(const std::string& path);
TerrainConfig LoadTerrain(const std::string& path);
ScenarioConfig LoadScenario(const std::string& path);

// The scenario as a TOML file that ParseScenario reads back to the same config: every key,
// defaults included (`aclm run --print-config`; scenario_writer.cc).
std::string WriteScenario(const ScenarioConfig& s);

// Parsers from an already opened table (used by the loaders and by tests).
RobotConfig ParseRobot(TomlTable root);
PayloadConfig ParsePayload(TomlTable root);
TerrainConfig ParseTerrain(TomlTable root);
ScenarioConfig ParseScenario(TomlTable root);

// A scenario with everything it names, loaded and cross-checked (team size vs handles and
// formation entries, …).
struct ResolvedScenario {
  ScenarioConfig scenario;
  RobotConfig robot;
  PayloadConfig payload;  // name empty when the scenario has none
  TerrainConfig terrain;
  std::string scenario_file;
};
ResolvedScenario ResolveScenario(const ConfigSearchPath& search, const std::string& name);
// From a file path instead of a name (`--config FILE`).
ResolvedScenario ResolveScenarioFile(const ConfigSearchPath& search, const std::string& path);

// The one place where the model / true payload split is made: the payload as the planner
// (payload subproblem, references, the estimate of its momentum) and the WBC (the handle
// wrench feed-forward, the stance forces' share) model it — s.payload with its mass and
// inertia scaled by (1 + scenario.model_error.*). The simulator's scene (MakeSceneSpec) uses
// s.payload itself. Handles, size and collision spheres are not changed.
PayloadConfig ModelledPayload(const ResolvedScenario& s);

}  // namespace aclm::firmware
