// Tests of the MovingAI import (.map grids and .scen scenarios): small inline
// grids for every rule and error, plus the real benchmark files in
// tests/testdata/movingai/ (and, when present, ../shared/benchmarks/movingai/).
#include "core/map/movingai.h"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "core/map/map_json.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace forklane::map {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::DoubleEq;
using ::testing::HasSubstr;
using ::testing::SizeIs;

// x:   0123
// y=0  .@G.
// y=1  S...
// y=2  @@.@
constexpr absl::string_view kGrid =
    "type octile\n"
    "height 3\n"
    "width 4\n"
    "map\n"
    ".@G.\n"
    "S...\n"
    "@@.@\n";

absl::StatusOr<WarehouseMap> ParseGrid(absl::string_view text) {
  return ParseMovingAiMap(text, "maps/tiny.map");
}

// kGrid as a map; the tests below need it to parse.
WarehouseMap GridMap() {
  absl::StatusOr<WarehouseMap> map = ParseGrid(kGrid);
  EXPECT_THAT(map, IsOk());
  return *std::move(map);
}

// A .scen line for kGrid: 4x3.
std::string ScenLine(int sx, int sy, int gx, int gy) {
  return absl::StrCat("0\ttiny.map\t4\t3\t", sx, "\t", sy, "\t", gx, "\t", gy, "\t3.5\n");
}

std::string ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Free cells and 4-adjacent free pairs of a .map file, counted straight from
// its text (independently of the importer).
struct GridCounts {
  int free_cells = 0;
  int adjacent_pairs = 0;
};

GridCounts CountGrid(absl::string_view text) {
  std::vector<std::string> rows;
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    if (line_number++ < 4) continue;  // type, height, width, map
    line = absl::StripTrailingAsciiWhitespace(line);
    if (!line.empty()) rows.emplace_back(line);
  }
  const auto free = [&rows](size_t r, size_t c) {
    if (r >= rows.size() || c >= rows[r].size()) return false;
    const char ch = rows[r][c];
    return ch == '.' || ch == 'G' || ch == 'S';
  };
  GridCounts counts;
  for (size_t r = 0; r < rows.size(); ++r) {
    for (size_t c = 0; c < rows[r].size(); ++c) {
      if (!free(r, c)) continue;
      ++counts.free_cells;
      counts.adjacent_pairs += (free(r, c + 1) ? 1 : 0) + (free(r + 1, c) ? 1 : 0);
    }
  }
  return counts;
}

// --- .map: the good path -------------------------------------------------------

TEST(MovingAiMapTest, MakesOneNodePerFreeCell) {
  const WarehouseMap map = GridMap();
  // Free: (0,0) (2,0) (3,0) (0,1) (1,1) (2,1) (3,1) (2,2).
  EXPECT_EQ(map.num_nodes(), 8);
  EXPECT_TRUE(map.FindNode("x2y0").has_value());  // 'G' is free
  EXPECT_TRUE(map.FindNode("x0y1").has_value());  // 'S' is free
  EXPECT_FALSE(map.FindNode("x1y0").has_value());
}

TEST(MovingAiMapTest, NodeXIsColumnAndYIsRow) {
  const WarehouseMap map = GridMap();
  const std::optional<NodeIndex> node = map.FindNode("x2y1");
  ASSERT_TRUE(node.has_value());
  EXPECT_DOUBLE_EQ(map.node(*node).x, 2.0);
  EXPECT_DOUBLE_EQ(map.node(*node).y, 1.0);
  EXPECT_EQ(map.node(*node).kind, NodeKind::kAisle);
}

TEST(MovingAiMapTest, FillsGridInfo) {
  const WarehouseMap map = GridMap();
  ASSERT_TRUE(map.grid().has_value());
  const GridInfo& grid = *map.grid();
  EXPECT_EQ(grid.width, 4);
  EXPECT_EQ(grid.height, 3);
  EXPECT_THAT(grid.cell_node, SizeIs(12));
  EXPECT_EQ(grid.NodeAt(2, 2), map.FindNode("x2y2"));
  EXPECT_EQ(grid.NodeAt(1, 0), kNoNode);
  EXPECT_EQ(grid.NodeAt(4, 0), kNoNode);
}

TEST(MovingAiMapTest, LinksFourNeighboursWithUnitTwoWayArcs) {
  const WarehouseMap map = GridMap();
  // Pairs: (2,0)-(3,0), (0,0)-(0,1), (2,0)-(2,1), (3,0)-(3,1),
  // (0,1)-(1,1), (1,1)-(2,1), (2,1)-(3,1), (2,1)-(2,2).
  ASSERT_EQ(map.num_arcs(), 8);
  for (const Arc& arc : map.arcs()) {
    EXPECT_DOUBLE_EQ(arc.length, 1.0);
    EXPECT_TRUE(arc.two_way);
  }
  const GridInfo& grid = *map.grid();
  EXPECT_TRUE(map.FindArc(grid.NodeAt(2, 1), grid.NodeAt(2, 2)).has_value());
  EXPECT_TRUE(map.FindArc(grid.NodeAt(1, 1), grid.NodeAt(0, 1)).has_value());
  // No diagonal arc, no arc through a blocked cell.
  EXPECT_FALSE(map.FindArc(grid.NodeAt(0, 0), grid.NodeAt(1, 1)).has_value());
  EXPECT_FALSE(map.FindArc(grid.NodeAt(0, 0), grid.NodeAt(2, 0)).has_value());
}

TEST(MovingAiMapTest, NamesMapAfterFileStem) {
  EXPECT_EQ(GridMap().name(), "tiny");
}

TEST(MovingAiMapTest, TreatsEveryOtherCharacterAsBlocked) {
  absl::StatusOr<WarehouseMap> map =
      ParseGrid("type octile\nheight 1\nwidth 7\nmap\n.@TOW.x\n");
  ASSERT_THAT(map, IsOk());
  EXPECT_EQ(map->num_nodes(), 2);
  EXPECT_EQ(map->num_arcs(), 0);
}

TEST(MovingAiMapTest, ToleratesCrlfAndTrailingWhitespace) {
  absl::StatusOr<WarehouseMap> map =
      ParseGrid("type octile \r\nheight 3\r\nwidth 4\t\r\nmap\r\n.@G.\r\nS... \r\n@@.@\r\n\r\n");
  ASSERT_THAT(map, IsOk());
  EXPECT_EQ(map->num_nodes(), 8);
  EXPECT_EQ(map->num_arcs(), 8);
}

TEST(MovingAiMapTest, AcceptsMissingFinalNewline) {
  absl::StatusOr<WarehouseMap> map = ParseGrid("type octile\nheight 1\nwidth 2\nmap\n..");
  ASSERT_THAT(map, IsOk());
  EXPECT_EQ(map->num_arcs(), 1);
}

// --- .map: errors ------------------------------------------------------------

TEST(MovingAiMapTest, RejectsMissingTypeLine) {
  EXPECT_THAT(ParseGrid("height 3\nwidth 4\nmap\n....\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/tiny.map:1: expected 'type <name>', got 'height 3'")));
}

TEST(MovingAiMapTest, RejectsMalformedHeight) {
  EXPECT_THAT(ParseGrid("type octile\nheight three\nwidth 4\nmap\n....\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/tiny.map:2: expected 'height <number>'")));
}

TEST(MovingAiMapTest, RejectsWidthBeforeHeight) {
  EXPECT_THAT(ParseGrid("type octile\nwidth 4\nheight 1\nmap\n....\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/tiny.map:2: expected 'height <number>', got 'width 4'")));
}

TEST(MovingAiMapTest, RejectsMissingMapLine) {
  EXPECT_THAT(ParseGrid("type octile\nheight 1\nwidth 4\n....\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/tiny.map:4: expected 'map', got '....'")));
}

TEST(MovingAiMapTest, RejectsTruncatedHeader) {
  EXPECT_THAT(ParseGrid("type octile\nheight 1"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/tiny.map:3: expected 'width <number>', got the end")));
}

TEST(MovingAiMapTest, RejectsAbsurdSize) {
  EXPECT_THAT(ParseGrid("type octile\nheight 3\nwidth 20000\nmap\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/tiny.map:3: width 20000 is out of range (1..10000)")));
}

TEST(MovingAiMapTest, RejectsZeroHeight) {
  EXPECT_THAT(ParseGrid("type octile\nheight 0\nwidth 3\nmap\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/tiny.map:2: height 0 is out of range")));
}

TEST(MovingAiMapTest, RejectsShortRow) {
  EXPECT_THAT(ParseGrid("type octile\nheight 3\nwidth 4\nmap\n....\n...\n....\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/tiny.map:6: grid row 1 has 3 cells, expected 4")));
}

TEST(MovingAiMapTest, RejectsLongRow) {
  EXPECT_THAT(ParseGrid("type octile\nheight 2\nwidth 4\nmap\n....\n.....\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/tiny.map:6: grid row 1 has 5 cells, expected 4")));
}

TEST(MovingAiMapTest, RejectsTooFewRows) {
  EXPECT_THAT(ParseGrid("type octile\nheight 3\nwidth 4\nmap\n....\n....\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/tiny.map: expected 3 grid rows after 'map', found 2")));
}

TEST(MovingAiMapTest, RejectsTextAfterTheGrid) {
  EXPECT_THAT(ParseGrid("type octile\nheight 1\nwidth 4\nmap\n....\n....\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/tiny.map:6: unexpected text after the 1 grid rows")));
}

TEST(MovingAiMapTest, RejectsGridWithNoFreeCell) {
  EXPECT_THAT(ParseGrid("type octile\nheight 2\nwidth 3\nmap\n@T@\nTTW\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("maps/tiny.map: the grid has no free cell")));
}

TEST(MovingAiMapTest, LoadReportsMissingFileAsNotFound) {
  EXPECT_THAT(LoadMovingAiMap("/nonexistent/dir/nope.map"),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("/nonexistent/dir/nope.map")));
}

// --- .scen ---------------------------------------------------------------------

TEST(MovingAiScenTest, ParsesAgents) {
  const WarehouseMap map = GridMap();
  absl::StatusOr<std::vector<ScenarioAgent>> agents = ParseMovingAiScen(
      absl::StrCat("version 1\n", ScenLine(0, 0, 2, 2), ScenLine(3, 1, 0, 1)), "t.scen", map);
  ASSERT_THAT(agents, IsOk());
  ASSERT_THAT(*agents, SizeIs(2));
  EXPECT_EQ((*agents)[0].start_x, 0);
  EXPECT_EQ((*agents)[0].goal_x, 2);
  EXPECT_EQ((*agents)[0].goal_y, 2);
  EXPECT_EQ((*agents)[1].start_x, 3);
  EXPECT_EQ((*agents)[1].start_y, 1);
  EXPECT_DOUBLE_EQ((*agents)[1].optimal_length, 3.5);
}

TEST(MovingAiScenTest, AcceptsVersionOnePointZeroSpacesAndTrailingEmptyLines) {
  const WarehouseMap map = GridMap();
  absl::StatusOr<std::vector<ScenarioAgent>> agents = ParseMovingAiScen(
      "version 1.0\r\n0 tiny.map 4 3  2 1 3 0 2\r\n\r\n\n", "t.scen", map);
  ASSERT_THAT(agents, IsOk());
  ASSERT_THAT(*agents, SizeIs(1));
  EXPECT_EQ((*agents)[0].start_x, 2);
  EXPECT_EQ((*agents)[0].goal_y, 0);
}

TEST(MovingAiScenTest, RejectsMissingVersionLine) {
  EXPECT_THAT(ParseMovingAiScen(ScenLine(0, 0, 2, 2), "t.scen", GridMap()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("t.scen:1: expected 'version 1'")));
}

TEST(MovingAiScenTest, RejectsMalformedLine) {
  EXPECT_THAT(ParseMovingAiScen(absl::StrCat("version 1\n", ScenLine(0, 0, 2, 2),
                                             "0\ttiny.map\t4\t3\t0\t0\t2\n"),
                                "t.scen", GridMap()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("t.scen:3: expected 9 fields")));
}

TEST(MovingAiScenTest, RejectsNonIntegerCoordinate) {
  EXPECT_THAT(ParseMovingAiScen("version 1\n0\ttiny.map\t4\t3\t0\t0.5\t2\t2\t3\n", "t.scen",
                                GridMap()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("t.scen:2: start y '0.5' is not an integer")));
}

TEST(MovingAiScenTest, RejectsBlockedStart) {
  EXPECT_THAT(ParseMovingAiScen(absl::StrCat("version 1\n", ScenLine(1, 0, 2, 2)), "t.scen",
                                GridMap()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("t.scen:2: start cell (1, 0) is blocked in map 'tiny'")));
}

TEST(MovingAiScenTest, RejectsBlockedGoal) {
  EXPECT_THAT(ParseMovingAiScen(absl::StrCat("version 1\n", ScenLine(0, 0, 3, 2)), "t.scen",
                                GridMap()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("t.scen:2: goal cell (3, 2) is blocked")));
}

TEST(MovingAiScenTest, RejectsStartOutsideGrid) {
  EXPECT_THAT(ParseMovingAiScen(absl::StrCat("version 1\n", ScenLine(4, 0, 2, 2)), "t.scen",
                                GridMap()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("t.scen:2: start cell (4, 0) is outside the 4x3 grid")));
}

TEST(MovingAiScenTest, RejectsSizeDifferentFromMap) {
  EXPECT_THAT(ParseMovingAiScen("version 1\n0\ttiny.map\t5\t3\t0\t0\t2\t2\t3\n", "t.scen",
                                GridMap()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("t.scen:2: map size 5x3 differs from map 'tiny', which is 4x3")));
}

TEST(MovingAiScenTest, WithoutGridChecksOnlyTheDeclaredBounds) {
  absl::StatusOr<WarehouseMap> plain =
      WarehouseMap::Create("plain", {{"a", 0.0, 0.0, NodeKind::kAisle}}, {}, {});
  ASSERT_THAT(plain, IsOk());
  // (1, 0) is blocked in kGrid, but this map has no grid to say so.
  EXPECT_THAT(ParseMovingAiScen(absl::StrCat("version 1\n", ScenLine(1, 0, 2, 2)), "t.scen",
                                *plain),
              IsOk());
  EXPECT_THAT(ParseMovingAiScen(absl::StrCat("version 1\n", ScenLine(0, 0, 2, 3)), "t.scen",
                                *plain),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("t.scen:2: goal cell (2, 3) is outside the 4x3 grid")));
}

// --- Real benchmark files -------------------------------------------------------

// A file of tests/testdata/movingai/.
std::string Testdata(absl::string_view name) {
  return absl::StrCat(FL_SOURCE_DIR, "/tests/testdata/movingai/", name);
}

TEST(MovingAiBenchmarkTest, LoadsRandom32MapWithEveryFreeCellAndAdjacency) {
  const std::string path = Testdata("random-32-32-20.map");
  const GridCounts expected = CountGrid(ReadTextFile(path));
  ASSERT_GT(expected.free_cells, 0) << "cannot read " << path;
  absl::StatusOr<WarehouseMap> map = LoadMovingAiMap(path);
  ASSERT_THAT(map, IsOk());
  EXPECT_EQ(map->name(), "random-32-32-20");
  EXPECT_EQ(map->num_nodes(), expected.free_cells);
  EXPECT_EQ(map->num_arcs(), expected.adjacent_pairs);
  ASSERT_TRUE(map->grid().has_value());
  EXPECT_EQ(map->grid()->width, 32);
  EXPECT_EQ(map->grid()->height, 32);
}

TEST(MovingAiBenchmarkTest, LoadsRandom32ScenarioWith409Agents) {
  absl::StatusOr<WarehouseMap> map = LoadMovingAiMap(Testdata("random-32-32-20.map"));
  ASSERT_THAT(map, IsOk());
  absl::StatusOr<std::vector<ScenarioAgent>> agents =
      LoadMovingAiScen(Testdata("random-32-32-20-random-1.scen"), *map);
  ASSERT_THAT(agents, IsOk());
  ASSERT_THAT(*agents, SizeIs(409));
  // First line: 7  random-32-32-20.map  32 32  5 16  31 24  31.31370850
  EXPECT_EQ((*agents)[0].start_x, 5);
  EXPECT_EQ((*agents)[0].start_y, 16);
  EXPECT_EQ((*agents)[0].goal_x, 31);
  EXPECT_EQ((*agents)[0].goal_y, 24);
  EXPECT_THAT((*agents)[0].optimal_length, DoubleEq(31.31370850));
}

TEST(MovingAiBenchmarkTest, LoadMapFileReadsRandom32AsGrid) {
  absl::StatusOr<WarehouseMap> map = LoadMapFile(Testdata("random-32-32-20.map"));
  ASSERT_THAT(map, IsOk());
  EXPECT_TRUE(map->grid().has_value());
}

TEST(MovingAiBenchmarkTest, LoadsSharedWarehouseMapWhenPresent) {
  const std::string path =
      FL_SOURCE_DIR "/../shared/benchmarks/movingai/warehouse-10-20-10-2-1.map";
  if (!std::filesystem::exists(path)) {
    GTEST_SKIP() << path << " is not present (shared/ is not beside this checkout)";
  }
  const GridCounts expected = CountGrid(ReadTextFile(path));
  absl::StatusOr<WarehouseMap> map = LoadMovingAiMap(path);
  ASSERT_THAT(map, IsOk());
  EXPECT_EQ(map->num_nodes(), expected.free_cells);
  EXPECT_EQ(map->num_arcs(), expected.adjacent_pairs);
  ASSERT_TRUE(map->grid().has_value());
  EXPECT_EQ(map->grid()->width, 161);
  EXPECT_EQ(map->grid()->height, 63);
}

}  // namespace
}  // namespace forklane::map
