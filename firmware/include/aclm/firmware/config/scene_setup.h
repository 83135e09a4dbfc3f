#pragma once
// From the configuration files to the simulator's scene: the one place where a scenario
// (firmware/config/) becomes a sim_hal::SceneSpec, so the planner and the simulator read the
// same masses, handles, formation and terrain. Start-up code.

#include <string>

#include "aclm/firmware/config/config.h"
#include "aclm/firmware/config/terrain_geometry.h"
#include "aclm/sim_hal/scene_spec.h"

namespace aclm::firmware {

// The rectangle the scenario's motion covers (start, formation, waypoints) plus `margin`.
std::array<double, 4> ScenarioExtent(const ResolvedScenario& s, double margin);

// The robot model file named by the robot config: `models/<mjcf>` next to the aclm binary,
// else the copy in the source tree. ConfigError when neither exists.
std::string ResolveModelPath(const RobotConfig& robot);

// The combined CoM of the robot model in its `stand` keyframe, in the trunk frame (m).
Vec3 StandComInTrunk(const std::string& model_path);

// Fills a scene: robots placed so that their combined CoM sits at the scenario's formation
// (trunk = CoM − R(yaw)·StandComInTrunk), payload from its file, terrain from
// ExpandTerrain. `physics_dt` in s.
sim_hal::SceneSpec MakeSceneSpec(const ResolvedScenario& s, double physics_dt);

}  // namespace aclm::firmware
