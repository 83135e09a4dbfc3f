#pragma once
// The kinematic (non-physical) simulator of the paper's scalability experiments: the exact
// coupled payload and robot single-rigid-body dynamics integrated with small explicit steps
// (≤ 1 ms), the MPC's first input held until the next plan arrives, feet moved by their
// commanded velocities. Contacts follow the gait clock: a swing foot carries no force and
// follows its commanded x-y velocity and the swing profile's vertical feedback law (the
// planner's elimination, DESIGN.md "Conventions"); a stance foot is fixed. Non-physical on
// purpose (as the paper's): a foot touches down where its commanded motion put it — the
// swing profile ends at the planned foothold's height — with no ground contact model. The handle wrench acts on the robot (u_h) and, opposite, on the
// payload: the coupling is exact, there are no copies. Deterministic; allocation-free after
// construction.

#include <array>

#include "aclm/planning/reference.h"

namespace aclm::planning {

class KinematicSim {
 public:
  struct Settings {
    double step = 1e-3;  // integration step [s], ≤ 1 ms
    bool perceptive = false;  // swing profiles end on the foothold regions (as the planner's)
  };

  KinematicSim(const TeamGeometry& team, const Terrain* terrain, const GaitParams& gait,
               const WaypointReference& ref, const Settings& settings);

  // Every state at the references of time t (robots standing at their formation poses,
  // feet on the terrain), gravity-sharing inputs applied.
  void ResetToReference(double t);

  // The input held from now on (full robot input, u_h ON robot i).
  void HoldInput(int i, const RobotOcpInput& u) { held_[static_cast<std::size_t>(i)] = u; }
  // Integrates to time t + duration in steps ≤ settings.step.
  void Advance(double duration);

  double time() const { return t_; }
  int robots() const { return team_.robots; }
  const PayloadState& payload() const { return x0_; }
  const RobotOcpState& robot(int i) const { return x_[static_cast<std::size_t>(i)]; }
  RobotOcpState& mutable_robot(int i) { return x_[static_cast<std::size_t>(i)]; }
  PayloadState& mutable_payload() { return x0_; }
  // The input actually applied in the last step (mode selection applied).
  const RobotOcpInput& applied(int i) const { return applied_[static_cast<std::size_t>(i)]; }
  ContactMode contact(int i) const { return mode_[static_cast<std::size_t>(i)]; }
  const TeamGeometry& team() const { return team_; }

 private:
  void StepOnce(double h);
  TeamGeometry team_;
  const Terrain* terrain_;
  GaitSchedule gait_;
  WaypointReference ref_;
  Settings st_;
  double t_ = 0.0;
  PayloadState x0_ = PayloadState::Zero();
  std::array<RobotOcpState, kMaxRobots> x_{};
  std::array<RobotOcpInput, kMaxRobots> held_{};
  std::array<RobotOcpInput, kMaxRobots> applied_{};
  std::array<ContactMode, kMaxRobots> mode_{};
  std::array<RobotNodeContext, 1> scratch_{};
};

}  // namespace aclm::planning
