// The waypoint reference's time parameterization: constant speed between waypoints, and the
// speed ramps of ReferenceParams::ramp_time that make it leave and arrive at rest.
#include <gtest/gtest.h>

#include <cmath>

#include "aclm/planning/reference.h"

namespace aclm::planning {
namespace {

WaypointReference Straight(double length, double t_start, double ramp) {
  PayloadPose wp[2];
  wp[1].position = Vec3(length, 0.0, 0.0);
  ReferenceParams p;
  p.linear_speed = 0.3;
  p.ramp_time = ramp;
  WaypointReference ref;
  EXPECT_TRUE(ref.Set(wp, 2, t_start, p));
  return ref;
}

double SpeedAt(const WaypointReference& ref, double t) {
  PayloadPose pose;
  Vec3 v;
  double w;
  ref.Eval(t, &pose, &v, &w);
  return v.x();
}

double XAt(const WaypointReference& ref, double t) {
  PayloadPose pose;
  Vec3 v;
  double w;
  ref.Eval(t, &pose, &v, &w);
  return pose.position.x();
}

TEST(Reference, WithoutRampTheSpeedJumps) {
  const WaypointReference ref = Straight(3.0, 1.0, 0.0);
  EXPECT_DOUBLE_EQ(ref.end_time(), 11.0);
  EXPECT_NEAR(SpeedAt(ref, 1.001), 0.3, 1e-12);
  EXPECT_NEAR(XAt(ref, 6.0), 1.5, 1e-12);
  EXPECT_NEAR(SpeedAt(ref, 10.999), 0.3, 1e-12);
  EXPECT_EQ(SpeedAt(ref, 11.001), 0.0);
}

TEST(Reference, RampedReferenceLeavesAndArrivesAtRestWithBoundedAcceleration) {
  const double t0 = 1.0, tr = 0.5;
  const WaypointReference ref = Straight(3.0, t0, tr);
  // Arrives ramp_time later than at constant speed (half a ramp lost at each end).
  EXPECT_DOUBLE_EQ(ref.end_time(), t0 + 10.0 + tr);
  EXPECT_EQ(SpeedAt(ref, t0), 0.0);
  EXPECT_NEAR(SpeedAt(ref, t0 + tr / 2), 0.15, 1e-12);
  EXPECT_NEAR(SpeedAt(ref, t0 + 5.0), 0.3, 1e-12);
  EXPECT_NEAR(SpeedAt(ref, ref.end_time() - tr / 2), 0.15, 1e-12);
  EXPECT_EQ(SpeedAt(ref, ref.end_time()), 0.0);
  EXPECT_NEAR(XAt(ref, ref.end_time()), 3.0, 1e-12);
  EXPECT_NEAR(XAt(ref, ref.end_time() + 5.0), 3.0, 1e-12);
  // Velocity continuous with |a| ≤ speed / ramp_time, and the derivative of the position.
  const double h = 1e-3;
  double a_max = 0.0, dx_err = 0.0;
  for (double t = t0 - 0.1; t < ref.end_time() + 0.1; t += h) {
    a_max = std::max(a_max, std::abs(SpeedAt(ref, t + h) - SpeedAt(ref, t)) / h);
    const double dxdt = (XAt(ref, t + h / 2) - XAt(ref, t - h / 2)) / h;
    dx_err = std::max(dx_err, std::abs(dxdt - SpeedAt(ref, t)));
  }
  EXPECT_LE(a_max, 0.3 / tr + 1e-6);
  EXPECT_GT(a_max, 0.3 / tr - 1e-3);
  // The central difference is exact on the quadratic pieces; where the acceleration steps
  // (0 ↔ speed/ramp at the ramps' ends) its error is at most a·h/8 = 7.5e-5.
  EXPECT_LT(dx_err, 0.3 / tr * h / 8 + 1e-9);
}

TEST(Reference, RampIsCappedByAShortPathsDuration) {
  // 0.09 m at 0.3 m/s: 0.3 s, shorter than the 0.5 s ramp; the speed rises for 0.3 s and
  // falls for 0.3 s, peaking at 0.3 m/s.
  const WaypointReference ref = Straight(0.09, 0.0, 0.5);
  EXPECT_NEAR(ref.end_time(), 0.6, 1e-12);
  EXPECT_NEAR(SpeedAt(ref, 0.3), 0.3, 1e-9);
  EXPECT_NEAR(XAt(ref, 0.6), 0.09, 1e-12);
  EXPECT_EQ(SpeedAt(ref, 0.6), 0.0);
}

TEST(Reference, RampScalesTheYawRateAlongAMultiWaypointPath) {
  PayloadPose wp[3];
  wp[1].position = Vec3(1.5, 0.0, 0.0);
  wp[2].position = Vec3(1.5, 0.0, 0.0);
  wp[2].yaw = 0.9;  // a turn in place: 3 s at 0.3 rad/s
  ReferenceParams p;
  p.ramp_time = 0.5;
  WaypointReference ref;
  ASSERT_TRUE(ref.Set(wp, 3, 0.0, p));
  EXPECT_NEAR(ref.end_time(), 5.0 + 3.0 + 0.5, 1e-12);
  PayloadPose pose;
  Vec3 v;
  double w;
  ref.Eval(6.5, &pose, &v, &w);  // in the turn, before the end ramp
  EXPECT_NEAR(w, 0.3, 1e-12);
  EXPECT_NEAR(v.norm(), 0.0, 1e-12);
  ref.Eval(ref.end_time() - 0.25, &pose, &v, &w);
  EXPECT_NEAR(w, 0.15, 1e-12);
  ref.Eval(ref.end_time(), &pose, &v, &w);
  EXPECT_NEAR(pose.yaw, 0.9, 1e-12);
  EXPECT_EQ(w, 0.0);
}

// The governor: a payload on schedule leaves the reference alone; a payload held at the
// start lets it run 2L ahead and no further; a payload that catches up starts it again;
// sideways deviation is not lag; L = 0 is off.
TEST(ReferenceGovernor, WaitsForAHeldUpTeamAndNotForOneOnScheduleOrSteeringAside) {
  const double L = 0.3, h = 0.01;
  {
    WaypointReference ref = Straight(6.0, 0.0, 0.0);
    ReferenceGovernor g(L);
    for (double t = 0.0; t < 10.0; t += h) g.Update(t, Vec3(XAt(ref, t), 0.8, 0.0), &ref);  // on schedule, 0.8 m aside
    EXPECT_EQ(g.total_delay(), 0.0);
  }
  WaypointReference ref = Straight(6.0, 0.0, 0.0);
  ReferenceGovernor g(L);
  double t = 0.0;
  for (; t < 10.0; t += h) g.Update(t, Vec3::Zero(), &ref);  // held at the start
  EXPECT_GT(XAt(ref, t), L);
  EXPECT_LE(XAt(ref, t), 2.0 * L + 1e-9);
  EXPECT_NEAR(g.last_lag(), XAt(ref, t), 0.3 * h);  // measured before its last step
  EXPECT_NEAR(g.total_delay(), t - XAt(ref, t) / 0.3, 1e-6);  // the clock it lost, and no more
  // Caught up: the reference runs on at full speed again.
  const double x0 = XAt(ref, t);
  const double d0 = g.total_delay();
  for (double t1 = t + 1.0; t < t1; t += h) g.Update(t, Vec3(XAt(ref, t), 0.0, 0.0), &ref);
  EXPECT_NEAR(g.total_delay(), d0, 1e-9);
  EXPECT_NEAR(XAt(ref, t) - x0, 0.3, 0.3 * h + 1e-9);
  // Off.
  WaypointReference off = Straight(6.0, 0.0, 0.0);
  ReferenceGovernor none;
  EXPECT_FALSE(none.enabled());
  for (double t2 = 0.0; t2 < 5.0; t2 += h) EXPECT_EQ(none.Update(t2, Vec3::Zero(), &off), 0.0);
  EXPECT_NEAR(XAt(off, 5.0), 1.5, 1e-9);
}

}  // namespace
}  // namespace aclm::planning
