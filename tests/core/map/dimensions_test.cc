// Tests of the fleet's dimensions (core/map/dimensions.h): the default body
// and its half-diagonal.
#include "core/map/dimensions.h"

#include <cmath>

#include "gtest/gtest.h"

namespace forklane::map {
namespace {

TEST(DimensionsTest, TheDefaultBodyIsTwoByOnePointTwoMetres) {
  const Footprint body;
  EXPECT_EQ(body.length_m, 2.0);
  EXPECT_EQ(body.width_m, 1.2);
}

TEST(DimensionsTest, HalfDiagonalReachesEveryCornerFromTheCentre) {
  EXPECT_DOUBLE_EQ(HalfDiagonal(Footprint{}), std::sqrt(1.0 * 1.0 + 0.6 * 0.6));  // 1.17 m
  EXPECT_EQ(HalfDiagonal(Footprint{6.0, 8.0}), 5.0);
}

}  // namespace
}  // namespace forklane::map
