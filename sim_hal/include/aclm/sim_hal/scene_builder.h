#pragma once
// Scene builder: composes R robots (each a prefixed copy of b1_z1.xml), one payload with
// handles and the terrain into ONE MJCF (MuJoCo 2.2 has no attach), compiles it, and indexes
// every id/address the simulator needs. Setup-time code: allocates, may take milliseconds.
//
// Naming in the generated scene: every robot body, joint, actuator, site, sensor and geom is
// prefixed "r<i>/" (r0/trunk, r0/lf_hip, r0/hand, r0/imu_quat, ...); the weld of robot i is
// "r<i>/grasp"; the payload body is "payload" (free joint "payload_root"), handle k is site
// and geom "handle_<k>"; terrain geoms are "floor", "terrain_box_<k>", "obstacle_<k>".

#include <array>
#include <string>

#include <mujoco/mujoco.h>

#include "aclm/hal/types.h"
#include "aclm/sim_hal/scene_spec.h"

namespace aclm::sim_hal {

inline constexpr int kMaxHandles = 8;

struct RobotIndex {
  int trunk_body = -1;
  int root_qpos_adr = -1;  // 7 numbers: position, quaternion (w x y z)
  int root_dof_adr = -1;   // 6 numbers: linear velocity (world), angular velocity (trunk)
  std::array<int, hal::kJoints> qpos_adr{};
  std::array<int, hal::kJoints> dof_adr{};
  std::array<int, hal::kJoints> actuator{};
  std::array<double, hal::kJoints> torque_limit{};  // N·m, from the actuator ctrlrange
  std::array<int, hal::kFeet> foot_site{};
  std::array<int, hal::kFeet> foot_geom{};
  int hand_site = -1;
  int gripper_body = -1;   // the weld's body1 (gripper stator)
  int imu_site = -1;
  int sensor_quat_adr = -1, sensor_gyro_adr = -1, sensor_acc_adr = -1;
  int weld_eq = -1;        // -1 when the scene has no payload
  int handle = -1;         // handle index held by this robot, -1 if none
};

struct SceneIndex {
  int robots = 0;
  std::array<RobotIndex, hal::kMaxRobots> robot{};
  int payload_body = -1;   // -1 without payload
  int payload_qpos_adr = -1;
  int payload_dof_adr = -1;
  int handles = 0;
  std::array<int, kMaxHandles> handle_site{};
  int floor_geom = -1;
};

// The robot model shipped with the sources: $ACLM_SOURCE_DIR/sim_hal/models/b1_z1.xml if the
// variable is set, else the copy in the source tree this library was built from.
std::string DefaultRobotModelPath();

// Reads a whole text file; false (and *error names the file) if it cannot be read.
bool ReadTextFile(const std::string& path, std::string* text, std::string* error);

// Checks the spec (robot count 1..8, one handle per robot when there is a payload, positive
// masses and sizes, dt in [0.0002, 0.005]); *error names the offending field.
bool ValidateSceneSpec(const SceneSpec& spec, std::string* error);

// The generated MJCF text. `init_qpos` (nq numbers, may be null) is written as keyframe
// "init" so that the saved file opens in MuJoCo's viewer in the scene's initial state.
bool BuildSceneXml(const SceneSpec& spec, const double* init_qpos, int nq, std::string* xml,
                   std::string* error);

// Compiles MJCF text (through MuJoCo's virtual file system, no temporary file). Caller owns
// the model (mj_deleteModel). nullptr and *error on failure.
mjModel* CompileXml(const std::string& xml, std::string* error);

// Looks every id up by name; false and *error naming the missing element on failure.
bool IndexScene(const mjModel* m, const SceneSpec& spec, SceneIndex* index, std::string* error);

// Writes the initial state into d: every robot in the stand keyframe at its placement, the
// payload at its initial pose, each robot's arm solved (damped least squares on the six arm
// joints) so that its hand site is at its handle, gripper facing into the payload.
// Returns the worst hand-to-handle position error over the robots, m (0 without payload).
double SetInitialState(const mjModel* m, const SceneSpec& spec, const SceneIndex& index,
                       mjData* d);

// Arm IK used by SetInitialState, exposed for the geometry-margin test: moves the six arm
// joints of robot i (other joints untouched) so that its hand reaches the world pose
// (p_W, R_W row-major 3x3). Returns the final position error, m.
double SolveArmIk(const mjModel* m, const SceneIndex& index, int robot, const double p_W[3],
                  const double R_W[9], mjData* d);

}  // namespace aclm::sim_hal
