#include "sim/route_follower.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/map_fixtures.h"

namespace forklane::sim {
namespace {

constexpr map::NodeIndex kA{0}, kB{1}, kC{2};

// A - B - C along x, 1 m apart; route: A [0,2] s, B [3,5] s, C at 7 s.
class RouteFollowerTest : public ::testing::Test {
 protected:
  RouteFollowerTest() : map_(testing::CorridorMap({"A", "B", "C"})), follower_(map_, kA, 90.0) {
    routing::Route route;
    route.steps = {{kA, 0, 2000, -1}, {kB, 3000, 5000, -1}, {kC, 7000, 7000, 0}};
    route.leg_ends = {2};
    follower_.SetRoute(route, 0);
  }
  map::WarehouseMap map_;
  RouteFollower follower_;
};

TEST_F(RouteFollowerTest, StandsAtANodeDuringItsStay) {
  const FollowState s = follower_.At(1000);
  EXPECT_DOUBLE_EQ(s.pose.x, 0.0);
  EXPECT_EQ(s.reached_step, 0);
  EXPECT_FALSE(s.done);
  EXPECT_DOUBLE_EQ(s.pose.heading_deg, 90.0);  // still as it started
  EXPECT_DOUBLE_EQ(follower_.At(4000).pose.x, 1.0);
  EXPECT_EQ(follower_.At(4000).reached_step, 1);
}

TEST_F(RouteFollowerTest, DrivesArcsAtConstantSpeed) {
  const FollowState s = follower_.At(2500);  // half way from A (2 s) to B (3 s)
  EXPECT_DOUBLE_EQ(s.pose.x, 0.5);
  EXPECT_DOUBLE_EQ(s.pose.heading_deg, 0.0);
  EXPECT_EQ(s.reached_step, 0);
  EXPECT_DOUBLE_EQ(follower_.At(5500).pose.x, 1.25);  // a quarter of B -> C
}

TEST_F(RouteFollowerTest, IsDoneAtTheLastNode) {
  const FollowState s = follower_.At(7000);
  EXPECT_TRUE(s.done);
  EXPECT_EQ(s.reached_step, 2);
  EXPECT_DOUBLE_EQ(s.pose.x, 2.0);
  EXPECT_TRUE(follower_.At(100000).done);
}

TEST_F(RouteFollowerTest, NewRouteStartsFromWhereItIs) {
  routing::Route back;
  back.steps = {{kB, 9000, 9000, -1}, {kA, 10000, 10000, 0}};
  back.leg_ends = {1};
  follower_.SetRoute(back, 8000);  // it stood at C until 8 s
  const FollowState before = follower_.At(8500);
  EXPECT_DOUBLE_EQ(before.pose.x, 2.0);
  EXPECT_EQ(before.reached_step, -1);
  EXPECT_DOUBLE_EQ(follower_.At(9500).pose.x, 0.5);
}

TEST_F(RouteFollowerTest, IsNotDoneBeforeItsServiceAtTheLastNodeIsOver) {
  routing::Route unload;
  unload.steps = {{kA, 0, 0, -1}, {kB, 1000, 21000, 0}};  // a 20 s unload at B
  unload.leg_ends = {1};
  follower_.SetRoute(unload, 0);
  EXPECT_EQ(follower_.At(1000).reached_step, 1);
  EXPECT_FALSE(follower_.At(20999).done);
  EXPECT_TRUE(follower_.At(21000).done);
}

TEST_F(RouteFollowerTest, EventsComeOnceInOrderAtThePlannedTimes) {
  EXPECT_THAT(follower_.TakeEvents(2500),
              ::testing::ElementsAre(NodeEvent{kA, false, 0}, NodeEvent{kA, true, 2000}));
  EXPECT_THAT(follower_.TakeEvents(2500), ::testing::IsEmpty());
  // Several events in one call; the last node is never departed.
  EXPECT_THAT(follower_.TakeEvents(100000),
              ::testing::ElementsAre(NodeEvent{kB, false, 3000}, NodeEvent{kB, true, 5000},
                                     NodeEvent{kC, false, 7000}));
  EXPECT_THAT(follower_.TakeEvents(200000), ::testing::IsEmpty());
}

TEST_F(RouteFollowerTest, ANewRouteStartsItsEventsOver) {
  (void)follower_.TakeEvents(100000);
  routing::Route back;
  back.steps = {{kC, 9000, 9500, -1}, {kB, 10500, 10500, 0}};
  back.leg_ends = {1};
  follower_.SetRoute(back, 8000);
  EXPECT_THAT(follower_.TakeEvents(11000),
              ::testing::ElementsAre(NodeEvent{kC, false, 9000}, NodeEvent{kC, true, 9500},
                                     NodeEvent{kB, false, 10500}));
}

TEST_F(RouteFollowerTest, ARouteThatCameAfterItsFirstDepartureIsDrivenThatMuchLate) {
  // It should have left A at 2 s; it gets the route at 4 s, standing at A.
  routing::Route late = follower_.route();
  RouteFollower follower(map_, kA, 90.0);
  follower.SetRoute(late, 4000);
  EXPECT_EQ(follower.lag(), 2000);
  EXPECT_DOUBLE_EQ(follower.At(4000).pose.x, 0.0);
  EXPECT_DOUBLE_EQ(follower.At(4500).pose.x, 0.5);  // half way to B, a second after it left
  EXPECT_FALSE(follower.At(8999).done);
  EXPECT_TRUE(follower.At(9000).done);
  // Nothing before it had the route: it stood at A then.
  EXPECT_THAT(follower.TakeEvents(100000),
              ::testing::ElementsAre(NodeEvent{kA, false, 4000}, NodeEvent{kA, true, 4000},
                                     NodeEvent{kB, false, 5000}, NodeEvent{kB, true, 7000},
                                     NodeEvent{kC, false, 9000}));
}

TEST_F(RouteFollowerTest, ARouteThatWaitsWhereItStandsIsOnTimeThoughItsArrivalIsPast) {
  routing::Route wait;
  wait.steps = {{kA, 0, 6000, -1}, {kB, 7000, 7000, 0}};
  wait.leg_ends = {1};
  RouteFollower follower(map_, kA, 90.0);
  follower.SetRoute(wait, 4000);
  EXPECT_EQ(follower.lag(), 0);
  EXPECT_THAT(follower.TakeEvents(100000),
              ::testing::ElementsAre(NodeEvent{kA, false, 4000}, NodeEvent{kA, true, 6000},
                                     NodeEvent{kB, false, 7000}));
}

}  // namespace
}  // namespace forklane::sim
