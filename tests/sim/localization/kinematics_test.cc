#include "sim/localization/kinematics.h"

#include <cmath>
#include <limits>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/sim/localization/simulated_forklift.h"
#include "tests/testing/status_matchers.h"

namespace forklane::sim {
namespace {

using ::testing::HasSubstr;
using testing::OrDie;
using testing::StatusIs;

constexpr double kExact = 1e-9;

class KinematicsTest : public ::testing::Test {
 protected:
  // The defaults: 1 m/s, 5 deg/s, 0.5 m/s^2, 10 deg/s^2.
  Kinematics kinematics_ = OrDie(Kinematics::Create(ForkliftLimits{}));
};

// A forklift already moving at `v` and `omega`.
ForkliftState Moving(double v, double omega, const Pose2D& pose = {}) { return {pose, v, omega}; }

TEST_F(KinematicsTest, NeverExceedsTheMaxSpeed) {
  ForkliftState s;
  for (int i = 0; i < 100; ++i) {
    s = kinematics_.Step(s, {5.0, 0.0}, 0.1).state;
    ASSERT_LE(s.v, 1.0);
  }
  EXPECT_DOUBLE_EQ(s.v, 1.0);
  EXPECT_DOUBLE_EQ(kinematics_.Step(Moving(1.0, 0.0), {-5.0, 0.0}, 10.0).state.v, -1.0);
}

TEST_F(KinematicsTest, NeverExceedsTheMaxTurnRate) {
  ForkliftState s;
  for (int i = 0; i < 100; ++i) {
    s = kinematics_.Step(s, {0.0, 1.0}, 0.1).state;
    ASSERT_LE(s.omega, DegToRad(5.0) + kExact);
  }
  EXPECT_NEAR(s.omega, DegToRad(5.0), kExact);
  EXPECT_NEAR(kinematics_.Step(s, {0.0, -1.0}, 10.0).state.omega, -DegToRad(5.0), kExact);
}

TEST_F(KinematicsTest, AcceleratesAtTheMaxLinearAcceleration) {
  ForkliftState s;
  for (int i = 1; i <= 20; ++i) {
    const double before = s.v;
    s = kinematics_.Step(s, {1.0, 0.0}, 0.1).state;
    ASSERT_NEAR(s.v - before, 0.05, kExact) << "step " << i;  // 0.5 m/s^2 x 0.1 s
  }
  EXPECT_NEAR(s.v, 1.0, kExact);  // 0 -> 1 m/s in exactly 2 s
  // From rest at constant acceleration: x = a t^2 / 2 = 1 m after 2 s.
  EXPECT_NEAR(s.pose.x, 1.0, kExact);
}

TEST_F(KinematicsTest, BrakesAtTheMaxLinearAcceleration) {
  const StepResult r = kinematics_.Step(Moving(1.0, 0.0), {0.0, 0.0}, 1.0);
  EXPECT_NEAR(r.state.v, 0.5, kExact);
  EXPECT_NEAR(r.motion.distance, 0.75, kExact);  // 1 - 0.5 / 2
  const StepResult stop = kinematics_.Step(Moving(1.0, 0.0), {0.0, 0.0}, 5.0);
  EXPECT_EQ(stop.state.v, 0.0);
  EXPECT_NEAR(stop.state.pose.x, 1.0, kExact);  // v^2 / 2a
}

TEST_F(KinematicsTest, TurnsAtTheMaxAngularAcceleration) {
  ForkliftState s;
  s = kinematics_.Step(s, {0.0, 1.0}, 0.2).state;
  EXPECT_NEAR(s.omega, DegToRad(2.0), kExact);       // 10 deg/s^2 x 0.2 s
  EXPECT_NEAR(s.pose.theta, DegToRad(0.2), kExact);  // alpha t^2 / 2
  s = kinematics_.Step(s, {0.0, 1.0}, 0.3).state;
  EXPECT_NEAR(s.omega, DegToRad(5.0), kExact);  // the turn rate after 0.5 s
  EXPECT_NEAR(s.pose.theta, DegToRad(1.25), kExact);
  EXPECT_EQ(s.pose.x, 0.0);  // turning on the spot
}

TEST_F(KinematicsTest, IntegratesAStraightLineExactly) {
  const Pose2D start{2.0, -1.0, DegToRad(30.0)};
  const StepResult one = kinematics_.Step(Moving(1.0, 0.0, start), {1.0, 0.0}, 10.0);
  EXPECT_NEAR(one.state.pose.x, 2.0 + 10.0 * std::cos(DegToRad(30.0)), kExact);
  EXPECT_NEAR(one.state.pose.y, -1.0 + 10.0 * std::sin(DegToRad(30.0)), kExact);
  EXPECT_NEAR(one.motion.distance, 10.0, kExact);
  EXPECT_EQ(one.motion.rotation, 0.0);
  ForkliftState s = Moving(1.0, 0.0, start);
  for (int i = 0; i < 100; ++i) s = kinematics_.Step(s, {1.0, 0.0}, 0.1).state;
  EXPECT_NEAR(s.pose.x, one.state.pose.x, kExact);
  EXPECT_NEAR(s.pose.y, one.state.pose.y, kExact);
}

TEST_F(KinematicsTest, IntegratesACircleExactly) {
  // 1 m/s at 0.05 rad/s: a circle of radius 20 m centred at (0, 20), one
  // lap in 2 pi / 0.05 s. Large steps lose nothing.
  const double omega = 0.05;
  const double lap = 2.0 * kPi / omega;
  const StepResult half = kinematics_.Step(Moving(1.0, omega), {1.0, omega}, lap / 2.0);
  EXPECT_NEAR(half.state.pose.x, 0.0, kExact);
  EXPECT_NEAR(half.state.pose.y, 40.0, kExact);
  EXPECT_NEAR(std::abs(half.state.pose.theta), kPi, kExact);
  EXPECT_NEAR(half.motion.distance, lap / 2.0, kExact);
  EXPECT_NEAR(half.motion.rotation, kPi, kExact);
  ForkliftState s = Moving(1.0, omega);
  for (int i = 0; i < 100; ++i) s = kinematics_.Step(s, {1.0, omega}, lap / 100.0).state;
  EXPECT_NEAR(s.pose.x, 0.0, kExact);
  EXPECT_NEAR(s.pose.y, 0.0, kExact);
  EXPECT_NEAR(s.pose.theta, 0.0, kExact);
  const double quarter = 0.25 * lap;
  const Pose2D q = kinematics_.Step(Moving(1.0, omega), {1.0, omega}, quarter).state.pose;
  EXPECT_NEAR(q.x, 20.0, kExact);
  EXPECT_NEAR(q.y, 20.0, kExact);
}

TEST_F(KinematicsTest, StandsStillWithoutCommandOrTime) {
  const ForkliftState moving = Moving(1.0, 0.0, {1.0, 2.0, 0.5});
  const StepResult none = kinematics_.Step(moving, {1.0, 0.0}, 0.0);
  EXPECT_EQ(none.state.pose.x, 1.0);
  EXPECT_EQ(none.motion.distance, 0.0);
  const StepResult rest = kinematics_.Step(ForkliftState{}, {0.0, 0.0}, 3.0);
  EXPECT_EQ(rest.state.pose.x, 0.0);
  EXPECT_EQ(rest.motion.distance, 0.0);
  EXPECT_EQ(rest.motion.rotation, 0.0);
}

TEST(ForkliftLimitsTest, ComeFromTheMotionModelInRadians) {
  map::MotionModel motion;
  motion.max_speed_mps = 1.5;
  motion.turn_rate_dps = 90.0;
  const ForkliftLimits limits = LimitsFromMotionModel(motion);
  EXPECT_EQ(limits.max_speed_mps, 1.5);
  EXPECT_DOUBLE_EQ(limits.max_turn_rate_rps, kPi / 2.0);
  EXPECT_EQ(limits.max_accel_mps2, ForkliftLimits{}.max_accel_mps2);
  motion.turn_rate_dps = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(std::isinf(LimitsFromMotionModel(motion).max_turn_rate_rps));
}

TEST(ForkliftLimitsTest, UnlimitedTurnRateAndAccelerationJumpToTheCommand) {
  ForkliftLimits limits;
  limits.max_turn_rate_rps = std::numeric_limits<double>::infinity();
  limits.max_angular_accel_rps2 = std::numeric_limits<double>::infinity();
  const Kinematics k = OrDie(Kinematics::Create(limits));
  const StepResult r = k.Step(ForkliftState{}, {0.0, kPi}, 0.5);
  EXPECT_EQ(r.state.omega, kPi);
  EXPECT_NEAR(r.state.pose.theta, kPi / 2.0, kExact);
}

TEST(ForkliftLimitsTest, RejectsANonPositiveAcceleration) {
  ForkliftLimits limits;
  limits.max_accel_mps2 = 0.0;
  EXPECT_THAT(Kinematics::Create(limits),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("max acceleration")));
}

TEST(ForkliftLimitsTest, RejectsAnInfiniteSpeed) {
  ForkliftLimits limits;
  limits.max_speed_mps = std::numeric_limits<double>::infinity();
  EXPECT_THAT(limits.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("max speed")));
}

TEST(WrapAngleTest, MapsIntoMinusPiToPi) {
  EXPECT_NEAR(WrapAngle(3.0 * kPi / 2.0), -kPi / 2.0, kExact);
  EXPECT_NEAR(WrapAngle(-5.0 * kPi / 2.0), -kPi / 2.0, kExact);
  EXPECT_NEAR(WrapAngle(0.25), 0.25, kExact);
}

class FootprintTest : public ::testing::Test {
 protected:
  Footprint body_;  // 2.0 x 1.2 m
};

TEST_F(FootprintTest, CornersFollowThePose) {
  const std::array<map::Point, 4> c = FootprintCorners({10.0, 5.0, kPi / 2.0}, body_);
  // Facing +y: front-left is at (10 - 0.6, 5 + 1).
  EXPECT_NEAR(c[0].x, 9.4, kExact);
  EXPECT_NEAR(c[0].y, 6.0, kExact);
  EXPECT_NEAR(c[2].x, 10.6, kExact);  // rear-right
  EXPECT_NEAR(c[2].y, 4.0, kExact);
}

TEST_F(FootprintTest, DistanceBetweenBodiesApart) {
  EXPECT_NEAR(FootprintDistance({0.0, 0.0, 0.0}, body_, {3.5, 0.0, 0.0}, body_), 1.5, kExact);
  EXPECT_NEAR(FootprintDistance({0.0, 0.0, 0.0}, body_, {0.0, 2.0, 0.0}, body_), 0.8, kExact);
  // Diagonal: corner to corner, gaps 1 m along x and 1.8 m along y.
  EXPECT_NEAR(FootprintDistance({0.0, 0.0, 0.0}, body_, {3.0, 3.0, 0.0}, body_),
              std::hypot(1.0, 1.8), kExact);
}

TEST_F(FootprintTest, TouchingBodiesAreAtZero) {
  EXPECT_EQ(FootprintDistance({0.0, 0.0, 0.0}, body_, {2.0, 0.0, 0.0}, body_), 0.0);
  EXPECT_EQ(FootprintDistance({0.0, 0.0, 0.0}, body_, {2.0, 1.2, 0.0}, body_), 0.0);  // corners
}

TEST_F(FootprintTest, OverlappingBodiesAreAtZero) {
  EXPECT_EQ(FootprintDistance({0.0, 0.0, 0.0}, body_, {1.0, 0.3, 0.4}, body_), 0.0);
  EXPECT_EQ(FootprintDistance({0.0, 0.0, 0.0}, body_, {0.0, 0.0, 0.0}, body_), 0.0);
  // Crossed: neither body has a corner inside the other.
  Footprint thin{4.0, 0.2};
  EXPECT_EQ(FootprintDistance({0.0, 0.0, 0.0}, thin, {0.0, 0.0, kPi / 2.0}, thin), 0.0);
}

TEST_F(FootprintTest, DistanceToARotatedBody) {
  // Rotated 90 degrees, the second body reaches 0.6 m toward the first.
  EXPECT_NEAR(FootprintDistance({0.0, 0.0, 0.0}, body_, {3.0, 0.0, kPi / 2.0}, body_), 1.4, kExact);
  // Rotated 45 degrees, its nearest corner is (1 + 0.6) / sqrt 2 from its centre.
  const double d = FootprintDistance({0.0, 0.0, 0.0}, body_, {3.0, 0.0, kPi / 4.0}, body_);
  EXPECT_NEAR(d, 3.0 - 1.0 - 1.6 / std::sqrt(2.0), kExact);
  EXPECT_NEAR(FootprintDistance({3.0, 0.0, kPi / 4.0}, body_, {0.0, 0.0, 0.0}, body_), d, kExact);
  // Both rotated 45 degrees along their common diagonal: parallel edges
  // 0.6 m from each centre, so 2 sqrt 2 - 1.2 apart.
  EXPECT_NEAR(FootprintDistance({0.0, 0.0, kPi / 4.0}, body_, {-2.0, 2.0, kPi / 4.0}, body_),
              2.0 * std::sqrt(2.0) - 1.2, kExact);
}

}  // namespace
}  // namespace forklane::sim
