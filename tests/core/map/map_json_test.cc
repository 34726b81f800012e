// Tests of the JSON map format (docs/map-format.md): one test per validation
// error, the defaults, the round trip through MapToJson, and file loading.
#include "core/map/map_json.h"

#include <fstream>
#include <sstream>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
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
using ::testing::StartsWith;

constexpr absl::string_view kSource = "maps/w.json";

// n1(0,0) -- n2(5,0) -- n3(5,5), both arcs two-way.
constexpr absl::string_view kNodes = R"(
    {"id": "n1", "x": 0, "y": 0},
    {"id": "n2", "x": 5, "y": 0, "kind": "intersection"},
    {"id": "n3", "x": 5, "y": 5, "kind": "shelf"})";
constexpr absl::string_view kArcs = R"(
    {"from": "n1", "to": "n2"},
    {"from": "n2", "to": "n3"})";

// A document with the given array contents; `stations` is left out when empty.
std::string Doc(absl::string_view nodes, absl::string_view arcs, absl::string_view stations = "") {
  std::string doc = absl::StrCat("{\n  \"nodes\": [", nodes, "],\n  \"arcs\": [", arcs, "]");
  if (!stations.empty()) absl::StrAppend(&doc, ",\n  \"stations\": [", stations, "]");
  absl::StrAppend(&doc, "\n}\n");
  return doc;
}

absl::StatusOr<WarehouseMap> Parse(absl::string_view text) { return ParseMapJson(text, kSource); }

// Writes `contents` to a fresh file in the test's temporary directory.
std::string WriteTempFile(absl::string_view name, absl::string_view contents) {
  const std::string path = absl::StrCat(::testing::TempDir(), "/map_json_test_", name);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << contents;
  return path;
}

std::string ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void ExpectSameMap(const WarehouseMap& a, const WarehouseMap& b) {
  EXPECT_EQ(a.name(), b.name());
  ASSERT_EQ(a.num_nodes(), b.num_nodes());
  for (NodeIndex i : a.node_indices()) {
    EXPECT_EQ(a.node(i).id, b.node(i).id);
    EXPECT_EQ(a.node(i).x, b.node(i).x) << a.node(i).id;
    EXPECT_EQ(a.node(i).y, b.node(i).y) << a.node(i).id;
    EXPECT_EQ(a.node(i).kind, b.node(i).kind) << a.node(i).id;
  }
  ASSERT_EQ(a.num_arcs(), b.num_arcs());
  for (ArcIndex i : a.arc_indices()) {
    EXPECT_EQ(a.arc(i).from, b.arc(i).from) << "arc " << i;
    EXPECT_EQ(a.arc(i).to, b.arc(i).to) << "arc " << i;
    EXPECT_EQ(a.arc(i).length, b.arc(i).length) << "arc " << i;
    EXPECT_EQ(a.arc(i).two_way, b.arc(i).two_way) << "arc " << i;
    EXPECT_EQ(a.arc(i).speed_limit, b.arc(i).speed_limit) << "arc " << i;
  }
  ASSERT_EQ(a.stations().size(), b.stations().size());
  for (size_t i = 0; i < a.stations().size(); ++i) {
    EXPECT_EQ(a.stations()[i].id, b.stations()[i].id);
    EXPECT_EQ(a.stations()[i].node, b.stations()[i].node);
    EXPECT_EQ(a.stations()[i].kind, b.stations()[i].kind);
    EXPECT_EQ(a.stations()[i].heading_deg, b.stations()[i].heading_deg);
  }
}

// --- Errors of the JSON layer ------------------------------------------------

TEST(MapJsonTest, RejectsMalformedJsonWithLineAndColumn) {
  // The stray comma is on line 2, column 13.
  EXPECT_THAT(Parse("{\n  \"nodes\": [,]\n}\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       StartsWith("maps/w.json:2:13: malformed JSON")));
}

TEST(MapJsonTest, RejectsTopLevelThatIsNotAnObject) {
  EXPECT_THAT(Parse("[]"), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("maps/w.json: top level: expected an object")));
}

TEST(MapJsonTest, RejectsMissingNodesArray) {
  EXPECT_THAT(Parse(R"({"arcs": []})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: nodes: missing (an array is required)")));
}

TEST(MapJsonTest, RejectsMissingArcsArray) {
  EXPECT_THAT(Parse(absl::StrCat(R"({"nodes": [)", kNodes, "]}")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: arcs: missing (an array is required)")));
}

TEST(MapJsonTest, RejectsNodeMissingX) {
  EXPECT_THAT(Parse(Doc(R"({"id": "n1", "x": 0, "y": 0}, {"id": "n2", "y": 1})", "")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: nodes[1].x: missing (a number is required)")));
}

TEST(MapJsonTest, RejectsNodeThatIsNotAnObject) {
  EXPECT_THAT(Parse(Doc(R"({"id": "n1", "x": 0, "y": 0}, 7)", "")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: nodes[1]: expected an object, got number")));
}

TEST(MapJsonTest, RejectsWrongType) {
  EXPECT_THAT(Parse(Doc(R"({"id": "n1", "x": "0", "y": 0})", "")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: nodes[0].x: expected a number, got string")));
}

TEST(MapJsonTest, RejectsWrongTypeOfTwoWay) {
  EXPECT_THAT(Parse(Doc(kNodes, R"({"from": "n1", "to": "n2", "two_way": "yes"})")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: arcs[0].two_way: expected true or false")));
}

TEST(MapJsonTest, RejectsEmptyNodeId) {
  EXPECT_THAT(Parse(Doc(R"({"id": "", "x": 0, "y": 0})", "")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: nodes[0].id: must not be empty")));
}

TEST(MapJsonTest, RejectsUnknownField) {
  EXPECT_THAT(Parse(Doc(kNodes, R"({"from": "n1", "to": "n2", "lenght": 5})")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: arcs[0].lenght: unknown field")));
}

TEST(MapJsonTest, RejectsUnknownTopLevelField) {
  EXPECT_THAT(Parse(R"({"nodes": [], "arcs": [], "station": []})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: station: unknown field")));
}

TEST(MapJsonTest, RejectsUnknownNodeKind) {
  EXPECT_THAT(
      Parse(Doc(R"({"id": "n1", "x": 0, "y": 0}, {"id": "n2", "x": 1, "y": 0},
                   {"id": "n3", "x": 2, "y": 0, "kind": "shelff"})",
                "")),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("maps/w.json: nodes[2].kind: unknown node kind 'shelff' (expected one "
                         "of: aisle, intersection, shelf, unloading, depot, charger)")));
}

TEST(MapJsonTest, RejectsUnknownStationKind) {
  EXPECT_THAT(Parse(Doc(kNodes, kArcs, R"({"id": "A01", "node": "n3", "kind": "shelf"})")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: stations[0].kind: unknown station kind 'shelf' "
                                 "(expected one of: loading, unloading, depot, charger)")));
}

TEST(MapJsonTest, RejectsStationWithoutKind) {
  EXPECT_THAT(Parse(Doc(kNodes, kArcs, R"({"id": "A01", "node": "n3"})")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: stations[0].kind: missing (a string is required)")));
}

// --- Errors of WarehouseMap::Create, prefixed with the source ---------------

TEST(MapJsonTest, RejectsDuplicateNodeId) {
  EXPECT_THAT(Parse(Doc(R"({"id": "n1", "x": 0, "y": 0}, {"id": "n1", "x": 1, "y": 0})", "")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: duplicate node id 'n1'")));
}

TEST(MapJsonTest, RejectsArcToUnknownNode) {
  EXPECT_THAT(Parse(Doc(kNodes, R"({"from": "n1", "to": "n2"}, {"from": "n2", "to": "n9"})")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: arc #1 'n2' -> 'n9' names unknown node 'n9'")));
}

TEST(MapJsonTest, RejectsSelfLoop) {
  EXPECT_THAT(Parse(Doc(kNodes, R"({"from": "n2", "to": "n2", "length": 1})")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: arc #0 'n2' -> 'n2' is a self-loop")));
}

TEST(MapJsonTest, RejectsNonPositiveLength) {
  EXPECT_THAT(Parse(Doc(kNodes, R"({"from": "n1", "to": "n2", "length": 0})")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: arc #0 'n1' -> 'n2' has length 0 m")));
}

TEST(MapJsonTest, RejectsZeroLengthByCoincidentNodes) {
  EXPECT_THAT(Parse(Doc(R"({"id": "p", "x": 2, "y": 3}, {"id": "q", "x": 2, "y": 3})",
                        R"({"from": "p", "to": "q"})")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: arc #0 'p' -> 'q' has length 0 m; a length must be "
                                 "a finite number > 0 (the two nodes are at the same position")));
}

TEST(MapJsonTest, RejectsNegativeSpeedLimit) {
  EXPECT_THAT(Parse(Doc(kNodes, R"({"from": "n1", "to": "n2", "speed_limit": -0.5})")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: arc #0 'n1' -> 'n2' has speed limit -0.5 m/s")));
}

TEST(MapJsonTest, RejectsDuplicateArc) {
  EXPECT_THAT(Parse(Doc(kNodes, R"({"from": "n1", "to": "n2", "two_way": false},
                                   {"from": "n2", "to": "n1", "two_way": false})")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: arc #1 'n2' -> 'n1' duplicates another arc")));
}

TEST(MapJsonTest, RejectsStationOnUnknownNode) {
  EXPECT_THAT(Parse(Doc(kNodes, kArcs, R"({"id": "A01", "node": "n7", "kind": "loading"})")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: station 'A01' is on unknown node 'n7'")));
}

TEST(MapJsonTest, RejectsStationOnUnreachedNode) {
  // n1 -> n2 is one-way, so no arc enters n1.
  EXPECT_THAT(Parse(Doc(kNodes, R"({"from": "n1", "to": "n2", "two_way": false})",
                        R"({"id": "D1", "node": "n1", "kind": "depot"})")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: station 'D1' is on node 'n1', which no arc "
                                 "reaches")));
}

TEST(MapJsonTest, RejectsDuplicateStationId) {
  EXPECT_THAT(Parse(Doc(kNodes, kArcs,
                        R"({"id": "A01", "node": "n2", "kind": "loading"},
                           {"id": "A01", "node": "n3", "kind": "unloading"})")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/w.json: duplicate station id 'A01'")));
}

// --- The good path -----------------------------------------------------------

TEST(MapJsonTest, ParsesNodesInFileOrder) {
  absl::StatusOr<WarehouseMap> map = Parse(Doc(kNodes, kArcs));
  ASSERT_THAT(map, IsOk());
  ASSERT_EQ(map->num_nodes(), 3);
  EXPECT_EQ(map->node(NodeIndex(2)).id, "n3");
  EXPECT_DOUBLE_EQ(map->node(NodeIndex(2)).x, 5.0);
  EXPECT_DOUBLE_EQ(map->node(NodeIndex(2)).y, 5.0);
  EXPECT_EQ(map->node(NodeIndex(2)).kind, NodeKind::kShelf);
  EXPECT_EQ(map->num_arcs(), 2);
}

TEST(MapJsonTest, DefaultsNodeKindToAisle) {
  absl::StatusOr<WarehouseMap> map = Parse(Doc(kNodes, kArcs));
  ASSERT_THAT(map, IsOk());
  EXPECT_EQ(map->node(NodeIndex(0)).kind, NodeKind::kAisle);
}

TEST(MapJsonTest, DefaultsNameToFileStem) {
  absl::StatusOr<WarehouseMap> map = Parse(Doc(kNodes, kArcs));
  ASSERT_THAT(map, IsOk());
  EXPECT_EQ(map->name(), "w");
}

TEST(MapJsonTest, ReadsNameAndIgnoresDescription) {
  absl::StatusOr<WarehouseMap> map = Parse(absl::StrCat(
      R"({"name": "paper-warehouse", "description": "Fig. 3", "nodes": [)", kNodes,
      R"(], "arcs": [)", kArcs, "]}"));
  ASSERT_THAT(map, IsOk());
  EXPECT_EQ(map->name(), "paper-warehouse");
}

TEST(MapJsonTest, DefaultsLengthToEuclideanDistance) {
  absl::StatusOr<WarehouseMap> map = Parse(Doc(R"({"id": "a", "x": 1, "y": 1},
                                                  {"id": "b", "x": 4, "y": 5})",
                                               R"({"from": "a", "to": "b"})"));
  ASSERT_THAT(map, IsOk());
  EXPECT_DOUBLE_EQ(map->arc(ArcIndex(0)).length, 5.0);
}

TEST(MapJsonTest, ExplicitLengthOverridesGeometry) {
  absl::StatusOr<WarehouseMap> map =
      Parse(Doc(kNodes, R"({"from": "n1", "to": "n2", "length": 7.5, "speed_limit": 0.5})"));
  ASSERT_THAT(map, IsOk());
  EXPECT_DOUBLE_EQ(map->arc(ArcIndex(0)).length, 7.5);
  EXPECT_THAT(map->arc(ArcIndex(0)).speed_limit, Optional(DoubleEq(0.5)));
}

TEST(MapJsonTest, ArcsAreTwoWayByDefault) {
  absl::StatusOr<WarehouseMap> map = Parse(Doc(kNodes, kArcs));
  ASSERT_THAT(map, IsOk());
  EXPECT_TRUE(map->arc(ArcIndex(0)).two_way);
  EXPECT_THAT(map->moves_from(NodeIndex(1)), ::testing::SizeIs(2));
}

TEST(MapJsonTest, OneWayArcMovesOnlyForward) {
  absl::StatusOr<WarehouseMap> map = Parse(Doc(
      kNodes, R"({"from": "n1", "to": "n2"}, {"from": "n2", "to": "n3", "two_way": false})"));
  ASSERT_THAT(map, IsOk());
  EXPECT_FALSE(map->arc(ArcIndex(1)).two_way);
  EXPECT_TRUE(map->moves_from(NodeIndex(2)).empty());
  EXPECT_THAT(map->moves_into(NodeIndex(2)), ElementsAre(Field(&Move::to, NodeIndex(1))));
  EXPECT_THAT(map->moves_from(NodeIndex(1)), ::testing::Contains(Field(&Move::to, NodeIndex(2))));
  EXPECT_THAT(map->moves_into(NodeIndex(1)),
              ::testing::Not(::testing::Contains(Field(&Move::to, NodeIndex(2)))));
}

TEST(MapJsonTest, FindArcWorksInBothDirections) {
  absl::StatusOr<WarehouseMap> map = Parse(Doc(kNodes, kArcs));
  ASSERT_THAT(map, IsOk());
  const NodeIndex n2 = *map->FindNode("n2");
  const NodeIndex n3 = *map->FindNode("n3");
  EXPECT_THAT(map->FindArc(n2, n3), Optional(ArcIndex(1)));
  EXPECT_THAT(map->FindArc(n3, n2), Optional(ArcIndex(1)));
  EXPECT_EQ(map->FindArc(*map->FindNode("n1"), n3), std::nullopt);
}

TEST(MapJsonTest, StationsAreOptional) {
  absl::StatusOr<WarehouseMap> map = Parse(Doc(kNodes, kArcs));
  ASSERT_THAT(map, IsOk());
  EXPECT_TRUE(map->stations().empty());
}

TEST(MapJsonTest, ReadsStationKindAndHeading) {
  absl::StatusOr<WarehouseMap> map =
      Parse(Doc(kNodes, kArcs,
                R"({"id": "A01", "node": "n3", "kind": "loading", "heading_deg": 90},
                   {"id": "F", "node": "n1", "kind": "unloading"})"));
  ASSERT_THAT(map, IsOk());
  const Station* a01 = map->FindStation("A01");
  ASSERT_NE(a01, nullptr);
  EXPECT_EQ(a01->node, NodeIndex(2));
  EXPECT_EQ(a01->kind, StationKind::kLoading);
  EXPECT_THAT(a01->heading_deg, Optional(DoubleEq(90.0)));
  const Station* f = map->FindStation("F");
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->kind, StationKind::kUnloading);
  EXPECT_EQ(f->heading_deg, std::nullopt);
}

// --- MapToJson -----------------------------------------------------------------

constexpr absl::string_view kRichMap = R"({
  "name": "paper-warehouse",
  "nodes": [
    {"id": "d1", "x": 0.0, "y": 0.0, "kind": "depot"},
    {"id": "n1", "x": 2.5, "y": 0.0},
    {"id": "n2", "x": 2.5, "y": 3.1, "kind": "intersection"},
    {"id": "s1", "x": 0.1, "y": 3.1, "kind": "shelf"},
    {"id": "c1", "x": -1.0, "y": 0.0, "kind": "charger"}
  ],
  "arcs": [
    {"from": "d1", "to": "n1"},
    {"from": "n1", "to": "n2", "two_way": false, "speed_limit": 0.3},
    {"from": "n2", "to": "s1", "length": 2.75},
    {"from": "c1", "to": "d1"}
  ],
  "stations": [
    {"id": "A01", "node": "s1", "kind": "loading", "heading_deg": 90},
    {"id": "F", "node": "n2", "kind": "unloading"},
    {"id": "D", "node": "d1", "kind": "depot", "heading_deg": -180},
    {"id": "C", "node": "c1", "kind": "charger"}
  ]
})";

TEST(MapJsonTest, RoundTripsThroughMapToJson) {
  absl::StatusOr<WarehouseMap> original = Parse(kRichMap);
  ASSERT_THAT(original, IsOk());
  absl::StatusOr<WarehouseMap> copy = ParseMapJson(MapToJson(*original), "copy.json");
  ASSERT_THAT(copy, IsOk());
  ExpectSameMap(*original, *copy);
}

TEST(MapJsonTest, RoundTripKeepsEmptyName) {
  absl::StatusOr<WarehouseMap> original =
      WarehouseMap::Create("", {{"a", 0.0, 0.0, NodeKind::kAisle}}, {}, {});
  ASSERT_THAT(original, IsOk());
  absl::StatusOr<WarehouseMap> copy = ParseMapJson(MapToJson(*original), "copy.json");
  ASSERT_THAT(copy, IsOk());
  EXPECT_EQ(copy->name(), "");
}

TEST(MapJsonTest, MapToJsonWritesSectionsInOrderWithTwoSpaceIndent) {
  absl::StatusOr<WarehouseMap> map = Parse(kRichMap);
  ASSERT_THAT(map, IsOk());
  const std::string text = MapToJson(*map);
  const size_t name = text.find("\n  \"name\": \"paper-warehouse\"");
  const size_t nodes = text.find("\n  \"nodes\": [");
  const size_t arcs = text.find("\n  \"arcs\": [");
  const size_t stations = text.find("\n  \"stations\": [");
  ASSERT_NE(name, std::string::npos) << text;
  ASSERT_NE(nodes, std::string::npos) << text;
  ASSERT_NE(arcs, std::string::npos) << text;
  ASSERT_NE(stations, std::string::npos) << text;
  EXPECT_LT(name, nodes);
  EXPECT_LT(nodes, arcs);
  EXPECT_LT(arcs, stations);
  // One object a line, fields in documented order.
  EXPECT_THAT(text,
              HasSubstr("\n    {\"id\": \"d1\", \"x\": 0.0, \"y\": 0.0, \"kind\": \"depot\"},\n"));
  EXPECT_THAT(text, HasSubstr("\n    {\"from\": \"n1\", \"to\": \"n2\", \"length\": 3.1, "
                              "\"two_way\": false, \"speed_limit\": 0.3},\n"));
}

TEST(MapJsonTest, MapToJsonWritesDefaultedLengths) {
  absl::StatusOr<WarehouseMap> map = Parse(Doc(R"({"id": "a", "x": 0, "y": 0},
                                                  {"id": "b", "x": 3, "y": 4})",
                                               R"({"from": "a", "to": "b"})"));
  ASSERT_THAT(map, IsOk());
  EXPECT_THAT(MapToJson(*map), HasSubstr("\"length\": 5.0"));
}

TEST(MapJsonTest, DocumentedExampleParses) {
  const std::string doc = ReadTextFile(FL_SOURCE_DIR "/docs/map-format.md");
  const size_t begin = doc.find("```json\n");
  ASSERT_NE(begin, std::string::npos) << "no JSON example in docs/map-format.md";
  const size_t end = doc.find("```", begin + 8);
  ASSERT_NE(end, std::string::npos);
  absl::StatusOr<WarehouseMap> map =
      ParseMapJson(doc.substr(begin + 8, end - begin - 8), "map-format.md");
  ASSERT_THAT(map, IsOk());
  EXPECT_EQ(map->name(), "paper-warehouse");
  EXPECT_EQ(map->num_nodes(), 6);
  EXPECT_EQ(map->num_arcs(), 6);
  EXPECT_THAT(map->stations(), ::testing::SizeIs(4));
}

// --- Files -------------------------------------------------------------------

TEST(MapJsonTest, LoadMapJsonReportsMissingFileAsNotFound) {
  EXPECT_THAT(LoadMapJson("/nonexistent/dir/nope.json"),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("/nonexistent/dir/nope.json")));
}

TEST(MapJsonTest, LoadMapJsonNamesThePathInErrors) {
  const std::string path = WriteTempFile("bad_kind.json", Doc(R"({"id": "a", "x": 0, "y": 0,
                                                                 "kind": "dock"})", ""));
  EXPECT_THAT(LoadMapJson(path), StatusIs(absl::StatusCode::kInvalidArgument,
                                          HasSubstr(absl::StrCat(path, ": nodes[0].kind"))));
}

TEST(MapJsonTest, LoadMapFileReadsJsonByDefault) {
  const std::string path = WriteTempFile("hall.json", Doc(kNodes, kArcs));
  absl::StatusOr<WarehouseMap> map = LoadMapFile(path);
  ASSERT_THAT(map, IsOk());
  EXPECT_EQ(map->name(), "map_json_test_hall");
  EXPECT_EQ(map->num_nodes(), 3);
  EXPECT_FALSE(map->grid().has_value());
}

TEST(MapJsonTest, LoadMapFileReadsDotMapAsMovingAiGrid) {
  const std::string path = WriteTempFile("tiny.map", "type octile\nheight 1\nwidth 3\nmap\n..@\n");
  absl::StatusOr<WarehouseMap> map = LoadMapFile(path);
  ASSERT_THAT(map, IsOk());
  EXPECT_EQ(map->num_nodes(), 2);
  EXPECT_EQ(map->num_arcs(), 1);
  ASSERT_TRUE(map->grid().has_value());
  EXPECT_EQ(map->grid()->width, 3);
}

}  // namespace
}  // namespace forklane::map
