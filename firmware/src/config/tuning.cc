#include "aclm/firmware/config/tuning.h"

#include <charconv>
#include <cstdio>
#include <string_view>

#include "aclm/firmware/config/config.h"

namespace aclm::firmware {
namespace {

using Slot = double* (*)(ScenarioConfig&);

TuningKey Num(const char* table, const char* key, double min, double max, const char* unit, const char* meaning,
              Slot slot) {
  return {table, key, TuningKind::kNumber, min, max, unit, meaning, slot};
}
TuningKey Vec(const char* table, const char* key, double min, double max, const char* unit, const char* meaning,
              Slot slot) {
  return {table, key, TuningKind::kVector3, min, max, unit, meaning, slot};
}
TuningKey Int(const char* table, const char* key, int min, int max, const char* meaning, int* (*slot)(ScenarioConfig&)) {
  TuningKey k{table, key, TuningKind::kInteger, static_cast<double>(min), static_cast<double>(max), "", meaning};
  k.integer = slot;
  return k;
}
TuningKey Flag(const char* table, const char* key, const char* meaning, bool* (*slot)(ScenarioConfig&)) {
  TuningKey k{table, key, TuningKind::kBool, 0, 1, "", meaning};
  k.flag = slot;
  return k;
}

std::vector<TuningKey> MakeKeys() {
  using S = ScenarioConfig;
  std::vector<TuningKey> k;
  // [weights.robot]: planning::RobotWeights (diagonal Q and R of the robot subproblems).
  const char* wr = "weights.robot";
  k.push_back(Vec(wr, "q_pos", 0, 1e6, "1/m²", "Q of the CoM position (x, y, z)",
                  [](S& s) { return s.tuning.robot_weights.q_pos.data(); }));
  k.push_back(Vec(wr, "q_vel", 0, 1e6, "s²/m²", "Q of the CoM velocity",
                  [](S& s) { return s.tuning.robot_weights.q_vel.data(); }));
  k.push_back(Vec(wr, "q_theta", 0, 1e6, "1/rad²", "Q of the trunk yaw, pitch, roll",
                  [](S& s) { return s.tuning.robot_weights.q_theta.data(); }));
  k.push_back(Vec(wr, "q_momentum", 0, 1e6, "s²/(kg·m²)²", "Q of the angular momentum about the CoM",
                  [](S& s) { return s.tuning.robot_weights.q_momentum.data(); }));
  k.push_back(Num(wr, "q_feet", 0, 1e6, "1/m²", "Q of the foot positions (every axis)",
                  [](S& s) { return &s.tuning.robot_weights.q_feet; }));
  k.push_back(Num(wr, "r_foot_force", 1e-9, 1e6, "1/N²", "R of the foot forces",
                  [](S& s) { return &s.tuning.robot_weights.r_foot_force; }));
  k.push_back(Num(wr, "r_foot_velocity", 1e-9, 1e6, "s²/m²", "R of the foot velocities",
                  [](S& s) { return &s.tuning.robot_weights.r_foot_velocity; }));
  k.push_back(Num(wr, "r_handle_wrench", 1e-9, 1e6, "1/N², 1/(N·m)²", "R of the handle wrench f_ih, τ_ih",
                  [](S& s) { return &s.tuning.robot_weights.r_handle_wrench; }));
  // [weights.payload]: planning::PayloadWeights.
  const char* wp = "weights.payload";
  k.push_back(Vec(wp, "q_pos", 0, 1e6, "1/m²", "Q of the payload CoM position",
                  [](S& s) { return s.tuning.payload_weights.q_pos.data(); }));
  k.push_back(Vec(wp, "q_vel", 0, 1e6, "s²/m²", "Q of the payload CoM velocity",
                  [](S& s) { return s.tuning.payload_weights.q_vel.data(); }));
  k.push_back(Vec(wp, "q_theta", 0, 1e6, "1/rad²",
                  "Q of the payload yaw, pitch, roll (pitch, roll 10× the authors': docs/planning.md)",
                  [](S& s) { return s.tuning.payload_weights.q_theta.data(); }));
  k.push_back(Vec(wp, "q_momentum", 0, 1e6, "s²/(kg·m²)²", "Q of the payload angular momentum",
                  [](S& s) { return s.tuning.payload_weights.q_momentum.data(); }));
  k.push_back(Num(wp, "r_wrench", 1e-9, 1e6, "1/N², 1/(N·m)²", "R of the wrenches on the payload f̄_ih, τ̄_ih",
                  [](S& s) { return &s.tuning.payload_weights.r_wrench; }));
  // [barrier] and [barrier.<family>]: planning::ConstraintParams. μ scales the barrier, δ is
  // where the log turns quadratic (DESIGN.md "Inequalities").
  const double mu_min = 1e-6, mu_max = 1e4, delta_min = 1e-6, delta_max = 100;
  k.push_back(Flag("barrier", "inter_system", "arm workspace box and formation barriers on",
                   [](S& s) { return &s.tuning.constraints.inter_system; }));
  const char* bf = "barrier.friction";
  k.push_back(Num(bf, "mu", mu_min, mu_max, "", "μ of the foot and handle friction cones and normal forces",
                  [](S& s) { return &s.tuning.constraints.friction.mu; }));
  k.push_back(Num(bf, "delta", delta_min, delta_max, "N", "δ of the friction cones",
                  [](S& s) { return &s.tuning.constraints.friction.delta; }));
  k.push_back(Num(bf, "handle_friction_coeff", 0.05, 2.0, "", "friction coefficient of the handle cones",
                  [](S& s) { return &s.tuning.constraints.handle_friction_coeff; }));
  k.push_back(Num(bf, "cone_smoothing", 1e-9, 10.0, "N", "ε in friction_coeff·f_n − √(|f_t|² + ε²)",
                  [](S& s) { return &s.tuning.constraints.cone_smoothing; }));
  const char* bt = "barrier.handle_torque";
  k.push_back(Num(bt, "mu", mu_min, mu_max, "", "μ of the handle torque box",
                  [](S& s) { return &s.tuning.constraints.handle_torque.mu; }));
  k.push_back(Num(bt, "delta", delta_min, delta_max, "N·m", "δ of the handle torque box",
                  [](S& s) { return &s.tuning.constraints.handle_torque.delta; }));
  k.push_back(Vec(bt, "max", 1e-4, 1e3, "N·m", "handle torque box half-widths, handle frame",
                  [](S& s) { return s.tuning.constraints.handle_torque_max.data(); }));
  const char* bb = "barrier.foot_box";
  k.push_back(Num(bb, "mu", mu_min, mu_max, "", "μ of the foot box around the nominal foot",
                  [](S& s) { return &s.tuning.constraints.foot_box.mu; }));
  k.push_back(Num(bb, "delta", delta_min, delta_max, "m", "δ of the foot box",
                  [](S& s) { return &s.tuning.constraints.foot_box.delta; }));
  k.push_back(Vec(bb, "half", 0.01, 1.0, "m", "foot box half-widths, body frame",
                  [](S& s) { return s.tuning.constraints.foot_box_half.data(); }));
  const char* bp = "barrier.foot_placement";
  k.push_back(Num(bp, "mu", mu_min, mu_max, "", "μ of the foothold regions (perceptive terrains)",
                  [](S& s) { return &s.tuning.constraints.foot_placement.mu; }));
  k.push_back(Num(bp, "delta", delta_min, delta_max, "m", "δ of the foothold regions",
                  [](S& s) { return &s.tuning.constraints.foot_placement.delta; }));
  const char* ba = "barrier.arm_box";
  k.push_back(Num(ba, "mu", mu_min, mu_max, "", "μ of the arm workspace box",
                  [](S& s) { return &s.tuning.constraints.arm_box.mu; }));
  k.push_back(Num(ba, "delta", delta_min, delta_max, "m", "δ of the arm workspace box",
                  [](S& s) { return &s.tuning.constraints.arm_box.delta; }));
  k.push_back(Vec(ba, "half", 0.01, 2.0, "m", "handle box half-widths around its nominal, robot body frame",
                  [](S& s) { return s.tuning.constraints.arm_box_half.data(); }));
  const char* bm = "barrier.formation";
  k.push_back(Num(bm, "mu", mu_min, mu_max, "", "μ of the formation box",
                  [](S& s) { return &s.tuning.constraints.formation.mu; }));
  k.push_back(Num(bm, "delta", delta_min, delta_max, "m", "δ of the formation box",
                  [](S& s) { return &s.tuning.constraints.formation.delta; }));
  k.push_back(Num(bm, "half", 0.01, 5.0, "m", "± x-y around the nominal robot offset, payload frame",
                  [](S& s) { return &s.tuning.constraints.formation_half; }));
  const char* bo = "barrier.orientation";
  k.push_back(Num(bo, "mu", mu_min, mu_max, "", "μ of the tilt limits",
                  [](S& s) { return &s.tuning.constraints.orientation.mu; }));
  k.push_back(Num(bo, "delta", delta_min, delta_max, "rad", "δ of the tilt limits",
                  [](S& s) { return &s.tuning.constraints.orientation.delta; }));
  k.push_back(Num(bo, "robot_tilt_max", 0.01, 1.5, "rad", "robot \\|pitch\\|, \\|roll\\| limit",
                  [](S& s) { return &s.tuning.constraints.robot_tilt_max; }));
  k.push_back(Num(bo, "payload_tilt_max", 0.01, 1.5, "rad", "payload \\|pitch\\|, \\|roll\\| limit",
                  [](S& s) { return &s.tuning.constraints.payload_tilt_max; }));
  const char* bh = "barrier.payload_height";
  k.push_back(Num(bh, "mu", mu_min, mu_max, "", "μ of the payload height band",
                  [](S& s) { return &s.tuning.constraints.payload_height.mu; }));
  k.push_back(Num(bh, "delta", delta_min, delta_max, "m", "δ of the payload height band",
                  [](S& s) { return &s.tuning.constraints.payload_height.delta; }));
  k.push_back(Num(bh, "min", 0.0, 5.0, "m", "payload CoM height above the terrain, lower bound (< max)",
                  [](S& s) { return &s.tuning.constraints.payload_height_min; }));
  k.push_back(Num(bh, "max", 0.0, 5.0, "m", "payload CoM height above the terrain, upper bound",
                  [](S& s) { return &s.tuning.constraints.payload_height_max; }));
  const char* bc = "barrier.cbf";
  k.push_back(Num(bc, "mu", mu_min, mu_max, "", "μ of the CBF obstacle constraints",
                  [](S& s) { return &s.tuning.constraints.cbf.mu; }));
  k.push_back(Num(bc, "delta", delta_min, delta_max, "m/s", "δ of the CBF obstacle constraints",
                  [](S& s) { return &s.tuning.constraints.cbf.delta; }));
  k.push_back(Num(bc, "alpha", 0.01, 100.0, "1/s", "α of ∇h·f(x, u) + α h(x) ≥ 0",
                  [](S& s) { return &s.tuning.constraints.cbf_alpha; }));
  // [wbc]: control::WbcSettings (docs/wbc.md).
  const char* w = "wbc";
  k.push_back(Num(w, "friction_coeff", 0.05, 2.0, "", "the WBC's stance friction pyramid (per axis); the planner's is the robot and terrain files' friction_coeff",
                  [](S& s) { return &s.tuning.wbc.friction_coeff; }));
  k.push_back(Num(w, "fz_min", 0.0, 1000.0, "N", "stance normal force lower bound (< fz_max)",
                  [](S& s) { return &s.tuning.wbc.fz_min; }));
  k.push_back(Num(w, "fz_max", 1.0, 1e4, "N", "stance normal force upper bound",
                  [](S& s) { return &s.tuning.wbc.fz_max; }));
  k.push_back(Num(w, "hand_force_max", 0.0, 2000.0, "N", "hand wrench box, force per axis",
                  [](S& s) { return &s.tuning.wbc.hand_force_max; }));
  k.push_back(Num(w, "hand_torque_max", 0.0, 500.0, "N·m", "hand wrench box, torque per axis",
                  [](S& s) { return &s.tuning.wbc.hand_torque_max; }));
  const double kp_task = 1e4, kd_task = 1e3;
  k.push_back(Num(w, "kp_base_pos", 0, kp_task, "1/s²", "task PD: base position",
                  [](S& s) { return &s.tuning.wbc.kp_base_pos; }));
  k.push_back(Num(w, "kd_base_pos", 0, kd_task, "1/s", "", [](S& s) { return &s.tuning.wbc.kd_base_pos; }));
  k.push_back(Num(w, "kp_base_rot", 0, kp_task, "1/s²", "task PD: base orientation",
                  [](S& s) { return &s.tuning.wbc.kp_base_rot; }));
  k.push_back(Num(w, "kd_base_rot", 0, kd_task, "1/s", "", [](S& s) { return &s.tuning.wbc.kd_base_rot; }));
  k.push_back(Num(w, "kp_swing", 0, kp_task, "1/s²", "task PD: swing feet",
                  [](S& s) { return &s.tuning.wbc.kp_swing; }));
  k.push_back(Num(w, "kd_swing", 0, kd_task, "1/s", "", [](S& s) { return &s.tuning.wbc.kd_swing; }));
  k.push_back(Num(w, "kp_hand", 0, kp_task, "1/s²", "task PD: hand pose",
                  [](S& s) { return &s.tuning.wbc.kp_hand; }));
  k.push_back(Num(w, "kd_hand", 0, kd_task, "1/s", "", [](S& s) { return &s.tuning.wbc.kd_hand; }));
  k.push_back(Num(w, "kp_gripper", 0, kp_task, "1/s²", "task PD: gripper",
                  [](S& s) { return &s.tuning.wbc.kp_gripper; }));
  k.push_back(Num(w, "kd_gripper", 0, kd_task, "1/s", "", [](S& s) { return &s.tuning.wbc.kd_gripper; }));
  k.push_back(Num(w, "w_force", 0, 1e3, "1/N", "level 3 weight of the force error",
                  [](S& s) { return &s.tuning.wbc.w_force; }));
  k.push_back(Num(w, "w_qdd", 0, 1e3, "s²/rad", "level 3 weight of the accelerations",
                  [](S& s) { return &s.tuning.wbc.w_qdd; }));
  k.push_back(Num(w, "kp_arm_posture", 0, kp_task, "1/s²", "arm posture in the hand pose's null space",
                  [](S& s) { return &s.tuning.wbc.kp_arm_posture; }));
  k.push_back(Num(w, "kd_arm_posture", 0, kd_task, "1/s", "",
                  [](S& s) { return &s.tuning.wbc.kd_arm_posture; }));
  // Joint PD of the motor drivers: the CAN codec's kp/kd ranges (config/can).
  k.push_back(Num(w, "kp_leg", 0, 500, "N·m/rad", "joint PD around the IK references: legs",
                  [](S& s) { return &s.tuning.wbc.kp_leg; }));
  k.push_back(Num(w, "kd_leg", 0, 10, "N·m·s/rad", "", [](S& s) { return &s.tuning.wbc.kd_leg; }));
  k.push_back(Num(w, "kp_arm", 0, 500, "N·m/rad", "joint PD: arm", [](S& s) { return &s.tuning.wbc.kp_arm; }));
  k.push_back(Num(w, "kd_arm", 0, 10, "N·m·s/rad", "", [](S& s) { return &s.tuning.wbc.kd_arm; }));
  k.push_back(Num(w, "kp_gripper_joint", 0, 500, "N·m/rad", "joint PD: gripper",
                  [](S& s) { return &s.tuning.wbc.kp_gripper_joint; }));
  k.push_back(Num(w, "kd_gripper_joint", 0, 10, "N·m·s/rad", "",
                  [](S& s) { return &s.tuning.wbc.kd_gripper_joint; }));
  k.push_back(Num(w, "ik_max_step", 1e-4, 1.0, "rad", "IK step limit per joint per cycle",
                  [](S& s) { return &s.tuning.wbc.ik_max_step; }));
  k.push_back(Num(w, "ik_damping", 0, 1.0, "", "damped least squares of the arm IK",
                  [](S& s) { return &s.tuning.wbc.ik_damping; }));
  k.push_back(Num(w, "ik_posture_weight", 0, 1.0, "", "arm posture weight in the arm IK",
                  [](S& s) { return &s.tuning.wbc.ik_posture_weight; }));
  k.push_back(Num(w, "joint_limit_horizon", 0.01, 1.0, "s", "horizon of the joint position limits' acceleration bounds",
                  [](S& s) { return &s.tuning.wbc.joint_limit_horizon; }));
  k.push_back(Num(w, "residual_tolerance", 1e-15, 1e-2, "", "relative equation-of-motion residual accepted",
                  [](S& s) { return &s.tuning.wbc.residual_tolerance; }));
  // [wbc.hqp]: control::HqpSettings of the WBC's solver.
  const char* h = "wbc.hqp";
  k.push_back(Int(h, "max_iterations", 1, 10000, "active-set iterations over all levels",
                  [](S& s) { return &s.tuning.wbc.hqp.max_iterations; }));
  k.push_back(Num(h, "regularization", 0, 1e-2, "", "ε relative to the largest diagonal of a level's Hessian",
                  [](S& s) { return &s.tuning.wbc.hqp.regularization; }));
  k.push_back(Int(h, "refinements", 0, 10, "proximal passes removing ε's bias",
                  [](S& s) { return &s.tuning.wbc.hqp.refinements; }));
  k.push_back(Num(h, "rank_tolerance", 1e-15, 1e-3, "", "relative: a row is dependent below this residual",
                  [](S& s) { return &s.tuning.wbc.hqp.rank_tolerance; }));
  k.push_back(Num(h, "feasibility_tolerance", 1e-15, 1e-3, "", "absolute, on a hard row's bound",
                  [](S& s) { return &s.tuning.wbc.hqp.feasibility_tolerance; }));
  k.push_back(Num(h, "multiplier_tolerance", 1e-15, 1e-3, "", "relative to the gradient scale",
                  [](S& s) { return &s.tuning.wbc.hqp.multiplier_tolerance; }));
  k.push_back(Flag(h, "warm_start", "start from the previous cycle's working set",
                   [](S& s) { return &s.tuning.wbc.hqp.warm_start; }));
  // The second round's shortcuts (docs/wbc.md "HQP speed"), each back to the null-space
  // active-set path when false: for comparing the two in closed loop.
  k.push_back(Flag(h, "update_factors", "update the working set's QR when a row joins (false: refactorise)",
                   [](S& s) { return &s.tuning.wbc.hqp.update_factors; }));
  k.push_back(Flag(h, "range_space", "solve a level without hard rows in the range space of its rows",
                   [](S& s) { return &s.tuning.wbc.hqp.range_space; }));
  k.push_back(Flag(h, "one_dimensional", "closed form for a level with one free dimension and no soft rows",
                   [](S& s) { return &s.tuning.wbc.hqp.one_dimensional; }));
  k.push_back(Flag(h, "compact_wy", "keep level 0's null space in compact WY form",
                   [](S& s) { return &s.tuning.wbc.hqp.compact_wy; }));
  // [gait] (its `type` is read by the scenario parser): planning::GaitParams, for the planner
  // and the WBC's reference.
  const char* g = "gait";
  k.push_back(Num(g, "cycle", 0.2, 5.0, "s", "trot cycle", [](S& s) { return &s.gait.cycle; }));
  k.push_back(Num(g, "swing", 0.05, 2.5, "s", "swing of one diagonal pair; 2·swing < cycle",
                  [](S& s) { return &s.gait.swing_duration; }));
  k.push_back(Num(g, "phase_offset", -5.0, 5.0, "s", "added to the gait clock",
                  [](S& s) { return &s.gait.phase_offset; }));
  k.push_back(Num(g, "swing_apex", 0.0, 0.5, "m", "clearance above the highest terrain under the swing",
                  [](S& s) { return &s.gait.swing_clearance; }));
  k.push_back(Num(g, "liftoff_velocity", 0.0, 2.0, "m/s", "swing foot vertical velocity at liftoff",
                  [](S& s) { return &s.gait.liftoff_velocity; }));
  k.push_back(Num(g, "touchdown_velocity", -2.0, 0.0, "m/s", "swing foot vertical velocity at touchdown",
                  [](S& s) { return &s.gait.touchdown_velocity; }));
  k.push_back(Num(g, "swing_feedback_kz", 0.0, 1000.0, "1/s", "k_z of ṗ_z = v_ref + k_z (z_ref − p_z)",
                  [](S& s) { return &s.gait.swing_feedback_kz; }));
  return k;
}

std::string RangeText(const TuningKey& k) {
  if (k.kind == TuningKind::kBool) return "true, false";
  if (k.kind == TuningKind::kInteger) {
    return std::to_string(static_cast<long long>(k.min)) + " … " + std::to_string(static_cast<long long>(k.max));
  }
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%g … %g", k.min, k.max);  // as the loader's messages write ranges
  const std::string r = buf;
  return k.kind == TuningKind::kVector3 ? "3 × " + r : r;
}

std::string ValueText(const TuningKey& k, ScenarioConfig& s) {
  switch (k.kind) {
    case TuningKind::kNumber: return TomlNumber(*k.number(s));
    case TuningKind::kVector3: {
      const double* v = k.number(s);
      return "[" + TomlNumber(v[0]) + ", " + TomlNumber(v[1]) + ", " + TomlNumber(v[2]) + "]";
    }
    case TuningKind::kInteger: return std::to_string(*k.integer(s));
    case TuningKind::kBool: return *k.flag(s) ? "true" : "false";
  }
  return "";
}

// Cross-checks between keys of one table, located at the second key.
void CheckTable(const TomlTable& t, const std::string& path, const ScenarioConfig& s) {
  if (path == "wbc" && !(s.tuning.wbc.fz_min < s.tuning.wbc.fz_max)) {
    t.Fail("fz_max", "fz_min " + TomlNumber(s.tuning.wbc.fz_min) + " N must be below fz_max " +
                         TomlNumber(s.tuning.wbc.fz_max) + " N");
  }
  if (path == "barrier.payload_height" &&
      !(s.tuning.constraints.payload_height_min < s.tuning.constraints.payload_height_max)) {
    t.Fail("max", "min " + TomlNumber(s.tuning.constraints.payload_height_min) + " m must be below max " +
                      TomlNumber(s.tuning.constraints.payload_height_max) + " m");
  }
  if (path == "gait" && 2 * s.gait.swing_duration >= s.gait.cycle) t.Fail("swing", "two swing phases must fit in one cycle");
}

}  // namespace

const std::vector<TuningKey>& TuningKeys() {
  static const std::vector<TuningKey> keys = MakeKeys();
  return keys;
}

void ReadTuningTable(TomlTable& t, const std::string& path, ScenarioConfig* s) {
  std::vector<std::string> children;
  for (const TuningKey& k : TuningKeys()) {
    const std::string_view table = k.table;
    if (table == path) {
      switch (k.kind) {
        case TuningKind::kNumber: {
          double* v = k.number(*s);
          *v = t.Number(k.key, k.min, k.max, *v);
          break;
        }
        case TuningKind::kVector3: {
          double* v = k.number(*s);
          const std::array<double, 3> r = t.Vector<3>(k.key, k.min, k.max, {v[0], v[1], v[2]});
          for (int i = 0; i < 3; ++i) v[i] = r[static_cast<std::size_t>(i)];
          break;
        }
        case TuningKind::kInteger: {
          int* v = k.integer(*s);
          *v = static_cast<int>(t.Integer(k.key, static_cast<std::int64_t>(k.min), static_cast<std::int64_t>(k.max), *v));
          break;
        }
        case TuningKind::kBool: {
          bool* v = k.flag(*s);
          *v = t.Bool(k.key, *v);
          break;
        }
      }
    } else if (table.size() > path.size() + 1 && table.substr(0, path.size()) == path && table[path.size()] == '.') {
      std::string child(table.substr(path.size() + 1));
      child = child.substr(0, child.find('.'));
      if (children.empty() || children.back() != child) children.push_back(child);
    }
  }
  for (const std::string& c : children) {
    if (!t.Has(c)) {
      t.Allow(c);
      continue;
    }
    TomlTable sub = t.Table(c);
    ReadTuningTable(sub, path + "." + c, s);
    sub.Finish();
  }
  CheckTable(t, path, *s);
}

std::string WriteTuningKeys(const std::string& path, const ScenarioConfig& s) {
  ScenarioConfig copy = s;  // the slots take a mutable config; printing never changes it
  std::string out;
  for (const TuningKey& k : TuningKeys()) {
    if (path == k.table) out += std::string(k.key) + " = " + ValueText(k, copy) + "\n";
  }
  return out;
}

std::string TuningKeysMarkdown() {
  ScenarioConfig defaults;
  std::string out = "| key | unit | range | default | meaning |\n| --- | --- | --- | --- | --- |\n";
  for (const TuningKey& k : TuningKeys()) {
    out += "| `" + std::string(k.table) + "." + k.key + "` | " + k.unit + " | " + RangeText(k) + " | " +
           ValueText(k, defaults) + " | " + k.meaning + " |\n";
  }
  return out;
}

std::string TomlNumber(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  std::string s(buf, r.ptr);
  if (s.find_first_of(".en") == std::string::npos) s += ".0";  // "500" → "500.0" (a TOML float)
  return s;
}

}  // namespace aclm::firmware
