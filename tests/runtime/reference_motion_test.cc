// The reference source's programs (firmware/src/plan/reference_motion.cc): each `--motion`
// changes the scenario's program as documented, seen through the program the simple
// reference (control/reference.h) then runs — where it trots, whether and how far it walks.
#include "aclm/firmware/plan/reference_motion.h"

#include <gtest/gtest.h>

namespace aclm::firmware {
namespace {

// The program as the runtime builds it for a scenario (team_runtime_start.cc): 1 s in place,
// a 2 m walk, trot only when the scenario's gait is a trot.
control::SimpleReferenceSettings ScenarioProgram(bool trot_gait) {
  control::SimpleReferenceSettings s;
  s.trot_in_place_s = 1.0;
  s.walk_distance = 2.0;
  s.enable_walk = true;
  s.enable_trot = trot_gait;
  return s;
}

control::SimpleReference Program(const control::SimpleReferenceSettings& s) {
  control::RobotNominal n;
  n.p_foot = {Eigen::Vector3d(0.3, 0.15, 0.02), Eigen::Vector3d(0.3, -0.15, 0.02), Eigen::Vector3d(-0.3, 0.15, 0.02),
              Eigen::Vector3d(-0.3, -0.15, 0.02)};
  control::SimpleReference r;
  r.Init(s, &n, 1);
  return r;
}

bool AnySwing(const control::SimpleReference& r, double t) {
  for (int f = 0; f < hal::kFeet; ++f) {
    if (!r.InStance(f, t)) return true;
  }
  return false;
}

TEST(ReferenceMotion, NamesParseAndPrintBack) {
  for (const ReferenceMotion m :
       {ReferenceMotion::kAuto, ReferenceMotion::kStand, ReferenceMotion::kTrot, ReferenceMotion::kWalk}) {
    ReferenceMotion parsed = m == ReferenceMotion::kAuto ? ReferenceMotion::kWalk : ReferenceMotion::kAuto;
    ASSERT_TRUE(ParseReferenceMotion(ToString(m), &parsed)) << ToString(m);
    EXPECT_EQ(parsed, m);
  }
  ReferenceMotion m = ReferenceMotion::kTrot;
  EXPECT_FALSE(ParseReferenceMotion("hop", &m));
  EXPECT_FALSE(ParseReferenceMotion("", &m));
  EXPECT_FALSE(ParseReferenceMotion("Walk", &m));
  EXPECT_EQ(m, ReferenceMotion::kTrot);  // untouched
}

TEST(ReferenceMotion, AutoKeepsTheScenarioProgram) {
  control::SimpleReferenceSettings s = ScenarioProgram(true);
  ApplyReferenceMotion(ReferenceMotion::kAuto, 12.0, &s);
  const control::SimpleReference r = Program(s);
  EXPECT_DOUBLE_EQ(r.walk_start() - r.trot_start(), 1.0);
  EXPECT_NEAR(r.Distance(r.program_end()), 2.0, 1e-9);
}

TEST(ReferenceMotion, StandNeverLiftsAFoot) {
  control::SimpleReferenceSettings s = ScenarioProgram(true);
  ApplyReferenceMotion(ReferenceMotion::kStand, 12.0, &s);
  const control::SimpleReference r = Program(s);
  for (double t = 0.0; t < 12.0; t += 0.01) {
    ASSERT_FALSE(AnySwing(r, t)) << "t = " << t;
    ASSERT_EQ(r.Speed(t), 0.0) << "t = " << t;
  }
}

TEST(ReferenceMotion, TrotStaysInPlaceUntilTheRunEnds) {
  control::SimpleReferenceSettings s = ScenarioProgram(false);  // even a standing scenario trots
  ApplyReferenceMotion(ReferenceMotion::kTrot, 12.0, &s);
  const control::SimpleReference r = Program(s);
  EXPECT_GE(r.trot_end(), 12.0);
  EXPECT_TRUE(AnySwing(r, r.trot_start() + 0.2));
  EXPECT_TRUE(AnySwing(r, 11.8));
  EXPECT_EQ(r.Distance(12.0), 0.0);
}

TEST(ReferenceMotion, WalkTrotsTwoSecondsInPlaceThenWalksToTheGoal) {
  control::SimpleReferenceSettings s = ScenarioProgram(false);
  ApplyReferenceMotion(ReferenceMotion::kWalk, 12.0, &s);
  const control::SimpleReference r = Program(s);
  EXPECT_DOUBLE_EQ(r.walk_start() - r.trot_start(), 2.0);
  EXPECT_TRUE(AnySwing(r, r.trot_start() + 0.2));
  EXPECT_EQ(r.Distance(r.walk_start()), 0.0);
  EXPECT_NEAR(r.Distance(r.program_end()), 2.0, 1e-9);
  // One robot's 2 m at 0.3 m/s: more than 10 s of trot (the closed-loop WBC test's demand).
  EXPECT_GT(r.trot_end() - r.trot_start(), 10.0);
}

}  // namespace
}  // namespace aclm::firmware
