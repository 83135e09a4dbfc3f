#include "aclm/firmware/config/planner_setup.h"

#include <cmath>

#include "aclm/firmware/config/scene_setup.h"

namespace aclm::firmware {
namespace {

using EVec3 = planning::Vec3;

EVec3 V(const firmware::Vec3& a) { return EVec3(a[0], a[1], a[2]); }
planning::Mat3 M(const Mat3& a) {
  planning::Mat3 m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = a[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)];
  return m;
}

}  // namespace

std::unique_ptr<planning::Terrain> MakePlannerTerrain(const TerrainConfig& terrain,
                                                      const std::array<double, 4>& extent) {
  const TerrainGeometry geo = ExpandTerrain(terrain, extent);
  auto t = std::make_unique<planning::Terrain>(planning::Rect{extent[0], extent[1], extent[2], extent[3]},
                                               kPlannerTerrainResolution);
  for (int iy = 0; iy < t->ny(); ++iy) {
    for (int ix = 0; ix < t->nx(); ++ix) {
      const double x = extent[0] + ix * t->resolution(), y = extent[2] + iy * t->resolution();
      double h = SurfaceHeight(geo, x, y);
      if (!std::isfinite(h)) h = geo.floor_z - 1.0;  // a hole without a floor: deep, never steppable
      t->SetCellHeight(ix, iy, h);
    }
  }
  for (const ObstacleConfig& o : terrain.obstacles) {
    planning::Obstacle ob;
    ob.kind = o.type == "sphere" ? planning::ObstacleKind::kSphere : planning::ObstacleKind::kCylinder;
    ob.center = V(o.center);
    ob.radius = o.radius;
    if (!t->AddObstacle(ob)) {
      throw ConfigError("terrains/" + terrain.name + ".toml: obstacles: more than " +
                        std::to_string(planning::Terrain::kMaxObstacles) + " (the planner's capacity)");
    }
  }
  if (terrain.perceptive) (void)t->ExtractRegions(planning::RegionParams{});
  return t;
}

PlannerScene MakePlannerScene(const ResolvedScenario& s, planning::SolverKind solver) {
  const ScenarioConfig& sc = s.scenario;
  const std::string where = s.scenario_file.empty() ? "scenario " + sc.name : s.scenario_file;
  if (s.payload.name.empty()) throw ConfigError(where + ": payload: the planner needs a payload to carry");
  PlannerScene out;
  out.terrain = MakePlannerTerrain(s.terrain, ScenarioExtent(s, 4.0));
  const planning::Terrain& terrain = *out.terrain;
  planning::TeamSetup& st = out.setup;
  st.terrain = out.terrain.get();
  st.solver = solver;
  planning::TeamGeometry& team = st.team;
  team.robots = sc.robots;
  // Robot: the combined rigid body.
  planning::RobotParams& rp = team.robot;
  rp.mass = s.robot.mass;
  rp.inertia_B = M(s.robot.inertia);
  rp.com_height = s.robot.com_height;
  for (int j = 0; j < 4; ++j) {
    const auto uj = static_cast<std::size_t>(j);
    rp.hip_B[uj] = V(s.robot.hip_offsets[uj]);
    rp.nominal_foot_B[uj] = EVec3(s.robot.nominal_feet[uj][0], s.robot.nominal_feet[uj][1], -s.robot.com_height);
  }
  rp.arm_base_B = V(s.robot.arm_base);
  rp.collision_radius = s.robot.collision_radius;
  rp.collision_spheres = static_cast<int>(s.robot.collision_spheres.size());
  for (std::size_t k = 0; k < s.robot.collision_spheres.size(); ++k) rp.collision_offset_B[k] = V(s.robot.collision_spheres[k]);
  // Payload: CoM height above the ground under the start pose.
  // The planner's payload is the modelled one (ModelledPayload: the scenario's [model_error]).
  planning::PayloadParams& pp = team.payload;
  const PayloadConfig model = ModelledPayload(s);
  pp.mass = model.mass;
  pp.inertia_B = M(model.inertia);
  pp.handles = static_cast<int>(s.payload.handles.size());
  for (std::size_t i = 0; i < s.payload.handles.size(); ++i) {
    pp.handle_B[i] = V(s.payload.handles[i].offset);
    pp.handle_yaw[i] = s.payload.handles[i].yaw;
  }
  pp.collision_radius = s.payload.collision_radius;
  pp.collision_spheres = static_cast<int>(s.payload.collision_spheres.size());
  for (std::size_t k = 0; k < s.payload.collision_spheres.size(); ++k) {
    pp.collision_offset_B[k] = V(s.payload.collision_spheres[k]);
  }
  const double ground0 = terrain.Height(sc.start_position[0], sc.start_position[1]);
  pp.com_height = sc.start_position[2] - ground0;
  if (!(pp.com_height > 0.2)) {
    throw ConfigError(where + ": start.position: the payload CoM must be above the ground (height " +
                      std::to_string(pp.com_height) + " m)");
  }
  for (int i = 0; i < sc.robots; ++i) {
    const auto& f = sc.formation[static_cast<std::size_t>(i)];
    team.formation.robot_offset_P[static_cast<std::size_t>(i)] = EVec3(f[0], f[1], 0.0);
    team.formation.robot_yaw_P[static_cast<std::size_t>(i)] = f[3];
  }
  // Reference: the start pose, then every waypoint, at the scenario's speeds.
  std::array<planning::PayloadPose, planning::WaypointReference::kMaxWaypoints> wp{};
  const int count = 1 + static_cast<int>(sc.waypoints.size());
  if (count > planning::WaypointReference::kMaxWaypoints) {
    throw ConfigError(where + ": waypoints: at most " + std::to_string(planning::WaypointReference::kMaxWaypoints - 1));
  }
  wp[0].position = V(sc.start_position);
  wp[0].yaw = sc.start_yaw;
  for (std::size_t i = 0; i < sc.waypoints.size(); ++i) {
    wp[i + 1].position = V(sc.waypoints[i].position);
    wp[i + 1].yaw = sc.waypoints[i].yaw;
  }
  planning::ReferenceParams refp;
  refp.linear_speed = sc.speed;
  refp.angular_speed = sc.yaw_rate;
  refp.ramp_time = sc.speed_ramp;
  (void)st.reference.Set(wp.data(), count, out.walk_start, refp);
  out.speeds = refp;
  out.reference_lag = sc.reference_lag;
  out.link = sc.link;
  out.goal = wp[static_cast<std::size_t>(count - 1)];
  out.goal.position.z() = terrain.Height(out.goal.position.x(), out.goal.position.y()) + pp.com_height;
  // Gait.
  st.gait = sc.gait;
  // Weights and barriers from the scenario's [weights] and [barrier] (tuning.h): the one place
  // both planners (distributed and centralized) get them from.
  st.robot_weights = sc.tuning.robot_weights;
  st.payload_weights = sc.tuning.payload_weights;
  st.constraints = sc.tuning.constraints;
  // Constraints and solver settings.
  st.constraints.perceptive = s.terrain.perceptive;
  // [wrench] mode: a disabled handle torque axis keeps only a ±kDisabledHandleTorque box (the
  // robot subproblem's torque box, handle frame: x, y, z).
  if (sc.wrench_mode != HandleWrenchMode::kFull) {
    const int first = sc.wrench_mode == HandleWrenchMode::kTorqueX ? 1 : 0;
    for (int a = first; a < 3; ++a) {
      st.constraints.handle_torque_max(a) = std::min(st.constraints.handle_torque_max(a), kDisabledHandleTorque);
    }
  }
  st.constraints.friction_coeff = std::min(s.robot.friction_coeff, s.terrain.friction_coeff);
  st.dt = sc.mpc.dt;
  st.nodes = static_cast<int>(std::lround(sc.mpc.horizon / sc.mpc.dt));
  st.admm = sc.mpc.admm;
  if (!planning::PlannerSizeSupported(solver, sc.robots, st.nodes)) {
    throw ConfigError(where + ": mpc.horizon / mpc.dt = " + std::to_string(st.nodes) + " nodes with robots = " +
                      std::to_string(sc.robots) + ": not compiled for the " + planning::ToString(solver) +
                      " planner (" + planning::PlannerSizesText() + ")");
  }
  out.mpc_period = 1.0 / sc.mpc.rate_hz;
  out.latency = sc.mpc.latency;
  out.duration = sc.duration;
  return out;
}

}  // namespace aclm::firmware
