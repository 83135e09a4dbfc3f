#pragma once
// Robot subproblem model (paper eq. raw_robot_dynamics): one B1 + Z1 rigid body with state
// x = [r, ṙ, θ, l, p_1..4] (24) and input u = [f_1..4, ṗ_1..4, f_h, τ_h] (30); f_h, τ_h is the
// wrench the handle exerts ON the robot (DESIGN.md "Conventions"), p_h the handle position
// from the payload's trajectory (a constant: the paper's approximated state copy).
//
// Inputs per contact mode: stance ṗ_j = 0, swing f_j = 0 (selection), swing ṗ_jz =
// v_ref + k_z (z_ref − p_jz) (affine elimination). The free inputs are ordered
// [f_h, τ_h, f_j of stance feet, ṗ_jxy of swing feet]: at most 18, 16 in a trot phase.

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "aclm/planning/gait.h"
#include "aclm/planning/math.h"
#include "aclm/planning/params.h"

namespace aclm::planning {

struct RobotDims {
  static constexpr int kNx = 24;
  static constexpr int kNuFull = 30;
  static constexpr int kNu = 18;  // free-input capacity
  // State blocks.
  static constexpr int kR = 0, kV = 3, kTheta = 6, kL = 9, kP = 12;
  // Input blocks.
  static constexpr int kF = 0, kPdot = 12, kFh = 24, kTauh = 27;
};

using RobotOcpState = Eigen::Matrix<double, RobotDims::kNx, 1>;
using RobotOcpInput = Eigen::Matrix<double, RobotDims::kNuFull, 1>;

// Which full inputs are free at a node, and where they sit in the free vector.
struct InputMap {
  int n_free = 0;
  std::array<std::int8_t, 30> free_of_full{};  // −1: fixed (selected or eliminated)
  std::array<std::int8_t, 18> full_of_free{};
};
void BuildRobotInputMap(ContactMode mode, InputMap* map);

// Continuous dynamics ẋ = F(x, u; p_h).
RobotOcpState RobotFlow(const RobotParams& p, const RobotOcpState& x, const RobotOcpInput& u, const Vec3& p_h);

// Eliminated inputs of the node: swing f = 0, stance ṗ = 0, swing ṗ_z from the profile.
struct SwingRef {
  std::array<double, kFeet> z{};
  std::array<double, kFeet> vz{};
};
void ApplyRobotElimination(ContactMode mode, const SwingRef& swing, double kz, const RobotOcpState& x_k,
                           RobotOcpInput* u);

// Linearized backward-Euler step of node k (DESIGN.md "Core math"): with the defect
// d = x_{k+1} − x_k − dt·F(x_{k+1}, u_k), the implicit linearization
// (I − dt F_x) δx_{k+1} = (I + dt F_u T_x) δx_k + dt F_u T_u δu − d is solved by its block
// structure into δx_{k+1} = A δx_k + B δu + b. B has map.n_free meaningful columns, the rest
// zero. Returns ‖d‖₁. Allocation-free.
double LinearizeRobotStep(const RobotParams& p, double dt, double kz, ContactMode mode, const InputMap& map,
                          const RobotOcpState& x_k, const RobotOcpInput& u_k, const RobotOcpState& x_k1, const Vec3& p_h_k1,
                          Eigen::Matrix<double, 24, 24>* A_out, Eigen::Matrix<double, 24, 18>* B_out,
                          Eigen::Matrix<double, 24, 1>* b_out);
// The defect alone (line search).
RobotOcpState RobotDefect(const RobotParams& p, double dt, const RobotOcpState& x_k, const RobotOcpInput& u_k,
                       const RobotOcpState& x_k1, const Vec3& p_h_k1);

}  // namespace aclm::planning
