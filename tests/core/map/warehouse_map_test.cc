// Unit tests of WarehouseMap::Create (its invariants and every error) and of
// the heading helpers.
#include "core/map/warehouse_map.h"

#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace forklane::map {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::DoubleEq;
using ::testing::ElementsAre;
using ::testing::Field;
using ::testing::HasSubstr;
using ::testing::Optional;
using ::testing::UnorderedElementsAre;

// a(0,0) -- b(3,0) -- c(3,4): a two-way arc a-b and a one-way arc b->c.
std::vector<NodeSpec> ThreeNodes() {
  return {{"a", 0.0, 0.0, NodeKind::kDepot},
          {"b", 3.0, 0.0, NodeKind::kIntersection},
          {"c", 3.0, 4.0, NodeKind::kShelf}};
}

std::vector<ArcSpec> TwoArcs() {
  return {{"a", "b", std::nullopt, true, std::nullopt}, {"b", "c", 6.0, false, 0.5}};
}

TEST(WarehouseMapTest, BuildsNodesInGivenOrder) {
  absl::StatusOr<WarehouseMap> map = WarehouseMap::Create("m", ThreeNodes(), TwoArcs(), {});
  ASSERT_THAT(map, IsOk());
  EXPECT_EQ(map->name(), "m");
  ASSERT_EQ(map->num_nodes(), 3);
  EXPECT_EQ(map->node(0).id, "a");
  EXPECT_EQ(map->node(2).id, "c");
  EXPECT_EQ(map->node(1).kind, NodeKind::kIntersection);
  EXPECT_THAT(map->FindNode("c"), Optional(2));
  EXPECT_EQ(map->FindNode("zz"), std::nullopt);
}

TEST(WarehouseMapTest, DefaultsLengthToEuclideanDistance) {
  const std::vector<NodeSpec> nodes = {{"a", 0.0, 0.0, NodeKind::kAisle},
                                       {"b", 3.0, 4.0, NodeKind::kAisle}};
  absl::StatusOr<WarehouseMap> map =
      WarehouseMap::Create("m", nodes, {{"a", "b", std::nullopt, true, std::nullopt}}, {});
  ASSERT_THAT(map, IsOk());
  EXPECT_DOUBLE_EQ(map->arc(0).length, 5.0);
}

TEST(WarehouseMapTest, KeepsExplicitLengthAndSpeedLimit) {
  absl::StatusOr<WarehouseMap> map = WarehouseMap::Create("m", ThreeNodes(), TwoArcs(), {});
  ASSERT_THAT(map, IsOk());
  EXPECT_DOUBLE_EQ(map->arc(1).length, 6.0);
  EXPECT_THAT(map->arc(1).speed_limit, Optional(DoubleEq(0.5)));
  EXPECT_EQ(map->arc(0).speed_limit, std::nullopt);
}

TEST(WarehouseMapTest, TwoWayArcGivesMovesBothWays) {
  absl::StatusOr<WarehouseMap> map = WarehouseMap::Create("m", ThreeNodes(), TwoArcs(), {});
  ASSERT_THAT(map, IsOk());
  EXPECT_THAT(map->moves_from(0), ElementsAre(Field(&Move::to, 1)));
  EXPECT_THAT(map->moves_from(1), UnorderedElementsAre(Field(&Move::to, 0), Field(&Move::to, 2)));
  EXPECT_TRUE(map->CanTraverse(0, 0));
  EXPECT_TRUE(map->CanTraverse(0, 1));
}

TEST(WarehouseMapTest, OneWayArcOnlyForward) {
  absl::StatusOr<WarehouseMap> map = WarehouseMap::Create("m", ThreeNodes(), TwoArcs(), {});
  ASSERT_THAT(map, IsOk());
  EXPECT_TRUE(map->moves_from(2).empty());
  EXPECT_THAT(map->moves_into(2), ElementsAre(Field(&Move::to, 1)));
  EXPECT_TRUE(map->CanTraverse(1, 1));
  EXPECT_FALSE(map->CanTraverse(1, 2));
}

TEST(WarehouseMapTest, MovesCarryTravelHeading) {
  absl::StatusOr<WarehouseMap> map = WarehouseMap::Create("m", ThreeNodes(), TwoArcs(), {});
  ASSERT_THAT(map, IsOk());
  // a -> b heads east (0), b -> a west (180), b -> c north (90).
  EXPECT_THAT(map->moves_from(0), ElementsAre(Field(&Move::heading_deg, DoubleEq(0.0))));
  EXPECT_THAT(map->moves_from(1),
              UnorderedElementsAre(Field(&Move::heading_deg, DoubleEq(180.0)),
                                   Field(&Move::heading_deg, DoubleEq(90.0))));
}

TEST(WarehouseMapTest, FindArcWorksInBothDirections) {
  absl::StatusOr<WarehouseMap> map = WarehouseMap::Create("m", ThreeNodes(), TwoArcs(), {});
  ASSERT_THAT(map, IsOk());
  EXPECT_THAT(map->FindArc(1, 2), Optional(1));
  EXPECT_THAT(map->FindArc(2, 1), Optional(1));
  EXPECT_EQ(map->FindArc(0, 2), std::nullopt);
}

TEST(WarehouseMapTest, FindsStationById) {
  absl::StatusOr<WarehouseMap> map = WarehouseMap::Create(
      "m", ThreeNodes(), TwoArcs(), {{"A01", "c", StationKind::kLoading, 90.0}});
  ASSERT_THAT(map, IsOk());
  const Station* station = map->FindStation("A01");
  ASSERT_NE(station, nullptr);
  EXPECT_EQ(station->node, 2);
  EXPECT_THAT(station->heading_deg, Optional(DoubleEq(90.0)));
  EXPECT_EQ(map->FindStation("A02"), nullptr);
}

TEST(WarehouseMapTest, RejectsEmptyNodeId) {
  std::vector<NodeSpec> nodes = ThreeNodes();
  nodes[1].id = "";
  EXPECT_THAT(WarehouseMap::Create("m", nodes, {}, {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("node #1 has an empty id")));
}

TEST(WarehouseMapTest, RejectsNonFiniteCoordinate) {
  std::vector<NodeSpec> nodes = ThreeNodes();
  nodes[2].y = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(WarehouseMap::Create("m", nodes, {}, {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("node 'c' has a non-finite coordinate")));
}

TEST(WarehouseMapTest, RejectsDuplicateNodeId) {
  std::vector<NodeSpec> nodes = ThreeNodes();
  nodes[2].id = "a";
  EXPECT_THAT(WarehouseMap::Create("m", nodes, {}, {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("duplicate node id 'a'")));
}

TEST(WarehouseMapTest, RejectsArcToUnknownNode) {
  EXPECT_THAT(
      WarehouseMap::Create("m", ThreeNodes(), {{"a", "zz", std::nullopt, true, std::nullopt}}, {}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("names unknown node 'zz'")));
}

TEST(WarehouseMapTest, RejectsSelfLoop) {
  EXPECT_THAT(
      WarehouseMap::Create("m", ThreeNodes(), {{"b", "b", 1.0, true, std::nullopt}}, {}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'b' -> 'b' is a self-loop")));
}

TEST(WarehouseMapTest, RejectsNegativeLength) {
  EXPECT_THAT(WarehouseMap::Create("m", ThreeNodes(), {{"a", "b", -2.0, true, std::nullopt}}, {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("has length -2 m")));
}

TEST(WarehouseMapTest, RejectsZeroSpeedLimit) {
  EXPECT_THAT(WarehouseMap::Create("m", ThreeNodes(), {{"a", "b", std::nullopt, true, 0.0}}, {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("has speed limit 0 m/s")));
}

TEST(WarehouseMapTest, RejectsSecondArcInReverseDirection) {
  EXPECT_THAT(WarehouseMap::Create("m", ThreeNodes(),
                                   {{"a", "b", std::nullopt, false, std::nullopt},
                                    {"b", "a", std::nullopt, false, std::nullopt}},
                                   {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("arc #1 'b' -> 'a' duplicates another arc")));
}

TEST(WarehouseMapTest, RejectsStationOnUnknownNode) {
  EXPECT_THAT(WarehouseMap::Create("m", ThreeNodes(), TwoArcs(),
                                   {{"A01", "zz", StationKind::kLoading, std::nullopt}}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("station 'A01' is on unknown node 'zz'")));
}

TEST(WarehouseMapTest, RejectsStationOnNodeNoArcEnters) {
  // The only arc is one-way a -> b, so nothing enters a.
  EXPECT_THAT(WarehouseMap::Create("m", ThreeNodes(), {{"a", "b", 3.0, false, std::nullopt}},
                                   {{"D1", "a", StationKind::kDepot, std::nullopt}}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("station 'D1' is on node 'a', which no arc reaches")));
}

// A forklift charges only at a node of kind charger (docs/vehicle.md): a
// charger station elsewhere would send forklifts where they never charge.
TEST(WarehouseMapTest, RejectsChargerStationOnANodeThatIsNoCharger) {
  EXPECT_THAT(WarehouseMap::Create("m", ThreeNodes(), TwoArcs(),
                                   {{"CH-1", "b", StationKind::kCharger, std::nullopt}}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("charger station 'CH-1' is on node 'b' of kind '")));
}

TEST(WarehouseMapTest, RejectsDuplicateStationId) {
  EXPECT_THAT(WarehouseMap::Create("m", ThreeNodes(), TwoArcs(),
                                   {{"S", "b", StationKind::kLoading, std::nullopt},
                                    {"S", "c", StationKind::kUnloading, std::nullopt}}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("duplicate station id 'S'")));
}

TEST(WarehouseMapTest, RejectsNonFiniteStationHeading) {
  EXPECT_THAT(WarehouseMap::Create("m", ThreeNodes(), TwoArcs(),
                                   {{"S", "b", StationKind::kLoading,
                                     std::numeric_limits<double>::infinity()}}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("station 'S' has a non-finite heading")));
}

TEST(WarehouseMapTest, KindNamesRoundTrip) {
  for (NodeKind kind : {NodeKind::kAisle, NodeKind::kIntersection, NodeKind::kShelf,
                        NodeKind::kUnloading, NodeKind::kDepot, NodeKind::kCharger}) {
    EXPECT_THAT(ParseNodeKind(NodeKindName(kind)), Optional(kind));
  }
  for (StationKind kind : {StationKind::kLoading, StationKind::kUnloading, StationKind::kDepot,
                           StationKind::kCharger}) {
    EXPECT_THAT(ParseStationKind(StationKindName(kind)), Optional(kind));
  }
  EXPECT_EQ(ParseNodeKind("Aisle"), std::nullopt);
  EXPECT_EQ(ParseStationKind("shelf"), std::nullopt);
}

TEST(HeadingTest, HeadingDegFollowsCompassOfAxes) {
  const Node origin{"o", 0.0, 0.0, NodeKind::kAisle};
  EXPECT_DOUBLE_EQ(HeadingDeg(origin, Node{"e", 2.0, 0.0, NodeKind::kAisle}), 0.0);
  EXPECT_DOUBLE_EQ(HeadingDeg(origin, Node{"n", 0.0, 2.0, NodeKind::kAisle}), 90.0);
  EXPECT_DOUBLE_EQ(HeadingDeg(origin, Node{"w", -2.0, 0.0, NodeKind::kAisle}), 180.0);
  EXPECT_DOUBLE_EQ(HeadingDeg(origin, Node{"s", 0.0, -2.0, NodeKind::kAisle}), -90.0);
  EXPECT_DOUBLE_EQ(HeadingDeg(origin, Node{"ne", 1.0, 1.0, NodeKind::kAisle}), 45.0);
}

TEST(HeadingTest, HeadingDeltaWrapsAroundTheBackOfTheCircle) {
  EXPECT_DOUBLE_EQ(HeadingDeltaDeg(170.0, -170.0), 20.0);
  EXPECT_DOUBLE_EQ(HeadingDeltaDeg(-170.0, 170.0), 20.0);
  EXPECT_DOUBLE_EQ(HeadingDeltaDeg(10.0, 350.0), 20.0);
}

TEST(HeadingTest, HeadingDeltaIsAtMost180) {
  EXPECT_DOUBLE_EQ(HeadingDeltaDeg(90.0, -90.0), 180.0);
  EXPECT_DOUBLE_EQ(HeadingDeltaDeg(0.0, 180.0), 180.0);
  EXPECT_DOUBLE_EQ(HeadingDeltaDeg(0.0, 90.0), 90.0);
  EXPECT_DOUBLE_EQ(HeadingDeltaDeg(45.0, 405.0), 0.0);
}

}  // namespace
}  // namespace forklane::map
