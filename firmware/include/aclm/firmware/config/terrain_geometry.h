#pragma once
// The terrain of a TerrainConfig as geometry both the planner and the simulator are built
// from: a base plane, oriented boxes (top faces are the walkable surfaces; slopes are pitched
// boxes; gaps are holes between ground boxes; an annulus is a ring of boxes) and vertical
// cylinders. One expansion, two consumers, so the planner's height map and the simulated
// ground cannot disagree (tests/firmware/terrain_geometry_test.cc casts MuJoCo rays to check).
// Start-up code: allocates.

#include <vector>

#include "aclm/firmware/config/config.h"

namespace aclm::firmware {

struct GeometryBox {
  Vec3 center{};     // m, world
  Vec3 half_size{};  // m
  double yaw = 0.0;    // rad about world z
  double pitch = 0.0;  // rad about the box's own y after yaw; negative pitch rises along +x
};

struct TerrainGeometry {
  bool floor = true;         // infinite plane at floor_z
  double floor_z = 0.0;
  std::vector<GeometryBox> boxes;
  std::vector<ObstacleConfig> obstacles;
};

// `extent` (x_min, x_max, y_min, y_max) bounds the ground boxes needed around gaps.
TerrainGeometry ExpandTerrain(const TerrainConfig& terrain, const std::array<double, 4>& extent);

// Height of the walkable surface at (x, y): the highest box top under the point, else the
// floor (−inf where there is neither). The reference the planner's height map is tested
// against.
double SurfaceHeight(const TerrainGeometry& g, double x, double y);

}  // namespace aclm::firmware
