#include "aclm/planning/gait.h"

#include <gtest/gtest.h>

namespace aclm::planning {
namespace {

TEST(Gait, TrotPhasesOfTheReleasedConfiguration) {
  GaitSchedule g{GaitParams{}};
  // LF (0) + RH (3) swing [0, 0.4), all stance [0.4, 0.5), RF + LH swing [0.5, 0.9).
  EXPECT_EQ(g.ModeAt(0.05), static_cast<ContactMode>(0b0110));
  EXPECT_EQ(g.ModeAt(0.45), kAllStance);
  EXPECT_EQ(g.ModeAt(0.55), static_cast<ContactMode>(0b1001));
  EXPECT_EQ(g.ModeAt(0.95), kAllStance);
  EXPECT_EQ(g.ModeAt(1.05), static_cast<ContactMode>(0b0110));
  const SwingPhase s = g.SwingAt(0, 1.2);
  EXPECT_TRUE(s.swing);
  EXPECT_NEAR(s.liftoff, 1.0, 1e-12);
  EXPECT_NEAR(s.touchdown, 1.4, 1e-12);
  EXPECT_FALSE(g.SwingAt(1, 1.2).swing);
  GaitParams stand;
  stand.type = GaitType::kStand;
  EXPECT_EQ(GaitSchedule(stand).ModeAt(0.3), kAllStance);
}

// Node k takes the mode of [t_k, t_k+1) with events snapped to the nearest node.
void CheckSnapping(double offset) {
  GaitParams p;
  p.phase_offset = offset;
  GaitSchedule g(p);
  const double dt = 0.01;
  for (int k = 0; k < 300; ++k) {
    const double tk = k * dt;
    const ContactMode m = g.NodeMode(tk, dt);
    // The exact event nearest to t_k: the snapped mode must equal the exact mode just after
    // the snapped event, i.e. the mode at the grid time shifted by the rounding error.
    const double shift = std::round(offset / dt) * dt - offset;  // snapping error, |·| ≤ dt/2
    EXPECT_LE(std::abs(shift), 0.5 * dt + 1e-12);
    EXPECT_EQ(m, g.ModeAt(tk + shift + 1e-9)) << "offset " << offset << " node " << k;
  }
}

TEST(Gait, NodeModesSnapEventsWithPhaseOffsets) {
  CheckSnapping(0.003);
  CheckSnapping(0.007);
  // 3 ms rounds down: node 0 is the swing of LF; 7 ms rounds up: swing is 1 node shorter at
  // the start (the swing of the previous cycle would end at t = 0.393 → node 39 is stance).
  GaitParams p3, p7;
  p3.phase_offset = 0.003;
  p7.phase_offset = 0.007;
  EXPECT_FALSE(InStance(GaitSchedule(p3).NodeMode(0.39, 0.01), 0));
  EXPECT_TRUE(InStance(GaitSchedule(p7).NodeMode(0.39, 0.01), 0));
  EXPECT_FALSE(InStance(GaitSchedule(p7).NodeMode(0.38, 0.01), 0));
}

TEST(Gait, SwingProfileBoundaryConditions) {
  SwingProfile s;
  s.t0 = 1.0;
  s.t1 = 1.4;
  s.z0 = 0.02;
  s.z1 = 0.15;
  s.z_apex = 0.25;
  double z, vz;
  s.Eval(1.0, &z, &vz);
  EXPECT_NEAR(z, 0.02, 1e-12);
  EXPECT_NEAR(vz, 0.1, 1e-12);
  s.Eval(1.2, &z, &vz);
  EXPECT_NEAR(z, 0.25, 1e-12);
  EXPECT_NEAR(vz, 0.0, 1e-12);
  s.Eval(1.4, &z, &vz);
  EXPECT_NEAR(z, 0.15, 1e-12);
  EXPECT_NEAR(vz, -0.2, 1e-12);
  // Velocity is the derivative of the height.
  for (double t = 1.01; t < 1.39; t += 0.037) {
    double za, zb, v;
    s.Eval(t - 1e-6, &za, &v);
    s.Eval(t + 1e-6, &zb, &v);
    s.Eval(t, &z, &vz);
    EXPECT_NEAR((zb - za) / 2e-6, vz, 1e-6);
  }
}

}  // namespace
}  // namespace aclm::planning
