#pragma once
// Plain parameter structs of the planning core (the "model" half of the model/workspace
// split). Defaults are the authors' released configuration (FACTS.md, GTLIDAR/aclm_workspace
// *_admm.info); where that configuration is silent the default is ours and docs/planning.md
// says so. The firmware's TOML loader fills these; planning/ never reads files.

#include <array>
#include <cstdint>

#include "aclm/base/team_size.h"
#include "aclm/planning/math.h"

namespace aclm::planning {

using aclm::kFeet;
using aclm::kMaxRobots;
inline constexpr double kGravity = 9.81;

// Horizon: node k covers [t_k, t_k + dt). N is a template parameter of the workspaces; dt
// is here so that the same binary can run N = 100 @ 10 ms and N = 50 @ 20 ms.
struct HorizonParams {
  double dt = 0.01;
};

// B1 + Z1 as one rigid body; r is the combined CoM (DESIGN.md "Conventions").
struct RobotParams {
  double mass = 60.91;
  Mat3 inertia_B = (Mat3() << 1.813, -0.002, -0.545, -0.002, 5.885, -0.001, -0.545, -0.001, 5.702)
                       .finished();  // about the CoM, body frame
  // Hip positions and nominal feet, body frame, relative to the CoM (LF, RF, LH, RH).
  std::array<Vec3, kFeet> hip_B{Vec3(0.3455, 0.072, 0.0), Vec3(0.3455, -0.072, 0.0),
                                Vec3(-0.3455, 0.072, 0.0), Vec3(-0.3455, -0.072, 0.0)};
  std::array<Vec3, kFeet> nominal_foot_B{Vec3(0.3455, 0.19875, -0.4877), Vec3(0.3455, -0.19875, -0.4877),
                                         Vec3(-0.3455, 0.19875, -0.4877), Vec3(-0.3455, -0.19875, -0.4877)};
  double com_height = 0.4877;  // nominal CoM height above the terrain
  Vec3 arm_base_B{0.3455, 0.0, 0.085};  // Z1 base on the trunk
  double collision_radius = 0.45;       // radius of the CBF spheres (ours)
  // CBF spheres' centres, body frame, from the CoM (planning/cbf.h); default one at the CoM.
  int collision_spheres = 1;
  std::array<Vec3, 4> collision_offset_B{Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
};

// Rigid payload; handles are constant offsets in the payload frame, handle i yawed by
// handle_yaw[i] about the payload z axis (the cargo box's second handle by π).
struct PayloadParams {
  double mass = 3.0;
  Mat3 inertia_B = 0.5 * Mat3::Identity();
  int handles = 2;
  std::array<Vec3, kMaxRobots> handle_B{Vec3(0.6, 0.0, 0.35), Vec3(-0.6, 0.0, 0.35)};
  std::array<double, kMaxRobots> handle_yaw{0.0, 3.14159265358979323846};
  double com_height = 0.8;          // nominal CoM height above the terrain
  double collision_radius = 0.5;    // radius of the CBF spheres (ours)
  int collision_spheres = 1;        // their centres, payload frame, from the CoM (planning/cbf.h)
  std::array<Vec3, 4> collision_offset_B{Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
};

// Diagonal weights (state order r, ṙ, θ, l, feet). The stage cost is
// dt·½[(x − x_ref)ᵀQ(x − x_ref) + (u − u_ref)ᵀR(u − u_ref)], the terminal cost ½ δxᵀQδx.
struct RobotWeights {
  Vec3 q_pos{500.0, 500.0, 800.0};
  Vec3 q_vel{30.0, 30.0, 50.0};
  Vec3 q_theta{300.0, 300.0, 300.0};
  Vec3 q_momentum{0.0, 0.0, 0.0};
  double q_feet = 0.0;
  double r_foot_force = 1e-3;
  double r_foot_velocity = 1.0;
  double r_handle_wrench = 50e-3;
};

struct PayloadWeights {
  Vec3 q_pos{500.0, 500.0, 800.0};
  Vec3 q_vel{30.0, 30.0, 50.0};
  // Yaw, pitch, roll. Pitch and roll 10× the authors' 300: the payload's tilt reference (the
  // plane through the ground under the robots) is what keeps every hand inside its arm's reach
  // on a slope; at 300 the plan kept half of it (−0.072 of −0.15 rad on the ramp) and the rear
  // robot's elbow straightened past its limit (docs/terrain-physics.md, cause 10).
  Vec3 q_theta{300.0, 3000.0, 3000.0};
  Vec3 q_momentum{0.0, 0.0, 0.0};
  double r_wrench = 50e-3;
};

// Barrier parameters (μ, δ) per constraint family and the constraint data.
struct ConstraintParams {
  double friction_coeff = 0.5;          // feet
  double handle_friction_coeff = 0.5;   // handles
  // ε in μ f_n − √(|f_t|² + ε²) [N]. 1 N (was 1e-3): at 1e-3 the cone's apex is a kink on
  // the scale of an SQP step, and a stance foot's lateral force near zero went round a
  // 2-cycle (±1.16 N, α alternating 1 and 0.5, no convergence in 60 iterations) once the
  // foot box below was widened; at 1 N the same problem converges in 12 iterations (30 at
  // the old box and ε). It costs 2 N of normal force at zero tangential force (μ f_n ≥ ε)
  // and under 0.01 N of tangential force at a 50 N load: docs/planning.md "Box sizes".
  double cone_smoothing = 1.0;
  BarrierParams friction{0.1, 5.0};     // foot and handle cones and positive normal forces
  Vec3 handle_torque_max{15.0, 15.0, 0.01};  // handle frame
  BarrierParams handle_torque{1e-2, 1e-3};
  // Around the nominal foot, body frame (ours). Lateral ±0.15 (was ±0.12): the stretcher's
  // and the frame's robots walk sideways, and at ±0.12 their stance feet came within 0.025 m
  // of the box's faces; the μ = 5 barrier held every robot's CoM 0.04 m behind its reference
  // and the payload 0.029 m (4 robots) behind its own. ±0.15 needs 0.30 rad of the B1's
  // ±0.75 rad hip abduction at the nominal height and is the widest box at which a left and a
  // right foot on the inner faces stay apart (2 × (0.19875 − 0.15) = 0.0975 m between centres
  // > 0.08 m of two foot spheres): docs/planning.md "Box sizes".
  Vec3 foot_box_half{0.15, 0.15, 0.12};
  BarrierParams foot_box{5.0, 1e-3};
  BarrierParams foot_placement{0.1, 1e-2};
  Vec3 arm_box_half{0.2, 0.2, 0.2};  // handle around its nominal, robot body frame (ours)
  BarrierParams arm_box{0.1, 1e-3};
  double formation_half = 0.3;  // ±x-y around the nominal offset in the payload frame
  BarrierParams formation{10.0, 0.1};
  double robot_tilt_max = 0.3;   // |pitch|, |roll|
  double payload_tilt_max = 0.2;
  BarrierParams orientation{5.0, 0.1};
  double payload_height_min = 0.6;  // above the terrain under the payload
  double payload_height_max = 1.0;
  BarrierParams payload_height{5.0, 0.1};  // (ours: the released config gives no pair)
  double cbf_alpha = 2.0;                  // h-dot + α h ≥ 0 (ours)
  BarrierParams cbf{5.0, 0.1};
  bool perceptive = false;  // foothold regions on (the paper's perceptive mode)
  bool inter_system = true;  // arm workspace box and formation on
};

// Gait (stand or the authors' trot) and swing profile.
enum class GaitType : std::int32_t { kStand = 0, kTrot = 1 };
constexpr const char* ToString(GaitType t) { return t == GaitType::kStand ? "stand" : "trot"; }

struct GaitParams {
  GaitType type = GaitType::kTrot;
  double cycle = 1.0;
  // Trot: LF+RH swing [0, 0.4), all stance [0.4, 0.5), RF+LH swing [0.5, 0.9), stance.
  double swing_duration = 0.4;
  double phase_offset = 0.0;  // seconds added to the gait clock (per robot, from config)
  double swing_clearance = 0.10;   // apex above the highest terrain along the step
  double liftoff_velocity = 0.1;
  double touchdown_velocity = -0.2;
  double swing_feedback_kz = 20.0;  // k_z of ṗ_z = v_ref + k_z (z_ref − p_z) (ours)
};

// Team geometry: robot i's nominal CoM offset and yaw in the payload frame.
struct FormationParams {
  std::array<Vec3, kMaxRobots> robot_offset_P{Vec3(1.5, 0.0, 0.0), Vec3(-1.5, 0.0, 0.0)};
  std::array<double, kMaxRobots> robot_yaw_P{3.14159265358979323846, 0.0};
};

// Commanded speeds of the reference generator.
struct ReferenceParams {
  double linear_speed = 0.3;
  double angular_speed = 0.3;
  // The reference leaves the start and arrives at the goal at rest: its progress along the
  // waypoint path accelerates over ramp_time at the start and decelerates over ramp_time at
  // the goal (constant rate; 0.6 m/s² at 0.3 m/s), and arrives ramp_time later than at the
  // constant speed. 0: the speed jumps (the MPC then trades the position error against the
  // velocity error and leaves the reference early at the goal: docs/planning.md "Reference").
  double ramp_time = 0.5;
};

// SQP settings.
struct SqpSettings {
  int max_iterations = 1;
  double step_tolerance = 1e-6;  // "converged": ‖step‖∞ below this with the step accepted
  double alpha_min = 1e-4;
  double alpha_decay = 0.5;
  double gamma_c = 1e-6;        // filter margins (OCS2 style)
  double armijo = 1e-4;
  double defect_min = 1e-6;     // below this the merit must decrease (Armijo)
  double defect_max = 1e6;      // above this a trial point is rejected
  double hessian_regularization = 1e-8;  // added to the Riccati's H diagonal
};

// ADMM settings (admm.h). Which residual the stopping rule compares with ε (DESIGN.md "Residual", issue 14).
// kBoth stops only when both are below ε. Over a horizon T = N·dt, Cauchy–Schwarz gives
// paper ≤ √(T/1 s)·root-sum-squares: for the shipped 1-s horizons kBoth is the
// root-sum-squares rule. The default is kBoth (issue 14: the claims hold under either metric);
// with it the team passes every physics scenario that the paper's rule passes, the narrow
// turn included since the 2026-12-25 code (docs/distributed-mpc.md "Residual: which rule
// stops"). kPaper is DESIGN.md's rule as the paper states it.
enum class ResidualMetric : std::int32_t {
  kPaper = 0,           // dt·Σ_k ‖s[k]‖₂ (the paper's formula)
  kRootSumSquares = 1,  // √(dt·Σ_k ‖s[k]‖₂²) (the authors' released code)
  kBoth = 2,            // the larger of the two
};
constexpr const char* ToString(ResidualMetric m) {
  switch (m) {
    case ResidualMetric::kPaper: return "paper";
    case ResidualMetric::kRootSumSquares: return "root_sum_squares";
    case ResidualMetric::kBoth: return "both";
  }
  return "?";
}
inline constexpr ResidualMetric kResidualMetrics[] = {ResidualMetric::kPaper, ResidualMetric::kRootSumSquares,
                                                      ResidualMetric::kBoth};

struct AdmmSettings {
  double rho = 1.0;
  double tolerance = 5e-3;  // ε on the residual
  ResidualMetric stopping_metric = ResidualMetric::kBoth;
  int max_iterations = 2;   // ADMM iterations per solve
  // Nodes at the horizon's end whose duals the warm-start shift leaves in place instead of
  // shifting (0: every dual shifts, the paper's warm start). The duals' tail is a boundary
  // layer that belongs to the horizon's end, not to a time (docs/distributed-mpc.md "The
  // duals' tail"). 8 nodes: the flat teams then meet ε under both metrics after one iteration.
  int dual_tail_hold = 8;
  SqpSettings sqp{};        // sqp.max_iterations SQP iterations per subproblem and ADMM iteration
};
}  // namespace aclm::planning
