// Unit tests of WarehouseMap::Create (its invariants and every error) and of
// the heading helpers.
#include "core/map/warehouse_map.h"

#include <cmath>
#include <concepts>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>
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

// Node and arc indices are not interchangeable, nor made from an int
// implicitly (core/common/strong_index.h), and cost what an int costs.
static_assert(!std::is_convertible_v<NodeIndex, ArcIndex>);
static_assert(!std::is_convertible_v<ArcIndex, NodeIndex>);
static_assert(!std::is_constructible_v<NodeIndex, ArcIndex>);
static_assert(!std::is_constructible_v<ArcIndex, NodeIndex>);
static_assert(!std::is_assignable_v<NodeIndex&, ArcIndex>);
static_assert(!std::is_assignable_v<ArcIndex&, NodeIndex>);
static_assert(!std::is_convertible_v<int, NodeIndex>);
static_assert(!std::is_convertible_v<int, ArcIndex>);
static_assert(!std::is_convertible_v<NodeIndex, int>);
static_assert(!std::is_convertible_v<ArcIndex, int>);
static_assert(!std::is_assignable_v<NodeIndex&, int>);
static_assert(!std::equality_comparable_with<NodeIndex, ArcIndex>);
static_assert(!std::equality_comparable_with<NodeIndex, int>);
static_assert(std::is_constructible_v<NodeIndex, int>);  // explicitly
static_assert(sizeof(NodeIndex) == sizeof(int) && std::is_trivially_copyable_v<NodeIndex>);
static_assert(sizeof(ArcIndex) == sizeof(int) && std::is_trivially_copyable_v<ArcIndex>);
static_assert(kNoNode.value() == -1 && kNoArc.value() == -1);
// A map's lookups take the right kind of index only.
template <typename I>
concept NodeLookup = requires(const WarehouseMap& m, I i) { m.node(i); };
template <typename I>
concept ArcLookup = requires(const WarehouseMap& m, I i) { m.arc(i); };
static_assert(NodeLookup<NodeIndex> && !NodeLookup<ArcIndex> && !NodeLookup<int>);
static_assert(ArcLookup<ArcIndex> && !ArcLookup<NodeIndex> && !ArcLookup<int>);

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
  EXPECT_EQ(map->node(NodeIndex(0)).id, "a");
  EXPECT_EQ(map->node(NodeIndex(2)).id, "c");
  EXPECT_EQ(map->node(NodeIndex(1)).kind, NodeKind::kIntersection);
  EXPECT_THAT(map->FindNode("c"), Optional(NodeIndex(2)));
  EXPECT_EQ(map->FindNode("zz"), std::nullopt);
}

TEST(WarehouseMapTest, IndexRangesAndContainsCoverExactlyTheMap) {
  absl::StatusOr<WarehouseMap> map = WarehouseMap::Create("m", ThreeNodes(), TwoArcs(), {});
  ASSERT_THAT(map, IsOk());
  std::vector<NodeIndex> nodes;
  for (NodeIndex v : map->node_indices()) nodes.push_back(v);
  EXPECT_THAT(nodes, ElementsAre(NodeIndex(0), NodeIndex(1), NodeIndex(2)));
  std::vector<ArcIndex> arcs;
  for (ArcIndex a : map->arc_indices()) arcs.push_back(a);
  EXPECT_THAT(arcs, ElementsAre(ArcIndex(0), ArcIndex(1)));
  EXPECT_TRUE(map->Contains(NodeIndex(2)));
  EXPECT_FALSE(map->Contains(NodeIndex(3)));
  EXPECT_FALSE(map->Contains(kNoNode));
  EXPECT_TRUE(map->Contains(ArcIndex(1)));
  EXPECT_FALSE(map->Contains(ArcIndex(2)));  // there are 3 nodes but only 2 arcs
  EXPECT_FALSE(map->Contains(kNoArc));
}

TEST(WarehouseMapTest, DefaultsLengthToEuclideanDistance) {
  const std::vector<NodeSpec> nodes = {{"a", 0.0, 0.0, NodeKind::kAisle},
                                       {"b", 3.0, 4.0, NodeKind::kAisle}};
  absl::StatusOr<WarehouseMap> map =
      WarehouseMap::Create("m", nodes, {{"a", "b", std::nullopt, true, std::nullopt}}, {});
  ASSERT_THAT(map, IsOk());
  EXPECT_DOUBLE_EQ(map->arc(ArcIndex(0)).length, 5.0);
}

TEST(WarehouseMapTest, KeepsExplicitLengthAndSpeedLimit) {
  absl::StatusOr<WarehouseMap> map = WarehouseMap::Create("m", ThreeNodes(), TwoArcs(), {});
  ASSERT_THAT(map, IsOk());
  EXPECT_DOUBLE_EQ(map->arc(ArcIndex(1)).length, 6.0);
  EXPECT_THAT(map->arc(ArcIndex(1)).speed_limit, Optional(DoubleEq(0.5)));
  EXPECT_EQ(map->arc(ArcIndex(0)).speed_limit, std::nullopt);
}

TEST(WarehouseMapTest, TwoWayArcGivesMovesBothWays) {
  absl::StatusOr<WarehouseMap> map = WarehouseMap::Create("m", ThreeNodes(), TwoArcs(), {});
  ASSERT_THAT(map, IsOk());
  EXPECT_THAT(map->moves_from(NodeIndex(0)), ElementsAre(Field(&Move::to, NodeIndex(1))));
  EXPECT_THAT(map->moves_from(NodeIndex(1)),
              UnorderedElementsAre(Field(&Move::to, NodeIndex(0)), Field(&Move::to, NodeIndex(2))));
  EXPECT_TRUE(map->CanTraverse(ArcIndex(0), NodeIndex(0)));
  EXPECT_TRUE(map->CanTraverse(ArcIndex(0), NodeIndex(1)));
}

TEST(WarehouseMapTest, OneWayArcOnlyForward) {
  absl::StatusOr<WarehouseMap> map = WarehouseMap::Create("m", ThreeNodes(), TwoArcs(), {});
  ASSERT_THAT(map, IsOk());
  EXPECT_TRUE(map->moves_from(NodeIndex(2)).empty());
  EXPECT_THAT(map->moves_into(NodeIndex(2)), ElementsAre(Field(&Move::to, NodeIndex(1))));
  EXPECT_TRUE(map->CanTraverse(ArcIndex(1), NodeIndex(1)));
  EXPECT_FALSE(map->CanTraverse(ArcIndex(1), NodeIndex(2)));
}

TEST(WarehouseMapTest, MovesCarryTravelHeading) {
  absl::StatusOr<WarehouseMap> map = WarehouseMap::Create("m", ThreeNodes(), TwoArcs(), {});
  ASSERT_THAT(map, IsOk());
  // a -> b heads east (0), b -> a west (180), b -> c north (90).
  EXPECT_THAT(map->moves_from(NodeIndex(0)), ElementsAre(Field(&Move::heading_deg, DoubleEq(0.0))));
  EXPECT_THAT(map->moves_from(NodeIndex(1)),
              UnorderedElementsAre(Field(&Move::heading_deg, DoubleEq(180.0)),
                                   Field(&Move::heading_deg, DoubleEq(90.0))));
}

TEST(WarehouseMapTest, FindArcWorksInBothDirections) {
  absl::StatusOr<WarehouseMap> map = WarehouseMap::Create("m", ThreeNodes(), TwoArcs(), {});
  ASSERT_THAT(map, IsOk());
  EXPECT_THAT(map->FindArc(NodeIndex(1), NodeIndex(2)), Optional(ArcIndex(1)));
  EXPECT_THAT(map->FindArc(NodeIndex(2), NodeIndex(1)), Optional(ArcIndex(1)));
  EXPECT_EQ(map->FindArc(NodeIndex(0), NodeIndex(2)), std::nullopt);
}

TEST(WarehouseMapTest, FindsStationById) {
  absl::StatusOr<WarehouseMap> map = WarehouseMap::Create(
      "m", ThreeNodes(), TwoArcs(), {{"A01", "c", StationKind::kLoading, 90.0}});
  ASSERT_THAT(map, IsOk());
  const Station* station = map->FindStation("A01");
  ASSERT_NE(station, nullptr);
  EXPECT_EQ(station->node, NodeIndex(2));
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
