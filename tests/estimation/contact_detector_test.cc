// Contact detection: each cue's probability model, the naive-Bayes fusion (a cue that
// disagrees is outvoted by the other two), hysteresis and dwell (no chatter near the
// threshold), the ground reference, non-finite cues refused, no allocation, and the F1 score.
#include "aclm/control/estimation/contact_detector.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "aclm/testing/alloc_guard.h"

namespace aclm::control::estimation {
namespace {

ContactCues Cues(double z, double force) {
  ContactCues c;
  c.foot_z.fill(z);
  c.force_n.fill(force);
  return c;
}

TEST(ContactDetector, CueModels) {
  // Gait: certain in the middle of a segment, ½ at its ends.
  EXPECT_NEAR(ContactDetector::GaitProbability(true, 0.5, 0.05), 1.0, 1e-9);
  EXPECT_NEAR(ContactDetector::GaitProbability(false, 0.5, 0.05), 0.0, 1e-9);
  EXPECT_NEAR(ContactDetector::GaitProbability(true, 0.0, 0.05), 0.5, 1e-9);
  EXPECT_NEAR(ContactDetector::GaitProbability(false, 1.0, 0.05), 0.5, 1e-9);
  EXPECT_GT(ContactDetector::GaitProbability(false, 0.97, 0.05), 0.2);  // late in swing: maybe down
  // Height, one-sided: neutral (½) up to mu, then falling with height.
  EXPECT_NEAR(ContactDetector::HeightProbability(0.015, 0.015, 0.01), 0.5, 1e-12);
  EXPECT_NEAR(ContactDetector::HeightProbability(-0.01, 0.015, 0.01), 0.5, 1e-12);
  EXPECT_NEAR(ContactDetector::HeightProbability(0.025, 0.015, 0.01), 0.5 * std::erfc(1.0 / std::sqrt(2.0)), 1e-12);
  EXPECT_LT(ContactDetector::HeightProbability(0.06, 0.015, 0.01), 0.001);
  // Force: ½ at mu, rising with force.
  EXPECT_NEAR(ContactDetector::ForceProbability(60.0, 60.0, 20.0), 0.5, 1e-12);
  EXPECT_GT(ContactDetector::ForceProbability(150.0, 60.0, 20.0), 0.99);
  EXPECT_LT(ContactDetector::ForceProbability(0.0, 60.0, 20.0), 0.002);
}

TEST(ContactDetector, FusionOutvotesOneWrongCue) {
  ContactParams params;
  params.force_filter_tau = 0.0;
  params.min_dwell = 1;
  ContactDetector det(params);
  det.Reset({0.04, 0.04, 0.04, 0.04}, 150.0);
  GaitHint gait;
  gait.valid = true;
  gait.planned_contact = {true, false, true, false};
  gait.phase = {0.5, 0.5, 0.5, 0.5};
  // Feet 1 and 3 lifted 8 cm; foot 3's force estimate wrongly says 150 N (e.g. a leg hitting
  // an obstacle while swinging): gait and height outvote it.
  ContactCues c = Cues(0.04, 150.0);
  c.foot_z[1] = c.foot_z[3] = 0.12;
  c.force_n[1] = 0.0;
  ContactEstimate e;
  ASSERT_TRUE(det.Update(c, gait, 0.002, &e));
  EXPECT_TRUE(e.contact[0]);
  EXPECT_FALSE(e.contact[1]);
  EXPECT_TRUE(e.contact[2]);
  EXPECT_FALSE(e.contact[3]);
  EXPECT_LT(e.probability[3], 0.2);
  // The ground reference of a lifted foot stays where it stood.
  EXPECT_NEAR(e.ground_z[1], 0.04, 1e-12);
  EXPECT_NEAR(e.height[1], 0.08, 1e-12);
  // An early touchdown (swing planned, but foot down with force) is seen as contact.
  c.foot_z[1] = 0.041;
  c.force_n[1] = 200.0;
  gait.phase[1] = 0.9;
  ASSERT_TRUE(det.Update(c, gait, 0.002, &e));
  EXPECT_TRUE(e.contact[1]);
}

TEST(ContactDetector, HysteresisAndDwellStopChatter) {
  ContactParams params;
  params.force_filter_tau = 0.0;
  params.use_gait = false;
  params.use_height = false;
  params.min_dwell = 3;
  ContactDetector det(params);
  det.Reset({0.04, 0.04, 0.04, 0.04}, 150.0);
  GaitHint none;
  ContactEstimate e;
  // A force that alternates around mu (p from 0.31 to 0.69 and back) never flips the flag:
  // each excursion lasts 2 cycles, below the dwell, and stays inside the thresholds anyway.
  int flips = 0;
  bool prev = true;
  for (int k = 0; k < 100; ++k) {
    const double f = (k / 2) % 2 == 0 ? 50.0 : 70.0;
    ASSERT_TRUE(det.Update(Cues(0.04, f), none, 0.002, &e));
    flips += e.contact[0] != prev;
    prev = e.contact[0];
  }
  EXPECT_EQ(flips, 0);
  // Two cycles of a clear lift-off are not enough, three are.
  ASSERT_TRUE(det.Update(Cues(0.04, 0.0), none, 0.002, &e));
  ASSERT_TRUE(det.Update(Cues(0.04, 0.0), none, 0.002, &e));
  EXPECT_TRUE(e.contact[0]);
  ASSERT_TRUE(det.Update(Cues(0.04, 0.0), none, 0.002, &e));
  EXPECT_FALSE(e.contact[0]);
}

// A foot that steps up 6 cm (a slope, a step) and stands there, loaded, at the gait's
// stance: without a map the height cue measures it against its last stance height and calls
// it airborne, and since that reference only follows a foot in contact, it stays "in the air"
// for good (seen on the slope: every foot of the climbing robot off, the leg odometry gone;
// docs/terrain-physics.md). With the map's ground under the foot it is in contact again.
TEST(ContactDetector, AFootThatSteppedUpIsInContactAgainstTheMapsGround) {
  ContactParams params;
  params.force_filter_tau = 0.0;
  params.use_gait = false;  // height and force alone: the gait cue could outvote the height
  params.min_dwell = 1;
  for (const bool with_map : {false, true}) {
    ContactDetector det(params);
    det.Reset({0.04, 0.04, 0.04, 0.04}, 150.0);
    GaitHint gait;
    ContactEstimate e;
    ContactCues lift = Cues(0.04, 150.0);
    lift.foot_z[0] = 0.15;  // foot 0 swings up
    lift.force_n[0] = 0.0;
    ASSERT_TRUE(det.Update(lift, gait, 0.002, &e));
    ASSERT_FALSE(e.contact[0]);
    ContactCues stand = Cues(0.04, 150.0);
    stand.foot_z[0] = 0.10;   // down onto ground 6 cm higher, loaded
    stand.force_n[0] = 90.0;
    if (with_map) stand.ground_z = {0.10, 0.04, 0.04, 0.04};
    for (int k = 0; k < 50; ++k) ASSERT_TRUE(det.Update(stand, gait, 0.002, &e));
    EXPECT_EQ(e.contact[0], with_map) << (with_map ? "with" : "without") << " the map";
    EXPECT_TRUE(e.contact[1]);
    if (with_map) {
      EXPECT_NEAR(e.ground_z[0], 0.10, 1e-12);
    }
  }
}

TEST(ContactDetector, AnInfiniteMapGroundIsRefused) {
  ContactDetector det(ContactParams{});
  det.Reset({0.04, 0.04, 0.04, 0.04}, 150.0);
  ContactCues c = Cues(0.04, 150.0);
  c.ground_z[1] = std::numeric_limits<double>::infinity();
  GaitHint gait;
  EXPECT_FALSE(det.Update(c, gait, 0.002, nullptr));
  c.ground_z[1] = ContactCues::kNoGround;  // NaN: no map, accepted
  EXPECT_TRUE(det.Update(c, gait, 0.002, nullptr));
}

TEST(ContactDetector, NonFiniteCuesAreRefused) {
  ContactDetector det(ContactParams{});
  det.Reset({0.04, 0.04, 0.04, 0.04}, 150.0);
  ContactCues c = Cues(0.04, 150.0);
  c.force_n[2] = std::nan("");
  GaitHint gait;
  ContactEstimate e;
  e.probability.fill(-1.0);
  EXPECT_FALSE(det.Update(c, gait, 0.002, &e));
  EXPECT_EQ(e.probability[0], -1.0);  // out untouched
  EXPECT_FALSE(det.Update(Cues(0.04, 150.0), gait, 0.0, &e));
  EXPECT_TRUE(std::isfinite(det.estimate().force_n[2]));
}

TEST(ContactDetector, UpdateDoesNotAllocate) {
  ContactDetector det(ContactParams{});
  det.Reset({0.04, 0.04, 0.04, 0.04}, 150.0);
  GaitHint gait;
  gait.valid = true;
  ContactEstimate e;
  bool ok = false;
  {
    aclm::testing::AllocGuard guard;
    ok = det.Update(Cues(0.05, 120.0), gait, 0.002, &e);
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_TRUE(ok);
  EXPECT_LT(e.force_n[0], 150.0);  // the filter moved toward 120 N: it ran
}

TEST(ContactScore, F1) {
  ContactScore s;
  for (int k = 0; k < 90; ++k) s.Add(true, true);
  for (int k = 0; k < 10; ++k) s.Add(false, true);
  for (int k = 0; k < 5; ++k) s.Add(true, false);
  for (int k = 0; k < 50; ++k) s.Add(false, false);
  EXPECT_NEAR(s.Precision(), 90.0 / 95.0, 1e-12);
  EXPECT_NEAR(s.Recall(), 0.9, 1e-12);
  EXPECT_NEAR(s.F1(), 2 * (90.0 / 95.0) * 0.9 / (90.0 / 95.0 + 0.9), 1e-12);
}

}  // namespace
}  // namespace aclm::control::estimation
