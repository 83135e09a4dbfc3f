#include "aclm/planning/kinematic_sim.h"

#include <algorithm>
#include <cmath>

namespace aclm::planning {

using D = RobotDims;

KinematicSim::KinematicSim(const TeamGeometry& team, const Terrain* terrain, const GaitParams& gait,
                           const WaypointReference& ref, const Settings& settings)
    : team_(team), terrain_(terrain), gait_(gait), ref_(ref), st_(settings) {
  st_.step = std::clamp(st_.step, 1e-5, 1e-3);
  ResetToReference(0.0);
}

void KinematicSim::ResetToReference(double t) {
  t_ = t;
  PayloadReferenceAt(team_, ref_, *terrain_, t, &x0_);
  for (int i = 0; i < team_.robots; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    RobotReferenceAt(team_, i, ref_, *terrain_, t, &x_[ui]);
    mode_[ui] = gait_.ModeAt(t);
    RobotGravityInput(team_, mode_[ui], &held_[ui]);
    applied_[ui] = held_[ui];
  }
}

void KinematicSim::Advance(double duration) {
  if (!(duration > 0.0)) return;
  const int steps = std::max(1, static_cast<int>(std::ceil(duration / st_.step - 1e-9)));
  const double h = duration / steps;
  for (int s = 0; s < steps; ++s) StepOnce(h);
}

void KinematicSim::StepOnce(double h) {
  const PayloadParams& pp = team_.payload;
  PayloadInput<kMaxRobots> u0 = PayloadInput<kMaxRobots>::Zero();  // unused handles carry nothing
  for (int i = 0; i < team_.robots; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    RobotOcpState& x = x_[ui];
    // The node context of [t, t + h): contact mode and the swing profile's sample.
    FillRobotContexts(team_, i, gait_, *terrain_, ref_, st_.perceptive, t_, h, 0, &x0_, scratch_.data());
    const RobotNodeContext& c = scratch_[0];
    mode_[ui] = c.mode;
    RobotOcpInput u = held_[ui];
    ApplyRobotElimination(c.mode, c.swing, gait_.params().swing_feedback_kz, x, &u);
    applied_[ui] = u;
    const Vec3 p_h = HandlePosition(pp, x0_, i);
    const RobotOcpState dx = RobotFlow(team_.robot, x, u, p_h);
    // The same wrench, opposite, on the payload at its handle.
    u0.segment<6>(6 * i) = -u.segment<6>(D::kFh);
    x += h * dx;
  }
  x0_ += h * PayloadFlow<kMaxRobots>(pp, x0_, u0);
  t_ += h;
}

}  // namespace aclm::planning
