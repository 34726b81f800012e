#include "sim/navigation/local_planner.h"

#include <cmath>
#include <limits>
#include <optional>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/sim/navigation/nav_test_maps.h"
#include "tests/testing/map_fixtures.h"
#include "tests/testing/status_matchers.h"

namespace forklane::sim {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::HasSubstr;

// A 4 m aisle A (0, 0) - B (4, 0); the forklift drives A -> B at up to 1 m/s,
// 0.5 m/s^2, planned to reach B at 8 s with 5 s of safety time.
class LocalPlannerTest : public ::testing::Test {
 protected:
  LocalPlannerTest() : map_(LineMap(4.0)), grid_(*OccupancyGrid::Build(map_)) {
    request_.now = 0;
    request_.position = {0.0, 0.0};
    request_.speed_mps = 0.5;
    request_.arc_start = {0.0, 0.0};
    request_.next = {{4.0, 0.0}, 8000, 13000};
    request_.max_speed_mps = 1.0;
    request_.max_accel_mps2 = 0.5;
  }

  LocalPlan Plan() {
    absl::StatusOr<LocalPlan> plan = PlanLocal(grid_, request_);
    EXPECT_THAT(plan, IsOk());
    return plan.ok() ? *plan : LocalPlan{};
  }

  map::WarehouseMap map_;
  OccupancyGrid grid_;
  LocalPlanRequest request_;
};

TEST_F(LocalPlannerTest, OnTimeCruisesAtDistanceOverTimeLeft) {
  const LocalPlan plan = Plan();
  EXPECT_EQ(plan.problem, NavProblem::kNone);
  EXPECT_NEAR(plan.path_length_m, 4.0, 1e-9);
  EXPECT_NEAR(plan.speed_mps, 4.0 / 8.0, 1e-6);
  EXPECT_GE(plan.predicted_arrival, 8000);  // never early
  EXPECT_LE(plan.predicted_arrival, 8001);
  EXPECT_EQ(plan.earliest_arrival, 4250);  // 1 s to reach 1 m/s over 0.75 m, then 3.25 s
  EXPECT_FALSE(plan.detoured);
}

TEST_F(LocalPlannerTest, FromRestCruisesFasterToMakeUpForTheAcceleration) {
  request_.speed_mps = 0.0;
  const LocalPlan plan = Plan();
  // v/(2a) + d/v = T  =>  v = a (T - sqrt(T^2 - 2 d / a)).
  EXPECT_NEAR(plan.speed_mps, 0.5 * (8.0 - std::sqrt(64.0 - 16.0)), 1e-6);
  EXPECT_GE(plan.predicted_arrival, 8000);
  EXPECT_LE(plan.predicted_arrival, 8001);
}

TEST_F(LocalPlannerTest, LateButCatchableSpeedsUpWithinTheLimit) {
  // Stalled: at 3 s it is only 1 m along, at 0.5 m/s, with 5 s left for 3 m.
  request_.now = 3000;
  request_.position = {1.0, 0.0};
  const LocalPlan plan = Plan();
  EXPECT_EQ(plan.problem, NavProblem::kNone);
  // 2 (v - 0.5) + (3 - (v^2 - 0.25)) / v = 5  =>  v^2 - 6 v + 3.25 = 0.
  EXPECT_NEAR(plan.speed_mps, (6.0 - std::sqrt(23.0)) / 2.0, 1e-6);
  EXPECT_GT(plan.speed_mps, 0.5);
  EXPECT_LE(plan.speed_mps, request_.max_speed_mps);
  EXPECT_LE(plan.predicted_arrival, 8001);
}

TEST_F(LocalPlannerTest, PastThePlannedArrivalDrivesAtMaximumSpeed) {
  request_.now = 9000;
  request_.speed_mps = 1.0;
  const LocalPlan plan = Plan();
  EXPECT_EQ(plan.problem, NavProblem::kNone);  // 13 s is within the safety time
  EXPECT_DOUBLE_EQ(plan.speed_mps, 1.0);
  EXPECT_EQ(plan.predicted_arrival, 13000);
}

TEST_F(LocalPlannerTest, BrakesWhenEvenBrakingArrivesEarly) {
  // 0.5 m short of B at 1 m/s: braking takes 1 m, so it cannot wait for 8 s.
  request_.position = {3.5, 0.0};
  request_.speed_mps = 1.0;
  const LocalPlan plan = Plan();
  EXPECT_EQ(plan.problem, NavProblem::kNone);
  EXPECT_DOUBLE_EQ(plan.speed_mps, 0.0);
  EXPECT_LT(plan.predicted_arrival, 8000);
}

TEST_F(LocalPlannerTest, HopelesslyLateReportsExceededTime) {
  request_.now = 6000;
  request_.speed_mps = 1.0;
  request_.next.latest = 9000;  // 4 s of driving left, 3 s allowed
  const LocalPlan plan = Plan();
  EXPECT_EQ(plan.problem, NavProblem::kExceededTime);
  EXPECT_EQ(plan.earliest_arrival, 10000);
  EXPECT_DOUBLE_EQ(plan.speed_mps, 1.0);  // it still does its best
  EXPECT_EQ(plan.position, request_.position);
}

TEST_F(LocalPlannerTest, AnObstacleFillingTheAisleReportsBlockedArcWithThePosition) {
  ASSERT_THAT(grid_.AddObstacle("wall", BoxObstacle{{1.8, -2.0}, {2.2, 2.0}}), IsOk());
  request_.position = {0.5, 0.1};
  const LocalPlan plan = Plan();
  EXPECT_EQ(plan.problem, NavProblem::kBlockedArc);
  EXPECT_EQ(plan.position, (Point{0.5, 0.1}));
  EXPECT_TRUE(plan.path.empty());
  EXPECT_DOUBLE_EQ(plan.speed_mps, 0.0);
}

TEST_F(LocalPlannerTest, AnObstacleWithRoomIsDrivenAroundWithoutAReportWhenInTime) {
  const CircleObstacle pallet{{2.0, 0.3}, 0.2};
  ASSERT_THAT(grid_.AddObstacle("pallet", pallet), IsOk());
  const LocalPlan plan = Plan();
  EXPECT_EQ(plan.problem, NavProblem::kNone);
  EXPECT_TRUE(plan.detoured);
  EXPECT_GT(plan.detour_m, 0.0);
  EXPECT_NEAR(plan.path_length_m, 4.0 + plan.detour_m, 1e-9);
  ASSERT_GE(plan.path.size(), 3u);
  for (size_t i = 1; i < plan.path.size(); ++i) {
    EXPECT_GE(DistanceToSegment(pallet.centre, plan.path[i - 1], plan.path[i]),
              pallet.radius_m + grid_.config().robot_radius_m - grid_.resolution_m());
  }
  EXPECT_GE(plan.predicted_arrival, 8000);
  EXPECT_LE(plan.predicted_arrival, 8001);
}

TEST_F(LocalPlannerTest, ADetourThatMakesItLateReportsTheObstacle) {
  ASSERT_THAT(grid_.AddObstacle("pallet", CircleObstacle{{2.0, 0.3}, 0.2}), IsOk());
  // At full speed the straight 4 m would just make it by 4.05 s; the detour cannot.
  request_.speed_mps = 1.0;
  request_.next = {{4.0, 0.0}, 4000, 4050};
  const LocalPlan plan = Plan();
  ASSERT_TRUE(plan.detoured);
  ASSERT_GT(plan.detour_m, 0.05);
  EXPECT_EQ(plan.problem, NavProblem::kObstacle);
  EXPECT_FALSE(plan.path.empty());  // it keeps going round while rerouted
  EXPECT_GT(plan.earliest_arrival, 4050);
}

TEST_F(LocalPlannerTest, LateAnywayWithAnObstacleIsExceededTime) {
  ASSERT_THAT(grid_.AddObstacle("pallet", CircleObstacle{{2.0, 0.3}, 0.2}), IsOk());
  request_.now = 5000;
  request_.speed_mps = 1.0;
  request_.next = {{4.0, 0.0}, 4000, 4050};
  const LocalPlan plan = Plan();
  EXPECT_TRUE(plan.detoured);
  EXPECT_EQ(plan.problem, NavProblem::kExceededTime);
}

TEST_F(LocalPlannerTest, RejectsANonPositiveMaximumSpeed) {
  request_.max_speed_mps = 0.0;
  EXPECT_THAT(PlanLocal(grid_, request_),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("max_speed_mps")));
}

TEST_F(LocalPlannerTest, RejectsAWindowThatClosesBeforeItOpens) {
  request_.next.latest = 7000;
  EXPECT_THAT(PlanLocal(grid_, request_),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("next.latest")));
}

TEST_F(LocalPlannerTest, RejectsANonFinitePosition) {
  request_.position.x = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(PlanLocal(grid_, request_),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("position")));
}

TEST(WaypointTest, TakesTheNodesPositionAndAddsTheSafetyTime) {
  const map::WarehouseMap map = LineMap(4.0);
  const Waypoint w = WaypointOf(map, routing::RouteStep{map::NodeIndex(1), 8000, 9000, -1}, 5000);
  EXPECT_EQ(w.position, (Point{4.0, 0.0}));
  EXPECT_EQ(w.arrive, 8000);
  EXPECT_EQ(w.latest, 13000);
}

TEST(MaxSpeedOnTest, HonoursTheArcsSpeedLimit) {
  const map::WarehouseMap map = testing::MapOrDie(
      "spur", {{"A", 0.0, 0.0, map::NodeKind::kAisle}, {"P", 3.5, 0.0, map::NodeKind::kUnloading}},
      {{"A", "P", std::nullopt, true, 0.5}});
  const map::MotionModel motion = testing::FreeTurnMotion();  // 1 m/s
  EXPECT_DOUBLE_EQ(MaxSpeedOn(motion, map.arc(map::ArcIndex(0))), 0.5);
  EXPECT_DOUBLE_EQ(MaxSpeedOn(motion, LineMap(4.0).arc(map::ArcIndex(0))), 1.0);
}

TEST(TravelSecondsTest, RampsToTheCruiseSpeedThenHoldsIt) {
  EXPECT_DOUBLE_EQ(TravelSeconds(4.0, 0.0, 1.0, 0.5), 2.0 + 3.0);  // 2 s over 1 m, then 3 m
  EXPECT_DOUBLE_EQ(TravelSeconds(4.0, 1.0, 1.0, 0.5), 4.0);
  EXPECT_DOUBLE_EQ(TravelSeconds(0.0, 0.0, 1.0, 0.5), 0.0);
}

TEST(TravelSecondsTest, ArrivesStillAcceleratingOnAShortStretch) {
  // 0.25 m from rest at 0.5 m/s^2: d = a t^2 / 2.
  EXPECT_DOUBLE_EQ(TravelSeconds(0.25, 0.0, 1.0, 0.5), 1.0);
}

TEST(TravelSecondsTest, StoppingShortNeverArrives) {
  EXPECT_TRUE(std::isinf(TravelSeconds(4.0, 1.0, 0.0, 0.5)));
}

}  // namespace
}  // namespace forklane::sim
