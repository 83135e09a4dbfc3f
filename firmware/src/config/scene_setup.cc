#include "aclm/firmware/config/scene_setup.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <mujoco/mujoco.h>

#include "aclm/base/install_dirs.h"
#include "aclm/sim_hal/scene_builder.h"

namespace aclm::firmware {

namespace fs = std::filesystem;

std::array<double, 4> ScenarioExtent(const ResolvedScenario& s, double margin) {
  const ScenarioConfig& sc = s.scenario;
  double x0 = sc.start_position[0], x1 = x0, y0 = sc.start_position[1], y1 = y0;
  auto grow = [&](double x, double y) {
    x0 = std::min(x0, x);
    x1 = std::max(x1, x);
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  };
  double reach = 0.0;
  for (const auto& f : sc.formation) reach = std::max(reach, std::hypot(f[0], f[1]));
  for (const WaypointConfig& w : sc.waypoints) grow(w.position[0], w.position[1]);
  const double m = margin + reach;
  return {x0 - m, x1 + m, y0 - m, y1 + m};
}

std::string ResolveModelPath(const RobotConfig& robot) {
  // models/ next to the binary, the site's, the shipped tree's (aclm/base/install_dirs.h),
  // then the source tree's.
  const base::InstallDirs dirs = base::InstallDirsForThisProcess();
  const std::string installed = base::FindDataFile(dirs, "models", robot.mjcf);
  if (!installed.empty()) return installed;
  const fs::path source = fs::path(sim_hal::DefaultRobotModelPath()).parent_path() / robot.mjcf;
  if (fs::is_regular_file(source)) return source.string();
  std::string searched;
  for (const std::string& d : base::DataDirs(dirs, "models")) searched += d + ", ";
  throw ConfigError("robots/" + robot.name + ".toml: mjcf: model file '" + robot.mjcf +
                    "' found in none of " + searched + source.parent_path().string());
}

Vec3 StandComInTrunk(const std::string& model_path) {
  char error[512] = {};
  mjModel* m = mj_loadXML(model_path.c_str(), nullptr, error, sizeof(error));
  if (m == nullptr) throw ConfigError(model_path + ": " + error);
  mjData* d = mj_makeData(m);
  const int key = mj_name2id(m, mjOBJ_KEY, "stand");
  const int trunk = mj_name2id(m, mjOBJ_BODY, "trunk");
  if (key < 0 || trunk < 0) {
    mj_deleteData(d);
    mj_deleteModel(m);
    throw ConfigError(model_path + ": needs body 'trunk' and keyframe 'stand'");
  }
  mj_resetDataKeyframe(m, d, key);
  mj_forward(m, d);
  // World offset of the subtree CoM from the trunk origin, rotated into the trunk frame.
  const double* R = d->xmat + 9 * trunk;  // row-major world-from-body
  double w[3];
  for (int i = 0; i < 3; ++i) w[i] = d->subtree_com[3 * trunk + i] - d->xpos[3 * trunk + i];
  Vec3 out{};
  for (int i = 0; i < 3; ++i) out[i] = R[0 + i] * w[0] + R[3 + i] * w[1] + R[6 + i] * w[2];
  mj_deleteData(d);
  mj_deleteModel(m);
  return out;
}

namespace {

sim_hal::PayloadKind KindOf(const std::string& shape) {
  if (shape == "box") return sim_hal::PayloadKind::kBox;
  if (shape == "table") return sim_hal::PayloadKind::kTable;
  if (shape == "stretcher") return sim_hal::PayloadKind::kStretcher;
  if (shape == "frame") return sim_hal::PayloadKind::kFrame;
  return sim_hal::PayloadKind::kNone;
}

sim_hal::TerrainKind TerrainKindOf(const std::string& name) {
  if (name == "gap") return sim_hal::TerrainKind::kGap;
  if (name == "steps") return sim_hal::TerrainKind::kSteps;
  if (name == "slope") return sim_hal::TerrainKind::kSlope;
  if (name == "gap-slope") return sim_hal::TerrainKind::kGapSlope;
  if (name == "narrow-turn") return sim_hal::TerrainKind::kNarrowTurn;
  if (name == "annular-circle") return sim_hal::TerrainKind::kAnnulus;
  if (name == "obstacle-field") return sim_hal::TerrainKind::kObstacles;
  return sim_hal::TerrainKind::kFlat;  // the kind is a label; the geometry below is what counts
}

}  // namespace

sim_hal::SceneSpec MakeSceneSpec(const ResolvedScenario& s, double physics_dt) {
  const ScenarioConfig& sc = s.scenario;
  sim_hal::SceneSpec spec;
  spec.name = sc.name;
  spec.robot_model_path = ResolveModelPath(s.robot);
  spec.physics_dt = physics_dt;

  // Terrain.
  const TerrainGeometry geo = ExpandTerrain(s.terrain, ScenarioExtent(s, 4.0));
  spec.terrain.kind = TerrainKindOf(s.terrain.name);
  spec.terrain.floor = geo.floor;
  spec.terrain.floor_z = geo.floor_z;
  spec.terrain.friction = s.terrain.friction_coeff;
  for (const GeometryBox& b : geo.boxes) {
    sim_hal::TerrainBox tb;
    tb.center = b.center;
    tb.half_size = b.half_size;
    tb.yaw = b.yaw;
    tb.pitch = b.pitch;
    spec.terrain.boxes.push_back(tb);
  }
  for (const ObstacleConfig& o : geo.obstacles) {
    if (o.type != "cylinder") continue;  // documented: the simulator places cylinders only
    spec.terrain.cylinders.push_back({o.center[0], o.center[1], o.radius, o.height});
  }

  // Payload.
  const double c0 = std::cos(sc.start_yaw), s0 = std::sin(sc.start_yaw);
  if (!s.payload.name.empty()) {
    spec.payload.kind = KindOf(s.payload.shape);
    spec.payload.size = s.payload.size;
    spec.payload.mass = s.payload.mass;
    spec.payload.inertia = {s.payload.inertia[0][0], s.payload.inertia[1][1], s.payload.inertia[2][2]};
    spec.payload.handles.clear();
    for (const HandleConfig& h : s.payload.handles) spec.payload.handles.push_back({h.offset, h.yaw});
    spec.payload.p_W0 = sc.start_position;
    spec.payload.yaw_W0 = sc.start_yaw;
  } else {
    spec.payload.kind = sim_hal::PayloadKind::kNone;
    spec.payload.handles.clear();
  }

  // Robots: formation gives the CoM in the payload frame; the sim places trunk origins.
  const Vec3 com = StandComInTrunk(spec.robot_model_path);
  const TerrainGeometry& g = geo;
  for (const auto& f : sc.formation) {
    const double xw = sc.start_position[0] + c0 * f[0] - s0 * f[1];
    const double yw = sc.start_position[1] + s0 * f[0] + c0 * f[1];
    const double yaw = sc.start_yaw + f[3];
    sim_hal::RobotPlacement p;
    p.yaw = yaw;
    p.x = xw - (std::cos(yaw) * com[0] - std::sin(yaw) * com[1]);
    p.y = yw - (std::sin(yaw) * com[0] + std::cos(yaw) * com[1]);
    p.ground_z = SurfaceHeight(g, p.x, p.y);
    spec.robots.push_back(p);
  }
  if (!s.payload.name.empty() && !spec.robots.empty()) {
    const double hx = s.payload.handles[0].offset[0], hy = s.payload.handles[0].offset[1];
    const double dx = spec.robots[0].x - (sc.start_position[0] + c0 * hx - s0 * hy);
    const double dy = spec.robots[0].y - (sc.start_position[1] + s0 * hx + c0 * hy);
    spec.grasp_standoff = std::hypot(dx, dy);
  }
  return spec;
}

}  // namespace aclm::firmware
