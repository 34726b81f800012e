// The protective field's speed limit (sim/vehicle/protective_field.h): which
// bodies are in the field, how fast the forklift may go for each, and how a
// sensed pose is carried forward.
#include "sim/vehicle/protective_field.h"

#include <cmath>
#include <limits>
#include <vector>

#include "core/map/dimensions.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace forklane::sim {
namespace {

using ::forklane::testing::StatusIs;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDecel = 1.0;  // m/s^2
const Footprint kBody;          // 2.0 x 1.2 m

OtherBody At(double x, double y, double heading_rad = 0.0, double speed = 0.0, Ticks time = 0) {
  OtherBody b;
  b.id = "F2";
  b.pose = {x, y, heading_rad};
  b.speed_mps = speed;
  b.time = time;
  return b;
}

double Limit(const std::vector<OtherBody>& others, Ticks now = 0, double reaction_s = 0.0,
             ProtectiveFieldConfig config = {}) {
  return ProtectiveSpeedLimit({0.0, 0.0, 0.0}, kBody, others, now, kDecel, reaction_s, config);
}

TEST(ProtectiveFieldTest, NoBodyNoLimit) { EXPECT_EQ(Limit({}), kInf); }

// A body 5 m ahead, centre to centre, in line: 3 m from front to rear, 2.5 m
// of room once the 0.5 m clearance is kept: sqrt(2 * 1 * 2.5).
TEST(ProtectiveFieldTest, ABodyAheadAllowsTheSpeedThatStopsShortOfIt) {
  EXPECT_NEAR(Limit({At(5.0, 0.0)}), std::sqrt(5.0), 1e-9);
}

// With a reaction time t: v t + v^2 / 2 = 2.5 at t = 0.5 s.
TEST(ProtectiveFieldTest, AReactionTimeLowersTheLimit) {
  const double v = Limit({At(5.0, 0.0)}, 0, 0.5);
  EXPECT_NEAR(v * 0.5 + v * v / 2.0, 2.5, 1e-9);
  EXPECT_LT(v, std::sqrt(5.0));
}

TEST(ProtectiveFieldTest, TheNearestBodyAheadDecides) {
  EXPECT_NEAR(Limit({At(9.0, 0.0), At(5.0, 0.0)}), std::sqrt(5.0), 1e-9);
}

TEST(ProtectiveFieldTest, ABodyWithinTheClearanceStopsIt) {
  EXPECT_EQ(Limit({At(2.4, 0.0)}), 0.0);  // 0.4 m from front to rear
  EXPECT_EQ(Limit({At(1.5, 0.3)}), 0.0);  // overlapping
}

TEST(ProtectiveFieldTest, BodiesBehindBesideOrOutOfRangeDoNotCount) {
  EXPECT_EQ(Limit({At(-3.0, 0.0)}), kInf);  // behind
  EXPECT_EQ(Limit({At(4.0, 4.0)}), kInf);   // the next aisle over, 4 m aside
  EXPECT_EQ(Limit({At(13.0, 0.0)}), kInf);  // beyond the 12 m range
}

// Across its lane: a body crossing ahead, turned 90 degrees, reaches 1 m
// either side of its centre along the lane and 0.6 m across it.
TEST(ProtectiveFieldTest, ABodyAcrossTheLaneIsMeasuredByItsExtentAlongTheLane) {
  const double v = Limit({At(5.0, 0.0, M_PI / 2)});  // near side at 5 - 0.6
  EXPECT_NEAR(v, std::sqrt(2.0 * (5.0 - 0.6 - 1.0 - 0.5)), 1e-9);
  // 1.5 m aside: its 1 m half-length across the lane plus 0.6 + 0.3 reaches.
  EXPECT_LT(Limit({At(5.0, 1.5, M_PI / 2)}), kInf);
  EXPECT_EQ(Limit({At(5.0, 2.0, M_PI / 2)}), kInf);
}

// A pose taken 2 s ago of a body driving away at 1 m/s: carried forward 1 s
// at most (max_extrapolation_s), so it counts 6 m ahead, not 7.
TEST(ProtectiveFieldTest, AStalePoseIsCarriedForwardAtMostOneSecond) {
  const double v = Limit({At(5.0, 0.0, 0.0, 1.0, 0)}, 2000);
  EXPECT_NEAR(v, std::sqrt(2.0 * (6.0 - 1.0 - 1.0 - 0.5)), 1e-9);
  // A pose from the future is not carried backwards.
  EXPECT_NEAR(Limit({At(5.0, 0.0, 0.0, 1.0, 3000)}, 2000), std::sqrt(5.0), 1e-9);
}

TEST(ProtectiveFieldTest, DisabledItNeverLimits) {
  ProtectiveFieldConfig off;
  off.enabled = false;
  EXPECT_EQ(Limit({At(2.0, 0.0)}, 0, 0.0, off), kInf);
}

TEST(ProtectiveFieldTest, TheDefaultRangeIsTheFleetsFieldRange) {
  EXPECT_EQ(ProtectiveFieldConfig{}.range_m, map::kProtectiveFieldRangeM);
  EXPECT_EQ(ProtectiveFieldConfig{}.range_m, 12.0);
}

TEST(ProtectiveFieldTest, ConfigRangesAreChecked) {
  EXPECT_TRUE(ProtectiveFieldConfig{}.Validate().ok());
  ProtectiveFieldConfig c;
  c.clearance_m = -0.1;
  EXPECT_THAT(c.Validate(), StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("clearance_m")));
  c = {};
  c.range_m = 0.0;
  EXPECT_THAT(c.Validate(), StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("range_m")));
  c = {};
  c.side_margin_m = std::nan("");
  EXPECT_THAT(c.Validate(), StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("side_margin_m")));
  c = {};
  c.max_extrapolation_s = -1.0;
  EXPECT_THAT(c.Validate(), StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("max_extrapolation_s")));
  c = {};
  c.forget_after = 0;
  EXPECT_THAT(c.Validate(), StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("forget_after")));
}

}  // namespace
}  // namespace forklane::sim
