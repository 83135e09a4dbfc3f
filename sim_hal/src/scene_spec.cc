#include "aclm/sim_hal/scene_spec.h"

#include <cmath>
#include <cstdio>
#include <numbers>

namespace aclm::sim_hal {
namespace {

constexpr double kPi = std::numbers::pi;
// Terrain features start here, clear of the default team's footprint (robots at ≈ ±1.34 m).
constexpr double kFeatureX = 2.2;
constexpr double kRamp = 10.0 * kPi / 180.0;

// A ramp plate (0.1 m thick) rising at kRamp from (x0, z = 0) over `len` along +x, its top
// surface flush with z = 0 at x0.
void AddRamp(double x0, double len, TerrainSpec* t) {
  const double th = 0.1;
  const double c = std::cos(kRamp), s = std::sin(kRamp);
  // The normal of a plate pitched up by kRamp is (-s, 0, c); its centre is the midpoint of
  // the top surface moved half a thickness against that normal.
  const double top_mid_x = x0 + 0.5 * len * c, top_mid_z = 0.5 * len * s;
  t->boxes.push_back({{top_mid_x + 0.5 * th * s, 0.0, top_mid_z - 0.5 * th * c},
                      {0.5 * len, 3.0, 0.5 * th}, 0.0, -kRamp});
}

struct TerrainName {
  TerrainKind kind;
  const char* name;
};
constexpr TerrainName kTerrainNames[] = {
    {TerrainKind::kFlat, "flat"},          {TerrainKind::kGap, "gap"},
    {TerrainKind::kSteps, "steps"},        {TerrainKind::kSlope, "slope"},
    {TerrainKind::kGapSlope, "gap-slope"}, {TerrainKind::kNarrowTurn, "narrow-turn"},
    {TerrainKind::kAnnulus, "annulus"},    {TerrainKind::kObstacles, "obstacles"},
};

}  // namespace

const char* ToString(PayloadKind k) noexcept {
  switch (k) {
    case PayloadKind::kNone: return "none";
    case PayloadKind::kBox: return "box";
    case PayloadKind::kTable: return "table";
    case PayloadKind::kStretcher: return "stretcher";
    case PayloadKind::kFrame: return "frame";
  }
  return "unknown";
}

const char* ToString(TerrainKind k) noexcept {
  for (const TerrainName& t : kTerrainNames) {
    if (t.kind == k) return t.name;
  }
  return "unknown";
}

PayloadSpec DefaultPayload(PayloadKind kind) {
  PayloadSpec p;
  p.kind = kind;
  switch (kind) {
    case PayloadKind::kNone:
      p.mass = 0.0;
      break;
    case PayloadKind::kBox:
      // FACTS.md (authors' cargo): 3 kg, inertia 0.5·I, handles at (±0.6, 0, 0.35), the
      // second yawed by π, CoM 0.8 m above the terrain.
      p.size = {0.8, 0.5, 0.3};
      p.mass = 3.0;
      p.inertia = {0.5, 0.5, 0.5};
      p.handles = {{{0.6, 0.0, 0.35}, 0.0}, {{-0.6, 0.0, 0.35}, kPi}};
      p.p_W0 = {0.0, 0.0, 0.8};
      break;
    case PayloadKind::kTable: {
      // Our choice (the paper gives none): round top r = 0.55 m, 6 kg, three handles at
      // r = 0.65 m, 120° apart, 0.05 m above the CoM.
      p.size = {1.1, 1.1, 0.04};
      p.mass = 6.0;
      p.inertia = {0.46, 0.46, 0.91};  // thin disk: m r²/4, m r²/2
      for (int k = 0; k < 3; ++k) {
        const double a = 2.0 * kPi * k / 3.0;
        p.handles.push_back({{0.65 * std::cos(a), 0.65 * std::sin(a), 0.05}, a});
      }
      p.p_W0 = {0.0, 0.0, 0.8};
      break;
    }
    case PayloadKind::kStretcher:
      // FACTS.md: 2.05 × 0.57 × 0.17 m, four handles at (±0.25, ±0.95, 0.15); long axis y.
      // Mass 8 kg is our choice. Handles face along ±y, toward the robots at the ends.
      p.size = {0.57, 2.05, 0.17};
      p.mass = 8.0;
      p.inertia = {8.0 / 12.0 * (2.05 * 2.05 + 0.17 * 0.17),
                   8.0 / 12.0 * (0.57 * 0.57 + 0.17 * 0.17),
                   8.0 / 12.0 * (0.57 * 0.57 + 2.05 * 2.05)};
      p.handles = {{{0.25, 0.95, 0.15}, kPi / 2},
                   {{-0.25, 0.95, 0.15}, kPi / 2},
                   {{-0.25, -0.95, 0.15}, -kPi / 2},
                   {{0.25, -0.95, 0.15}, -kPi / 2}};
      p.p_W0 = {0.0, 0.0, 0.8};
      break;
    case PayloadKind::kFrame: {
      // Our choice: a 2.4 × 2.4 m square frame of 0.06 m tubes, 12 kg, two handles per side
      // at ±0.6 m along the side, 0.1 m above the CoM, facing outward.
      p.size = {2.4, 2.4, 0.06};
      p.mass = 12.0;
      p.inertia = {12.0 * 1.2 * 1.2 / 2.0, 12.0 * 1.2 * 1.2 / 2.0, 12.0 * 1.2 * 1.2};
      for (int side = 0; side < 4; ++side) {
        const double a = kPi / 2.0 * side;
        const double c = std::cos(a), s = std::sin(a);
        for (double t : {-0.6, 0.6}) {
          p.handles.push_back({{1.25 * c - t * s, 1.25 * s + t * c, 0.1}, a});
        }
      }
      p.p_W0 = {0.0, 0.0, 0.8};
      break;
    }
  }
  return p;
}

TerrainSpec DefaultTerrain(TerrainKind kind) {
  TerrainSpec t;
  t.kind = kind;
  switch (kind) {
    case TerrainKind::kFlat:
      break;
    case TerrainKind::kGap:
      // Two platforms with top at z = 0 and a 0.25 m gap at x ∈ [kFeatureX, kFeatureX + 0.25]
      // over a 0.5 m pit.
      t.floor_z = -0.5;
      t.boxes = {{{kFeatureX - 4.0, 0.0, -0.25}, {4.0, 3.0, 0.25}},
                 {{kFeatureX + 0.25 + 4.0, 0.0, -0.25}, {4.0, 3.0, 0.25}}};
      break;
    case TerrainKind::kSteps:
      // Three 0.08 m steps up, 0.6 m deep, from x = kFeatureX; the last one is 3 m long.
      for (int k = 0; k < 3; ++k) {
        const double h = 0.08 * (k + 1);
        const double depth = k == 2 ? 3.0 : 0.6;
        t.boxes.push_back({{kFeatureX + 0.6 * k + depth / 2.0, 0.0, h / 2.0},
                           {depth / 2.0, 3.0, h / 2.0}});
      }
      break;
    case TerrainKind::kSlope: {
      // A 10° ramp from x = kFeatureX, 3 m long, then a 4 m plateau.
      const double len = 3.0;
      AddRamp(kFeatureX, len, &t);
      const double rise = len * std::sin(kRamp);
      t.boxes.push_back({{kFeatureX + len * std::cos(kRamp) + 2.0, 0.0, rise / 2.0},
                         {2.0, 3.0, rise / 2.0}});
      break;
    }
    case TerrainKind::kGapSlope: {
      // Platform, a 10° ramp up over 2 m, a 1.5 m plateau, a 0.2 m gap, plateau again; all
      // over a 0.5 m pit.
      const double len = 2.0;
      const double rise = len * std::sin(kRamp);
      t.floor_z = -0.5;
      t.boxes.push_back({{kFeatureX - 3.0, 0.0, -0.25}, {3.0, 3.0, 0.25}});
      AddRamp(kFeatureX, len, &t);
      const double x0 = kFeatureX + len * std::cos(kRamp);
      const double hz = (rise + 0.5) / 2.0;
      t.boxes.push_back({{x0 + 0.75, 0.0, rise - hz}, {0.75, 3.0, hz}});
      t.boxes.push_back({{x0 + 1.5 + 0.2 + 2.0, 0.0, rise - hz}, {2.0, 3.0, hz}});
      break;
    }
    case TerrainKind::kNarrowTurn:
      // A 2.4 m wide corridor along +x for 4 m, then a sharp 90° turn to +y (walls 0.6 m high).
      t.boxes = {{{1.0, -1.3, 0.3}, {3.2, 0.05, 0.3}},   // right wall of the first leg
                 {{-0.2, 1.3, 0.3}, {2.0, 0.05, 0.3}},   // left wall up to the turn
                 {{4.2, 1.7, 0.3}, {0.05, 3.0, 0.3}},    // outer wall after the turn
                 {{1.8, 3.4, 0.3}, {0.05, 2.1, 0.3}}};   // inner wall after the turn
      break;
    case TerrainKind::kAnnulus: {
      // A ring platform (inner r 2.0 m, outer r 4.0 m, top at z = 0) over a 0.5 m pit, made
      // of 24 box segments; the team walks a circle of radius 3 m on it.
      t.floor_z = -0.5;
      const int n = 24;
      const double rm = 3.0, w = 2.0;
      const double chord = 2.0 * 4.0 * std::sin(kPi / n);
      for (int k = 0; k < n; ++k) {
        const double a = 2.0 * kPi * k / n;
        t.boxes.push_back({{rm * std::cos(a), rm * std::sin(a), -0.25},
                           {w / 2.0, chord / 2.0 + 0.02, 0.25}, a});
      }
      break;
    }
    case TerrainKind::kObstacles:
      // Vertical cylinders on flat ground (the planner's CBF obstacles).
      t.cylinders = {{2.0, 0.9, 0.25, 1.0}, {3.0, -0.8, 0.3, 1.0}, {4.2, 0.6, 0.25, 1.0},
                     {5.5, -0.3, 0.35, 1.0}};
      break;
  }
  return t;
}

std::vector<RobotPlacement> PlaceRobotsAtHandles(const PayloadSpec& payload, double standoff) {
  std::vector<RobotPlacement> out;
  const double c0 = std::cos(payload.yaw_W0), s0 = std::sin(payload.yaw_W0);
  for (const HandleSpec& h : payload.handles) {
    const double hx = payload.p_W0[0] + c0 * h.p_PH[0] - s0 * h.p_PH[1];
    const double hy = payload.p_W0[1] + s0 * h.p_PH[0] + c0 * h.p_PH[1];
    const double a = payload.yaw_W0 + h.yaw;  // handle x axis: away from the payload
    RobotPlacement r;
    r.x = hx + standoff * std::cos(a);
    r.y = hy + standoff * std::sin(a);
    r.yaw = std::remainder(a + kPi, 2.0 * kPi);  // face the handle
    out.push_back(r);
  }
  return out;
}

std::vector<std::string> BuiltinSceneNames() {
  std::vector<std::string> names = {"one-robot-flat", "two-robots-flat-box",
                                    "three-robots-flat-table", "four-robots-flat-stretcher",
                                    "eight-robots-frame"};
  for (const TerrainName& t : kTerrainNames) {
    if (t.kind != TerrainKind::kFlat) names.push_back(std::string("two-robots-") + t.name + "-box");
  }
  return names;
}

bool MakeBuiltinScene(const std::string& name, SceneSpec* out) {
  SceneSpec s;
  s.name = name;
  if (name == "one-robot-flat") {
    s.payload = DefaultPayload(PayloadKind::kNone);
    s.terrain = DefaultTerrain(TerrainKind::kFlat);
    s.robots = {RobotPlacement{}};
    *out = s;
    return true;
  }
  PayloadKind payload = PayloadKind::kBox;
  TerrainKind terrain = TerrainKind::kFlat;
  bool found = false;
  if (name == "two-robots-flat-box") {
    found = true;
  } else if (name == "three-robots-flat-table") {
    payload = PayloadKind::kTable;
    found = true;
  } else if (name == "four-robots-flat-stretcher") {
    payload = PayloadKind::kStretcher;
    found = true;
  } else if (name == "eight-robots-frame") {
    payload = PayloadKind::kFrame;
    found = true;
  } else {
    for (const TerrainName& t : kTerrainNames) {
      if (name == std::string("two-robots-") + t.name + "-box") {
        terrain = t.kind;
        found = true;
      }
    }
  }
  if (!found) return false;
  s.payload = DefaultPayload(payload);
  s.terrain = DefaultTerrain(terrain);
  if (terrain == TerrainKind::kAnnulus) {
    // Start on the ring, tangent to the circle.
    s.payload.p_W0 = {3.0, 0.0, 0.8};
    s.payload.yaw_W0 = std::numbers::pi / 2.0;
  }
  s.robots = PlaceRobotsAtHandles(s.payload, s.grasp_standoff);
  *out = s;
  return true;
}

}  // namespace aclm::sim_hal
