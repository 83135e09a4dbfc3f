#pragma once
// Plain description of a simulated scene: R robots + one payload + terrain. Filled from
// firmware/config/ TOML by the firmware's config loader (one source of truth with the
// planner), or from the built-in defaults below (FACTS.md numbers). Setup-time data: the
// vectors here are read once by the scene builder and never touched on RT paths.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace aclm::sim_hal {

using Vec3 = std::array<double, 3>;

// ---- payloads ---------------------------------------------------------------------------
enum class PayloadKind : std::uint8_t {
  kNone = 0,
  kBox = 1,        // cargo box, 2 handles
  kTable = 2,      // round table, 3 handles
  kStretcher = 3,  // folding stretcher, 4 handles
  kFrame = 4,      // square frame, 8 handles
};
const char* ToString(PayloadKind k) noexcept;

struct HandleSpec {
  Vec3 p_PH{};       // handle point in the payload frame, m
  double yaw = 0.0;  // handle frame's yaw in the payload frame (x axis points away from the
                     // payload, toward the robot that holds it), rad
};

struct PayloadSpec {
  PayloadKind kind = PayloadKind::kBox;
  Vec3 size{0.8, 0.5, 0.3};         // body extents (box: x y z; table: 2r, 2r, thickness), m
  double mass = 3.0;                 // kg
  Vec3 inertia{0.5, 0.5, 0.5};       // principal inertia about the CoM, kg·m²
  std::vector<HandleSpec> handles;   // one per robot, in robot order
  double handle_radius = 0.015;      // handle bar radius, m (geometry only)
  Vec3 p_W0{0.0, 0.0, 0.8};          // initial CoM position in world, m
  double yaw_W0 = 0.0;               // initial yaw, rad
};

// ---- terrain ----------------------------------------------------------------------------
enum class TerrainKind : std::uint8_t {
  kFlat = 0,
  kGap = 1,
  kSteps = 2,
  kSlope = 3,       // 10° ramp
  kGapSlope = 4,    // ramp up, then a gap
  kNarrowTurn = 5,  // corridor with a sharp 90° turn
  kAnnulus = 6,     // annular (ring) platform over a pit; walk a circle on it
  kObstacles = 7,   // obstacle field (vertical cylinders)
};
const char* ToString(TerrainKind k) noexcept;

// An oriented box, world frame (static geometry).
struct TerrainBox {
  Vec3 center{};
  Vec3 half_size{0.5, 0.5, 0.5};
  double yaw = 0.0;    // rad, about world z
  double pitch = 0.0;  // rad, about the box's own y after yaw (ramps)
};

// A vertical cylinder standing on z = 0 (obstacles; the planner's CBF uses the same ones).
struct TerrainCylinder {
  double x = 0.0, y = 0.0;
  double radius = 0.2;
  double height = 1.0;
};

struct TerrainSpec {
  TerrainKind kind = TerrainKind::kFlat;
  bool floor = true;         // infinite plane at floor_z
  double floor_z = 0.0;      // m (gap terrains drop the floor to make a pit)
  double friction = 0.8;     // sliding friction of every terrain geom
  std::vector<TerrainBox> boxes;
  std::vector<TerrainCylinder> cylinders;
};

// ---- robots -----------------------------------------------------------------------------
struct RobotPlacement {
  double x = 0.0, y = 0.0;  // trunk origin, world, m (z comes from the stand keyframe)
  double yaw = 0.0;         // rad
  double ground_z = 0.0;    // terrain height under the robot, m
};

// Weld (grasp) constraint parameters: see docs/simulation.md for how they were chosen.
struct GraspWeldParams {
  double solref_timeconst = 0.01;  // s (≥ 2 physics steps)
  double solref_dampratio = 1.0;
  double solimp_dmin = 0.95, solimp_dmax = 0.99, solimp_width = 0.001;
  double torquescale = 1.0;        // weight of the rotational rows (1 = full wrench grasp)
};

struct SceneSpec {
  std::string name = "two-robots-flat-box";
  std::string robot_model_path;     // b1_z1.xml; empty = the source tree's copy (see
                                    // DefaultRobotModelPath)
  std::vector<RobotPlacement> robots;  // 1..8
  PayloadSpec payload;
  TerrainSpec terrain;
  double physics_dt = 0.001;        // s (1 kHz; 0.0005 for 2 kHz)
  // Contact friction model. MuJoCo's contacts are soft: a foot under a steady tangential load
  // well inside its friction cone creeps (a B1 foot trotting in place on the 10° slope slid
  // ≈ 3 cm/s with MuJoCo's defaults: pyramidal cone, impratio 1, no noslip), which rubber on a
  // real floor does not, and the estimator's leg odometry drifts by the creep (0.45 m on the
  // slope). Elliptic cones with impratio 100 make the friction rows stiffer than the normal
  // ones, and noslip iterations remove the rest (a PD stance's feet splaying outward); μ is
  // unchanged. docs/simulation.md "Contact creep".
  bool elliptic_cone = true;
  double impratio = 100.0;          // 1..100
  int noslip_iterations = 3;        // MuJoCo's post-solve slip suppression (0: off), 0..100
  GraspWeldParams weld;
  int nconmax = 0;                  // 0 = sized from the scene (see scene_builder.cc)
  int njmax = 0;                    // 0 = sized from the scene
  // Horizontal distance from the trunk origin to its handle in the nominal grasp, m. The
  // authors' 1.5 m (with handles at ±0.6) puts the handle at ≈ 0.84 of the Z1's reach;
  // 0.74 keeps ≈ 25 % margin (docs/simulation.md, "Grasp geometry").
  double grasp_standoff = 0.74;
};

// The built-in scenario names (same names as firmware/config/scenarios/*.toml).
std::vector<std::string> BuiltinSceneNames();

// Default payloads and terrains (FACTS.md numbers where there are any).
PayloadSpec DefaultPayload(PayloadKind kind);
TerrainSpec DefaultTerrain(TerrainKind kind);

// Places robot i facing handle i at `standoff` (trunk origin to handle, horizontal).
std::vector<RobotPlacement> PlaceRobotsAtHandles(const PayloadSpec& payload, double standoff);

// A complete built-in scene by name, e.g. "two-robots-flat-box", "one-robot-flat",
// "three-robots-flat-table", "four-robots-flat-stretcher", "eight-robots-flat-frame",
// "<n>-robots-<terrain>-box" for each terrain. Returns false (and leaves *out unchanged) for
// an unknown name.
bool MakeBuiltinScene(const std::string& name, SceneSpec* out);

}  // namespace aclm::sim_hal
