#include "tools/load/virtual_body.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/map_fixtures.h"

namespace forklane::load {
namespace {

using ::testing::ElementsAre;

// A-B-C, 1 m apart: the route stands at A until 1 s, drives to B (2 s), stays
// until 3 s, drives to C (4 s).
routing::Route Abc(const map::WarehouseMap& map) {
  routing::Route r;
  r.steps = {{testing::NodeOf(map, "A"), 0, 1000},
             {testing::NodeOf(map, "B"), 2000, 3000},
             {testing::NodeOf(map, "C"), 4000, 4000}};
  return r;
}

std::vector<Ticks> Times(const std::vector<sim::NodeEvent>& events) {
  std::vector<Ticks> out;
  for (const sim::NodeEvent& e : events) out.push_back(e.time);
  return out;
}

TEST(VirtualBodyTest, FollowsItsRouteOnTimeWithoutDelays) {
  const map::WarehouseMap map = testing::CorridorMap({"A", "B", "C"});
  VirtualBody body(map, testing::NodeOf(map, "A"), 0.0, 0);
  body.SetRoute(Abc(map), 0);
  body.Advance(1500);
  EXPECT_DOUBLE_EQ(body.pose().x, 0.5);
  body.Advance(5000);
  EXPECT_TRUE(body.route_done());
  EXPECT_THAT(Times(body.TakeEvents()), ElementsAre(0, 1000, 2000, 3000, 4000));
  EXPECT_EQ(body.lag(), 0);
}

// The conflicts of a 300-forklift run with blocked arcs (2026-12-25): a
// forklift taken out was stopped (its route dropped) and, when its link was
// ended, said Hello from its depot, where it had started, not from where it
// stood; routing registered it there.
TEST(VirtualBodyTest, ItsNodeIsTheLastOneReachedAlsoAfterAStopOrANewRoute) {
  const map::WarehouseMap map = testing::CorridorMap({"A", "B", "C"});
  VirtualBody body(map, testing::NodeOf(map, "A"), 0.0, 0);
  EXPECT_EQ(body.node(), testing::NodeOf(map, "A"));
  body.SetRoute(Abc(map), 0);
  body.Advance(2500);
  EXPECT_EQ(body.node(), testing::NodeOf(map, "B"));
  body.Stop(2500);
  EXPECT_EQ(body.reached_step(), -1);
  EXPECT_EQ(body.node(), testing::NodeOf(map, "B"));
  // A new route that reaches its first node only later: still B until then.
  routing::Route later;
  later.steps = {{testing::NodeOf(map, "C"), 6000, 6000}};
  body.SetRoute(later, 3000);
  body.Advance(4000);
  EXPECT_EQ(body.node(), testing::NodeOf(map, "B"));
  body.Advance(7000);
  EXPECT_EQ(body.node(), testing::NodeOf(map, "C"));
}

TEST(VirtualBodyTest, AStallShiftsEveryLaterEventByItsLength) {
  const map::WarehouseMap map = testing::CorridorMap({"A", "B", "C"});
  VirtualBody body(map, testing::NodeOf(map, "A"), 0.0, 0);
  body.SetRoute(Abc(map), 0);
  body.Advance(1500);
  body.Stall(2500, 1500);  // 1 s standing still halfway along A-B
  body.Advance(2000);
  EXPECT_DOUBLE_EQ(body.pose().x, 0.5);
  EXPECT_EQ(body.stalled_until(), 2500);
  body.Advance(6000);
  EXPECT_THAT(Times(body.TakeEvents()), ElementsAre(0, 1000, 3000, 4000, 5000));
  EXPECT_EQ(body.lag(), 1000);
  EXPECT_TRUE(body.route_done());
}

TEST(VirtualBodyTest, ASlowDownStretchesTheRouteByItsFactor) {
  const map::WarehouseMap map = testing::CorridorMap({"A", "B", "C"});
  VirtualBody body(map, testing::NodeOf(map, "A"), 0.0, 0);
  body.SetRoute(Abc(map), 0);
  body.Slow(0.5, 2000, 1000);  // from its departure at 1 s, half pace for 1 s
  EXPECT_DOUBLE_EQ(body.speed_factor(), 0.5);
  body.Advance(2000);
  EXPECT_DOUBLE_EQ(body.pose().x, 0.5);  // half of the way it would have driven
  body.Advance(6000);
  EXPECT_THAT(Times(body.TakeEvents()), ElementsAre(0, 1000, 2500, 3500, 4500));
  EXPECT_DOUBLE_EQ(body.speed_factor(), 1.0);
}

TEST(VirtualBodyTest, ANewRouteResetsTheLag) {
  const map::WarehouseMap map = testing::CorridorMap({"A", "B", "C"});
  VirtualBody body(map, testing::NodeOf(map, "A"), 0.0, 0);
  body.SetRoute(Abc(map), 0);
  body.Stall(3000, 0);
  body.Advance(3000);
  EXPECT_EQ(body.lag(), 3000);
  routing::Route later = Abc(map);
  for (routing::RouteStep& s : later.steps) {
    s.arrive += 3000;
    s.depart += 3000;
  }
  body.SetRoute(later, 3000);
  EXPECT_EQ(body.lag(), 0);
  body.Advance(8000);
  EXPECT_THAT(Times(body.TakeEvents()), ElementsAre(0, 3000, 4000, 5000, 6000, 7000));
}

TEST(VirtualBodyTest, ARouteThatCameLateIsDrivenLateNotJumpedAhead) {
  // The route left A at 1 s and reached B at 2 s; it comes at 2.5 s. The
  // body was at A all along: it leaves now, and is nowhere before it drove
  // there (no arrival at B at 2.5 s, then at C).
  const map::WarehouseMap map = testing::CorridorMap({"A", "B", "C"});
  VirtualBody body(map, testing::NodeOf(map, "A"), 0.0, 0);
  body.SetRoute(Abc(map), 2500);
  EXPECT_EQ(body.lag(), 1500);
  body.Advance(3000);
  EXPECT_DOUBLE_EQ(body.pose().x, 0.5);
  body.Advance(8000);
  EXPECT_THAT(Times(body.TakeEvents()), ElementsAre(2500, 2500, 3500, 4500, 5500));
  EXPECT_TRUE(body.route_done());
}

TEST(VirtualBodyTest, StopsBeforeABlockedArcAndReportsItOnce) {
  const map::WarehouseMap map = testing::CorridorMap({"A", "B", "C"});
  VirtualBody body(map, testing::NodeOf(map, "A"), 0.0, 0);
  body.SetRoute(Abc(map), 0);
  EXPECT_TRUE(body.RouteAhead(testing::NodeOf(map, "C"), testing::NodeOf(map, "B")));
  body.BlockArc("fault-1", testing::NodeOf(map, "C"), testing::NodeOf(map, "B"));
  body.Advance(10000);
  EXPECT_DOUBLE_EQ(body.pose().x, 1.0);  // standing at B
  EXPECT_FALSE(body.route_done());
  const std::optional<BlockedAhead> blocked = body.TakeBlockedAhead();
  ASSERT_TRUE(blocked.has_value());
  EXPECT_EQ(blocked->fault_id, "fault-1");
  EXPECT_EQ(blocked->from, testing::NodeOf(map, "B"));
  EXPECT_EQ(blocked->to, testing::NodeOf(map, "C"));
  body.Advance(11000);
  EXPECT_FALSE(body.TakeBlockedAhead().has_value());
  EXPECT_THAT(Times(body.TakeEvents()), ElementsAre(0, 1000, 2000));  // never departs B
  body.ClearBlock("fault-1");
  body.Advance(12000);
  EXPECT_EQ(body.TakeEvents().size(), 1u);  // departs B now, late
}

TEST(VirtualBodyTest, AKilledBodyStopsDeadAndTakesNoRoute) {
  const map::WarehouseMap map = testing::CorridorMap({"A", "B", "C"});
  VirtualBody body(map, testing::NodeOf(map, "A"), 0.0, 0);
  body.SetRoute(Abc(map), 0);
  body.Advance(1500);
  body.Kill(1500);
  body.SetRoute(Abc(map), 2000);
  body.Advance(9000);
  EXPECT_TRUE(body.dead());
  EXPECT_DOUBLE_EQ(body.pose().x, 0.5);
  EXPECT_FALSE(body.route_done());
  EXPECT_THAT(Times(body.TakeEvents()), ElementsAre(0, 1000));
}

}  // namespace
}  // namespace forklane::load
