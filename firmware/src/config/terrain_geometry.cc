#include "aclm/firmware/config/terrain_geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace aclm::firmware {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kGroundThickness = 0.5;  // m, ground boxes around gaps
constexpr double kSlabThickness = 0.2;    // m, pitched slope slabs
constexpr int kAnnulusSegments = 48;

struct Rect2 {
  double x0, x1, y0, y1;
};

// r minus cut, as up to four rectangles.
void Subtract(const Rect2& r, const Rect2& cut, std::vector<Rect2>* out) {
  const Rect2 c{std::max(r.x0, cut.x0), std::min(r.x1, cut.x1), std::max(r.y0, cut.y0),
                std::min(r.y1, cut.y1)};
  if (c.x0 >= c.x1 || c.y0 >= c.y1) {
    out->push_back(r);
    return;
  }
  if (r.x0 < c.x0) out->push_back({r.x0, c.x0, r.y0, r.y1});
  if (c.x1 < r.x1) out->push_back({c.x1, r.x1, r.y0, r.y1});
  if (r.y0 < c.y0) out->push_back({c.x0, c.x1, r.y0, c.y0});
  if (c.y1 < r.y1) out->push_back({c.x0, c.x1, c.y1, r.y1});
}

}  // namespace

TerrainGeometry ExpandTerrain(const TerrainConfig& t, const std::array<double, 4>& extent) {
  TerrainGeometry g;
  g.floor_z = t.ground_height;
  g.obstacles = t.obstacles;

  // Gaps: the floor drops to the deepest gap's bottom and the ground becomes boxes around
  // the (axis-aligned) gap rectangles.
  double deepest = 0.0;
  std::vector<Rect2> ground{{extent[0], extent[1], extent[2], extent[3]}};
  for (const TerrainPrimitive& p : t.primitives) {
    if (p.type != "gap") continue;
    deepest = std::max(deepest, p.size[2]);
    const Rect2 cut{p.center[0] - p.size[0] / 2, p.center[0] + p.size[0] / 2,
                    p.center[1] - p.size[1] / 2, p.center[1] + p.size[1] / 2};
    std::vector<Rect2> next;
    for (const Rect2& r : ground) Subtract(r, cut, &next);
    ground.swap(next);
  }
  if (deepest > 0.0) {
    g.floor_z = t.ground_height - deepest;
    for (const Rect2& r : ground) {
      GeometryBox b;
      b.center = {(r.x0 + r.x1) / 2, (r.y0 + r.y1) / 2, t.ground_height - kGroundThickness / 2};
      b.half_size = {(r.x1 - r.x0) / 2, (r.y1 - r.y0) / 2, kGroundThickness / 2};
      g.boxes.push_back(b);
    }
  }

  for (const TerrainPrimitive& p : t.primitives) {
    const double base = t.ground_height;
    if (p.type == "box") {
      GeometryBox b;
      b.center = {p.center[0], p.center[1], base + p.size[2] / 2};
      b.half_size = {p.size[0] / 2, p.size[1] / 2, p.size[2] / 2};
      b.yaw = p.yaw;
      g.boxes.push_back(b);
    } else if (p.type == "slope") {
      // Top face from the lower edge (center, at base) rising at `angle` along the slope's +x.
      const double run = p.size[0];
      const double a = p.angle;
      const double len = run / std::cos(a);
      const double c = std::cos(p.yaw), s = std::sin(p.yaw);
      // Top-face centre, then half a slab down along the face normal.
      const double tx = p.center[0] + c * run / 2, ty = p.center[1] + s * run / 2;
      const double tz = base + run * std::tan(a) / 2;
      const double nx = -std::sin(a) * c, ny = -std::sin(a) * s, nz = std::cos(a);
      GeometryBox b;
      b.center = {tx - nx * kSlabThickness / 2, ty - ny * kSlabThickness / 2,
                  tz - nz * kSlabThickness / 2};
      b.half_size = {len / 2, p.size[1] / 2, kSlabThickness / 2};
      b.yaw = p.yaw;
      b.pitch = -a;
      g.boxes.push_back(b);
    } else if (p.type == "annulus") {
      const double ri = p.size[0], ro = p.size[1], h = p.size[2];
      const double rm = (ri + ro) / 2;
      // Segments as wide as the ring's outer arc (plus overlap), so the ring has no seams.
      const double half_tangent = ro * std::tan(kPi / kAnnulusSegments) * 1.02;
      for (int k = 0; k < kAnnulusSegments; ++k) {
        const double th = 2 * kPi * k / kAnnulusSegments;
        GeometryBox b;
        b.center = {p.center[0] + rm * std::cos(th), p.center[1] + rm * std::sin(th), base + h / 2};
        b.half_size = {(ro - ri) / 2, half_tangent, h / 2};
        b.yaw = th;
        g.boxes.push_back(b);
      }
    }
  }
  return g;
}

double SurfaceHeight(const TerrainGeometry& g, double x, double y) {
  double best = g.floor ? g.floor_z : -std::numeric_limits<double>::infinity();
  for (const GeometryBox& b : g.boxes) {
    // Into the box frame (yaw, then pitch about the box's y).
    const double c = std::cos(b.yaw), s = std::sin(b.yaw);
    const double dx = x - b.center[0], dy = y - b.center[1];
    const double lx = c * dx + s * dy;   // along the box's yawed x (horizontal)
    const double ly = -s * dx + c * dy;
    if (std::abs(ly) > b.half_size[1]) continue;
    // Top face: points center + R(yaw)·Ry(pitch)·(u, v, +hz). Horizontal position along x is
    // u cos(pitch) + hz sin(pitch); height is −u sin(pitch) + hz cos(pitch).
    const double cp = std::cos(b.pitch), sp = std::sin(b.pitch);
    const double u = (lx - b.half_size[2] * sp) / cp;
    if (std::abs(u) > b.half_size[0]) continue;
    const double z = b.center[2] - u * sp + b.half_size[2] * cp;
    best = std::max(best, z);
  }
  return best;
}

}  // namespace aclm::firmware
