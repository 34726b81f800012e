// Tests of the map's plane geometry (core/map/geometry.h): the projection of
// a point onto a segment inside it, before a, beyond b and on its line, the
// degenerate segment, and the distances. Coordinates are exact in binary, so
// most results are compared exactly.
#include "core/map/geometry.h"

#include <cmath>

#include "gtest/gtest.h"

namespace forklane::map {
namespace {

// The segment from (1, 1) to (5, 1), along x.
constexpr Point kA{1.0, 1.0};
constexpr Point kB{5.0, 1.0};

TEST(GeometryTest, DistanceBetweenTwoPoints) {
  EXPECT_EQ(Distance({0.0, 0.0}, {3.0, 4.0}), 5.0);
  EXPECT_EQ(Distance({3.0, 4.0}, {0.0, 0.0}), 5.0);
  EXPECT_EQ(Distance(kA, kA), 0.0);
}

TEST(GeometryTest, PointsCompareByCoordinates) {
  EXPECT_EQ((Point{1.0, 2.0}), (Point{1.0, 2.0}));
  EXPECT_FALSE((Point{1.0, 2.0}) == (Point{2.0, 1.0}));
}

TEST(ProjectOntoSegmentTest, InsideTheSegment) {
  const SegmentProjection p = ProjectOntoSegment({2.0, 3.0}, kA, kB);
  EXPECT_EQ(p.t_unclamped, 0.25);
  EXPECT_EQ(p.t_clamped, 0.25);
  EXPECT_EQ(p.closest, (Point{2.0, 1.0}));
  EXPECT_EQ(p.distance, 2.0);
}

TEST(ProjectOntoSegmentTest, BeforeAClampsToA) {
  const SegmentProjection p = ProjectOntoSegment({-2.0, 5.0}, kA, kB);
  EXPECT_EQ(p.t_unclamped, -0.75);
  EXPECT_EQ(p.t_clamped, 0.0);
  EXPECT_EQ(p.closest, kA);
  EXPECT_EQ(p.distance, 5.0);  // 3 back along x, 4 up
}

TEST(ProjectOntoSegmentTest, BeyondBClampsToB) {
  const SegmentProjection p = ProjectOntoSegment({8.0, -3.0}, kA, kB);
  EXPECT_EQ(p.t_unclamped, 1.75);
  EXPECT_EQ(p.t_clamped, 1.0);
  EXPECT_EQ(p.closest, kB);
  EXPECT_EQ(p.distance, 5.0);  // 3 on along x, 4 down
}

TEST(ProjectOntoSegmentTest, OnTheSegmentIsAtDistanceZero) {
  const SegmentProjection p = ProjectOntoSegment({4.0, 1.0}, kA, kB);
  EXPECT_EQ(p.t_unclamped, 0.75);
  EXPECT_EQ(p.closest, (Point{4.0, 1.0}));
  EXPECT_EQ(p.distance, 0.0);
  // The end points themselves.
  EXPECT_EQ(ProjectOntoSegment(kA, kA, kB).t_unclamped, 0.0);
  EXPECT_EQ(ProjectOntoSegment(kB, kA, kB).t_unclamped, 1.0);
  EXPECT_EQ(ProjectOntoSegment(kB, kA, kB).distance, 0.0);
}

TEST(ProjectOntoSegmentTest, OnTheLineBeyondAnEndIsAtTheDistanceToThatEnd) {
  const SegmentProjection beyond = ProjectOntoSegment({7.0, 1.0}, kA, kB);
  EXPECT_EQ(beyond.t_unclamped, 1.5);
  EXPECT_EQ(beyond.t_clamped, 1.0);
  EXPECT_EQ(beyond.distance, 2.0);
  const SegmentProjection before = ProjectOntoSegment({0.0, 1.0}, kA, kB);
  EXPECT_EQ(before.t_unclamped, -0.25);
  EXPECT_EQ(before.t_clamped, 0.0);
  EXPECT_EQ(before.distance, 1.0);
}

TEST(ProjectOntoSegmentTest, TheParameterRunsFromAToB) {
  // The same point on the reversed segment: t becomes 1 - t, the rest stays.
  const SegmentProjection forward = ProjectOntoSegment({2.0, 3.0}, kA, kB);
  const SegmentProjection reverse = ProjectOntoSegment({2.0, 3.0}, kB, kA);
  EXPECT_EQ(reverse.t_unclamped, 0.75);
  EXPECT_EQ(reverse.closest, forward.closest);
  EXPECT_EQ(reverse.distance, forward.distance);
}

TEST(ProjectOntoSegmentTest, ADiagonalSegment) {
  // From (0, 0) to (4, 4); (0, 4) projects onto its middle, 2 sqrt 2 away.
  const SegmentProjection p = ProjectOntoSegment({0.0, 4.0}, {0.0, 0.0}, {4.0, 4.0});
  EXPECT_EQ(p.t_unclamped, 0.5);
  EXPECT_EQ(p.closest, (Point{2.0, 2.0}));
  EXPECT_DOUBLE_EQ(p.distance, 2.0 * std::sqrt(2.0));
}

TEST(ProjectOntoSegmentTest, ADegenerateSegmentIsItsPoint) {
  const SegmentProjection p = ProjectOntoSegment({4.0, 5.0}, kA, kA);
  EXPECT_EQ(p.t_unclamped, 0.0);
  EXPECT_EQ(p.t_clamped, 0.0);
  EXPECT_EQ(p.closest, kA);
  EXPECT_EQ(p.distance, 5.0);
  const SegmentProjection at = ProjectOntoSegment(kA, kA, kA);
  EXPECT_EQ(at.t_unclamped, 0.0);
  EXPECT_EQ(at.distance, 0.0);
}

TEST(ProjectOntoSegmentTest, ASegmentTooShortToSquareIsDegenerate) {
  // 1e-200 m long: its squared length underflows to 0. No division by it.
  const SegmentProjection p = ProjectOntoSegment({1.0, 3.0}, {1.0, 0.0}, {1.0, 1e-200});
  EXPECT_EQ(p.t_unclamped, 0.0);
  EXPECT_EQ(p.closest, (Point{1.0, 0.0}));
  EXPECT_EQ(p.distance, 3.0);
}

TEST(DistanceToSegmentTest, IsTheProjectionsDistance) {
  EXPECT_EQ(DistanceToSegment({2.0, 3.0}, kA, kB), 2.0);   // inside
  EXPECT_EQ(DistanceToSegment({-2.0, 5.0}, kA, kB), 5.0);  // before a
  EXPECT_EQ(DistanceToSegment({8.0, -3.0}, kA, kB), 5.0);  // beyond b
  EXPECT_EQ(DistanceToSegment({3.0, 1.0}, kA, kB), 0.0);   // on it
  EXPECT_EQ(DistanceToSegment({4.0, 5.0}, kA, kA), 5.0);   // degenerate
}

}  // namespace
}  // namespace forklane::map
