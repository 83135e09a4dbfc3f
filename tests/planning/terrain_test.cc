#include "aclm/planning/terrain.h"

#include <gtest/gtest.h>

namespace aclm::planning {
namespace {

TEST(Terrain, HeightAndNormalOfPrimitives) {
  Terrain t(Rect{-2, 2, -1, 1}, 0.02);
  t.AddBox(Rect{0.5, 1.0, -1, 1}, 0.15);
  t.AddSlope(Rect{-2, -0.5, -1, 1}, -0.5, 0.0, 0.0, 3.14159265358979323846, 10.0 * 3.14159265358979323846 / 180);
  EXPECT_NEAR(t.Height(0.0, 0.0), 0.0, 1e-12);
  EXPECT_NEAR(t.Height(0.75, 0.3), 0.15, 1e-12);
  EXPECT_NEAR(t.Height(-1.5, 0.0), std::tan(10.0 * 3.14159265358979323846 / 180), 1e-9);
  const Vec3 n = t.Normal(-1.5, 0.2);
  EXPECT_NEAR(n.z(), std::cos(10.0 * 3.14159265358979323846 / 180), 1e-6);
  EXPECT_GT(n.x(), 0.0);  // rising towards −x
  EXPECT_NEAR(t.MaxHeightAlong(Vec2(0, 0), Vec2(1.5, 0)), 0.15, 1e-12);
}

TEST(Terrain, RegionsOnStepsWithGaps) {
  Terrain t(Rect{-1, 3, -0.5, 0.5}, 0.02);
  t.AddGap(Rect{0.8, 1.0, -0.5, 0.5}, 0.5);
  t.AddBox(Rect{1.0, 2.0, -0.5, 0.5}, 0.10);
  const int n = t.ExtractRegions(RegionParams{});
  ASSERT_GE(n, 2);
  // A foothold before the gap, one on the step; none of the regions reaches into the gap.
  const int a = t.NearestRegion(Vec2(0.0, 0.0));
  const int b = t.NearestRegion(Vec2(1.5, 0.0));
  ASSERT_GE(a, 0);
  ASSERT_GE(b, 0);
  EXPECT_NE(a, b);
  EXPECT_NEAR(t.region(a).HeightAt(0.0, 0.0), 0.0, 1e-6);
  EXPECT_NEAR(t.region(b).HeightAt(1.5, 0.0), 0.10, 1e-6);
  EXPECT_LT(t.region(a).Distance(Vec2(0.0, 0.0)), 1e-12);
  for (int i = 0; i < n; ++i) {
    const ConvexRegion& r = t.region(i);
    EXPECT_GT(r.Distance(Vec2(0.9, 0.0)), 0.03) << "region " << i << " covers the gap";
    EXPECT_NEAR(r.normal.z(), 1.0, 1e-6);
  }
  // A point in the gap projects onto a region edge at least the erosion margin from it.
  const int g = t.NearestRegion(Vec2(0.9, 0.0));
  ASSERT_GE(g, 0);
  const Vec2 q = t.region(g).Project(Vec2(0.9, 0.0));
  EXPECT_TRUE(q.x() <= 0.8 - 0.03 || q.x() >= 1.0 + 0.03) << q.transpose();
}

TEST(Terrain, RegionsOnSlopes) {
  const double ang = 10.0 * 3.14159265358979323846 / 180;
  Terrain t(Rect{-1, 3, -0.5, 0.5}, 0.02);
  t.AddSlope(Rect{1.0, 3.0, -0.5, 0.5}, 1.0, 0.0, 0.0, 0.0, ang);
  t.ExtractRegions(RegionParams{});
  const int s = t.NearestRegion(Vec2(2.0, 0.0));
  ASSERT_GE(s, 0);
  const ConvexRegion& r = t.region(s);
  EXPECT_NEAR(r.normal.z(), std::cos(ang), 2e-3);
  EXPECT_NEAR(r.HeightAt(2.0, 0.0), std::tan(ang) * 1.0, 5e-3);
  const int f = t.NearestRegion(Vec2(0.0, 0.0));
  EXPECT_NEAR(t.region(f).HeightAt(0.0, 0.0), 0.0, 5e-3);
}

}  // namespace
}  // namespace aclm::planning
