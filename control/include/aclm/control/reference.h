#pragma once
// A simple reference source that fills the plan (plan.h) until the distributed MPC is
// connected: a scripted CoM path with a trapezoidal speed profile, a trot gait with
// Raibert-neutral footholds, cubic/quartic swing profiles, the weight split evenly over the
// stance feet, and, for a team holding a payload, each robot's hand moving with the team
// and carrying its share of the payload's weight (f_ih = −m0 g / R ẑ, the wrench ON the
// robot). Not a planner: no balance feedback beyond what the WBC's base task does.
//
// Program (one robot, every robot of a team alike):
//   stand-up  rise from the initial CoM height to `stand_height` (smoothstep)
//   stand     hold
//   trot      trot in place for `trot_in_place_s`
//   walk      trot while travelling `walk_distance` along `walk_direction` at `walk_speed`
//             (accelerate and decelerate over `ramp_s`), then trot one more cycle in place
//   stand     hold until the end
// Fill() is allocation-free (called at the plan rate).

#include <Eigen/Core>
#include <array>

#include "aclm/control/plan.h"
#include "aclm/hal/types.h"

namespace aclm::control {

struct SimpleReferenceSettings {
  int nodes = 50;           // plan nodes (≤ kPlanMaxNodes)
  double node_dt = 0.01;    // s
  double stand_up_s = 1.0;  // duration of the stand-up segment
  double stand_s = 0.5;     // hold before trotting
  double trot_in_place_s = 2.0;
  double walk_distance = 2.0;   // m
  double walk_speed = 0.3;      // m/s
  double ramp_s = 1.0;          // s to reach walk_speed
  Eigen::Vector3d walk_direction{1.0, 0.0, 0.0};  // world
  double stand_height = 0.0;    // CoM height above the feet; 0 = keep the initial height
  // Trot (FACTS.md timing by default): pair LF+RH swings, double support, pair RF+LH, ...
  double swing_s = 0.4;
  double double_support_s = 0.1;
  double swing_apex = 0.10;     // m above the lift-off height
  double mass = 60.91;          // kg, combined body (for the force split)
  double gravity = 9.81;
  double payload_share = 0.0;   // N carried by this robot's hand (payload weight / R)
  bool hand_task = true;
  bool enable_trot = true;      // false: stand-up and stand only
  bool enable_walk = true;
  // Foothold feedback (Raibert / capture point) on the measured CoM, horizontal only:
  // p_td += k_v (v − v_des) + k_p (p − p_des).
  double k_v = 0.2;   // s
  double k_p = 0.1;   // –
  // Nominal stance: footholds symmetric about the CoM (mean |offset| of the initial feet),
  // so that both trot diagonals pass under the CoM.
  bool symmetric_stance = true;
};

// Where a robot starts (measured once from its kinematics before the run).
struct RobotNominal {
  Eigen::Vector3d p_com{0, 0, 0.48};
  double yaw = 0.0;
  std::array<Eigen::Vector3d, hal::kFeet> p_foot{};  // world, initial foot positions
  Eigen::Vector3d p_hand{0, 0, 0};
  Eigen::Matrix3d R_hand = Eigen::Matrix3d::Identity();
  double q_gripper = 0.0;
};

class SimpleReference {
 public:
  void Init(const SimpleReferenceSettings& settings, const RobotNominal* robots, int count) noexcept;
  // Measured state of robot i at t_now (call before Fill): CoM, its velocity and the feet.
  // Stance feet are recorded where they stand; lift-off starts from there.
  void SetMeasured(int i, double t_now, const Eigen::Vector3d& p_com, const Eigen::Vector3d& v_com,
                   const std::array<Eigen::Vector3d, hal::kFeet>& p_foot) noexcept;
  // Fills `plan` with nodes t_now + k·node_dt for every robot.
  void Fill(double t_now, std::int64_t stamp_ns, Plan* plan) const noexcept;
  // Total length of the program (end of the final stand = walk end + 1 s).
  double program_end() const noexcept { return t_end_; }
  double trot_start() const noexcept { return t_trot0_; }
  double trot_end() const noexcept { return t_trot1_; }
  double walk_start() const noexcept { return t_walk0_; }
  double walk_end() const noexcept { return t_walk1_; }
  // Commanded travel speed at t (m/s, along walk_direction).
  double Speed(double t) const noexcept;
  // Distance travelled at t (m).
  double Distance(double t) const noexcept;
  // Stance flag of foot f at t.
  bool InStance(int f, double t) const noexcept;
  const SimpleReferenceSettings& settings() const noexcept { return s_; }

 private:
  Eigen::Vector3d Com(int i, double t) const noexcept;
  Eigen::Vector3d ComVelocity(int i, double t) const noexcept;
  // Foothold of foot f for the stance that begins at t_td (world).
  Eigen::Vector3d Foothold(int i, int f, double t_td) const noexcept;
  void Foot(int i, int f, double t, double t_now, Eigen::Vector3d* p, Eigen::Vector3d* v) const noexcept;

  SimpleReferenceSettings s_;
  std::array<RobotNominal, hal::kMaxRobots> nominal_{};
  std::array<std::array<Eigen::Vector3d, hal::kFeet>, hal::kMaxRobots> offset_{};  // foot − CoM
  int robots_ = 0;
  double t_up1_ = 0, t_trot0_ = 0, t_walk0_ = 0, t_walk1_ = 0, t_trot1_ = 0, t_end_ = 0;
  double cycle_ = 1.0, cruise_s_ = 0.0, v_max_ = 0.0;
  std::array<double, hal::kMaxRobots> h0_{}, h1_{};
  // Feedback state (SetMeasured).
  std::array<bool, hal::kMaxRobots> measured_{};
  std::array<Eigen::Vector3d, hal::kMaxRobots> correction_{};  // added to future footholds
  std::array<std::array<Eigen::Vector3d, hal::kFeet>, hal::kMaxRobots> p_stance_{};
};

}  // namespace aclm::control
