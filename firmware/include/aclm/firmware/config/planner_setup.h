#pragma once
// From a scenario (firmware/config/) to the planner: the team geometry, the height map —
// sampled from the same ExpandTerrain geometry the simulator is built from, so the two
// grounds cannot disagree —, obstacles and foothold regions, the waypoint reference, gait,
// constraints and ADMM settings. Start-up code: allocates, throws ConfigError naming the
// file and key when the scenario cannot be planned.

#include <memory>

#include "aclm/firmware/config/config.h"
#include "aclm/firmware/config/terrain_geometry.h"
#include "aclm/planning/team_planner.h"

namespace aclm::firmware {

struct PlannerScene {
  std::unique_ptr<planning::Terrain> terrain;
  planning::TeamSetup setup;  // setup.terrain points at *terrain
  planning::PayloadPose goal;  // the last waypoint (z: CoM height above the terrain there)
  double mpc_period = 0.01;   // 1 / mpc.rate_hz
  double latency = 0.005;     // modelled solve latency under --clock sim
  double duration = 10.0;     // the scenario's
  double walk_start = 0.5;    // the reference leaves the start pose at this gait time
  planning::ReferenceParams speeds;  // the scenario's commanded speeds
  double reference_lag = 0.0;        // m: ScenarioConfig::reference_lag (0: off)
  LinkConfig link;                   // [link]: the ADMM iterates' transport (the distributed solver)
};

// Height-map resolution of the planner's terrain [m].
inline constexpr double kPlannerTerrainResolution = 0.02;

// The planner's terrain for `terrain` over `extent` (x_min, x_max, y_min, y_max): every cell
// is SurfaceHeight(ExpandTerrain(terrain)) at the cell centre; obstacles copied; regions
// extracted when the terrain is perceptive.
std::unique_ptr<planning::Terrain> MakePlannerTerrain(const TerrainConfig& terrain,
                                                      const std::array<double, 4>& extent);

// Needs a payload (robots ≥ 1 with one handle each). The planner size (R, N) must be
// compiled: planning::PlannerSizeSupported.
PlannerScene MakePlannerScene(const ResolvedScenario& s, planning::SolverKind solver);

}  // namespace aclm::firmware
