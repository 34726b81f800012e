#include "core/plan/plan_svg.h"

#include <cstdlib>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace forklane::plan {
namespace {

using ::forklane::testing::IsOk;
using ::testing::HasSubstr;
using ::testing::Not;

map::ArcSpec Arc(std::string from, std::string to, bool two_way = true) {
  map::ArcSpec arc;
  arc.from = std::move(from);
  arc.to = std::move(to);
  arc.two_way = two_way;
  return arc;
}

map::StationSpec Station(std::string id, std::string node, map::StationKind kind) {
  map::StationSpec station;
  station.id = std::move(id);
  station.node = std::move(node);
  station.kind = kind;
  return station;
}

// A 50 m x 20 m floor: a corridor of three nodes, one station of each kind.
map::WarehouseMap Floor() {
  std::vector<map::NodeSpec> nodes = {{"w", 0, 0, map::NodeKind::kDepot},
                                      {"m", 25, 0, map::NodeKind::kShelf},
                                      {"e", 50, 0, map::NodeKind::kUnloading},
                                      {"n", 25, 20, map::NodeKind::kCharger}};
  std::vector<map::ArcSpec> arcs = {Arc("w", "m"), Arc("m", "e"), Arc("m", "n", false)};
  std::vector<map::StationSpec> stations = {
      Station("A01", "m", map::StationKind::kLoading),
      Station("PLATFORM-1", "e", map::StationKind::kUnloading),
      Station("DEPOT-1", "w", map::StationKind::kDepot),
      Station("CHARGER-1", "n", map::StationKind::kCharger)};
  absl::StatusOr<map::WarehouseMap> map = map::WarehouseMap::Create(
      "floor", std::move(nodes), std::move(arcs), std::move(stations));
  EXPECT_THAT(map, IsOk());
  return *std::move(map);
}

// A width x height 4-connected grid (node id "x,y" at column x, row y) in
// which the cells for which `blocked` holds have no node.
template <typename Blocked>
map::WarehouseMap Grid(int width, int height, Blocked blocked) {
  std::vector<map::NodeSpec> nodes;
  std::vector<map::ArcSpec> arcs;
  map::GridInfo grid{width, height, {}};
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (blocked(x, y)) {
        grid.cell_node.push_back(map::kNoNode);
        continue;
      }
      grid.cell_node.push_back(static_cast<map::NodeIndex>(nodes.size()));
      nodes.push_back({absl::StrCat(x, ",", y), static_cast<double>(x), static_cast<double>(y),
                       map::NodeKind::kAisle});
      if (x > 0 && !blocked(x - 1, y)) {
        arcs.push_back(Arc(absl::StrCat(x - 1, ",", y), absl::StrCat(x, ",", y)));
      }
      if (y > 0 && !blocked(x, y - 1)) {
        arcs.push_back(Arc(absl::StrCat(x, ",", y - 1), absl::StrCat(x, ",", y)));
      }
    }
  }
  absl::StatusOr<map::WarehouseMap> map =
      map::WarehouseMap::Create("grid", std::move(nodes), std::move(arcs), {});
  EXPECT_THAT(map, IsOk());
  map->set_grid(std::move(grid));
  return *std::move(map);
}

Waypoint At(double x, double y, double t) {
  Waypoint w;
  w.node = absl::StrCat(x, ",", y);
  w.x = x;
  w.y = y;
  w.arrive = t;
  w.depart = t;
  return w;
}

ForkliftPlan Route(std::string id, std::vector<Waypoint> waypoints) {
  return ForkliftPlan{std::move(id), std::nullopt, std::move(waypoints), std::nullopt};
}

Plan Forklifts(int n) {
  Plan plan;
  for (int i = 0; i < n; ++i) {
    plan.forklifts.push_back(Route(absl::StrCat("F", i), {At(0, 0, 0), At(25, 0, 25)}));
  }
  return plan;
}

int Count(absl::string_view text, absl::string_view needle) {
  int n = 0;
  for (size_t at = text.find(needle); at != absl::string_view::npos;
       at = text.find(needle, at + needle.size())) {
    ++n;
  }
  return n;
}

// Empty when `svg` is a single <svg> element with balanced tags and only the
// five predefined entities; otherwise what is wrong.
std::string XmlProblem(absl::string_view svg) {
  svg = absl::StripTrailingAsciiWhitespace(svg);
  if (!absl::StartsWith(svg, "<svg")) return "does not start with <svg";
  if (!absl::EndsWith(svg, "</svg>")) return "does not end with </svg>";
  std::vector<std::string> open;
  size_t i = 0;
  while (i < svg.size()) {
    if (svg[i] == '&') {
      bool known = false;
      for (absl::string_view entity : {"&amp;", "&lt;", "&gt;", "&quot;", "&apos;"}) {
        known = known || absl::StartsWith(svg.substr(i), entity);
      }
      if (!known) return absl::StrCat("bare & at ", i);
      ++i;
      continue;
    }
    if (svg[i] == '>') return absl::StrCat("bare > at ", i);
    if (svg[i] != '<') {
      ++i;
      continue;
    }
    if (i > 0 && open.empty()) return absl::StrCat("content after the root element at ", i);
    const size_t end = svg.find('>', i);
    if (end == absl::string_view::npos) return absl::StrCat("unterminated tag at ", i);
    absl::string_view tag = svg.substr(i + 1, end - i - 1);
    if (tag.find('<') != absl::string_view::npos) return absl::StrCat("< inside tag at ", i);
    if (absl::ConsumePrefix(&tag, "/")) {
      if (open.empty() || open.back() != tag) {
        return absl::StrCat("</", tag, "> closes ", open.empty() ? "nothing" : open.back());
      }
      open.pop_back();
    } else if (!absl::EndsWith(tag, "/")) {
      open.emplace_back(tag.substr(0, tag.find_first_of(" \n")));
    }
    i = end + 1;
  }
  if (!open.empty()) return absl::StrCat("<", open.back(), "> is never closed");
  return "";
}

// The value of attribute `name` of the element just before the first
// occurrence of `marker` (e.g. the circle whose <title> that is).
double Attribute(absl::string_view svg, absl::string_view marker, absl::string_view name) {
  const size_t at = svg.find(marker);
  EXPECT_NE(at, absl::string_view::npos) << marker;
  const size_t tag = svg.rfind('<', at - 1);
  const size_t attr = svg.find(absl::StrCat(" ", name, "=\""), tag);
  return std::atof(std::string(svg.substr(attr + name.size() + 3)).c_str());
}

TEST(PlanSvgTest, IsWellFormed) {
  Plan plan = Forklifts(3);
  plan.forklifts[1].failure = "no route";
  plan.forklifts[1].waypoints.resize(1);
  const std::string svg = PlanToSvg(Floor(), plan, {{25, 0, "vertex conflict at 'm'"}});

  EXPECT_EQ(XmlProblem(svg), "");
}

TEST(PlanSvgTest, IsSelfContained) {
  const std::string svg = PlanToSvg(Floor(), Forklifts(2), {});

  EXPECT_THAT(svg, Not(HasSubstr("href")));
  EXPECT_THAT(svg, Not(HasSubstr("url(")));
  EXPECT_THAT(svg, HasSubstr("version=\"1.1\""));
}

TEST(PlanSvgTest, DrawsOnePolylinePerPlannedForklift) {
  Plan plan = Forklifts(4);
  plan.forklifts[2].failure = "no route";
  plan.forklifts[2].waypoints.resize(1);
  plan.forklifts[3].waypoints.clear();
  plan.forklifts[3].failure = "unknown start";
  const std::string svg = PlanToSvg(Floor(), plan, {});

  EXPECT_EQ(Count(svg, "<polyline"), 2);
}

TEST(PlanSvgTest, UsesADistinctColourForEachForklift) {
  const std::string svg = PlanToSvg(Floor(), Forklifts(30), {});

  std::set<std::string> colours;
  for (size_t at = svg.find("<polyline"); at != std::string::npos;
       at = svg.find("<polyline", at + 1)) {
    const size_t stroke = svg.find("stroke=\"", at) + 8;
    colours.insert(svg.substr(stroke, 7));
  }
  EXPECT_EQ(colours.size(), 30u);
}

TEST(PlanSvgTest, DrawsMarksAsRedRingsWithTheirLabels) {
  const std::string svg =
      PlanToSvg(Floor(), Forklifts(1), {{25, 0, "F0 and F1 both at 'm'"}, {50, 0, "arc e-m"}});

  EXPECT_THAT(svg, HasSubstr("stroke=\"#e00000\""));
  EXPECT_THAT(svg, HasSubstr("<title>F0 and F1 both at &apos;m&apos;</title></circle>"));
  EXPECT_THAT(svg, HasSubstr("<title>arc e-m</title></circle>"));
}

TEST(PlanSvgTest, EscapesXmlSpecialCharactersInIds) {
  Plan plan;
  plan.forklifts.push_back(Route("<F&1>", {At(0, 0, 0), At(25, 0, 25)}));
  const std::string svg = PlanToSvg(Floor(), plan, {{0, 0, "a<b & c>d"}});

  EXPECT_THAT(svg, HasSubstr("&lt;F&amp;1&gt;"));
  EXPECT_THAT(svg, HasSubstr("a&lt;b &amp; c&gt;d"));
  EXPECT_THAT(svg, Not(HasSubstr("<F&1>")));
  EXPECT_EQ(XmlProblem(svg), "");
}

TEST(PlanSvgTest, LabelsStations) {
  const std::string svg = PlanToSvg(Floor(), Plan(), {});

  for (const char* id : {"A01", "PLATFORM-1", "DEPOT-1", "CHARGER-1"}) {
    EXPECT_THAT(svg, HasSubstr(absl::StrCat(">", id, "</text>")));
  }
}

TEST(PlanSvgTest, ColoursStationsByKind) {
  const std::string svg = PlanToSvg(Floor(), Plan(), {});

  std::set<std::string> fills;
  for (const char* id : {"A01", "PLATFORM-1", "DEPOT-1", "CHARGER-1"}) {
    const size_t title = svg.find(absl::StrCat("<title>", id, " ("));
    ASSERT_NE(title, std::string::npos) << id;
    const size_t fill = svg.rfind("fill=\"", title) + 6;
    fills.insert(svg.substr(fill, 7));
  }
  EXPECT_EQ(fills.size(), 4u);
}

TEST(PlanSvgTest, ShowsLegendForUpToThirtyForklifts) {
  const std::string svg = PlanToSvg(Floor(), Forklifts(30), {});

  EXPECT_THAT(svg, HasSubstr(">F29</text>"));
}

TEST(PlanSvgTest, OmitsLegendAboveThirtyForklifts) {
  const std::string svg = PlanToSvg(Floor(), Forklifts(31), {});

  EXPECT_THAT(svg, Not(HasSubstr(">F29</text>")));
  EXPECT_EQ(Count(svg, "<polyline"), 31);
}

TEST(PlanSvgTest, ScalesMapToAThousandPixelsWide) {
  // 50 m wide, no legend: 1000 px plus two 40 px margins; aspect kept.
  const std::string svg = PlanToSvg(Floor(), Plan(), {});

  EXPECT_THAT(svg, HasSubstr("width=\"1080\" height=\"480\""));
}

TEST(PlanSvgTest, DrawsFloorPlansWithYUp) {
  const std::string svg = PlanToSvg(Floor(), Plan(), {{25, 0, "low"}, {25, 20, "high"}});

  EXPECT_LT(Attribute(svg, "<title>high", "cy"), Attribute(svg, "<title>low", "cy"));
}

TEST(PlanSvgTest, DrawsGridsWithRowsDownwards) {
  const map::WarehouseMap grid = Grid(5, 5, [](int, int) { return false; });
  const std::string svg = PlanToSvg(grid, Plan(), {{2, 0, "row0"}, {2, 4, "row4"}});

  EXPECT_LT(Attribute(svg, "<title>row0", "cy"), Attribute(svg, "<title>row4", "cy"));
}

TEST(PlanSvgTest, DrawsEveryArcOfASmallMap) {
  const map::WarehouseMap grid = Grid(6, 4, [](int x, int y) { return x == 2 && y < 3; });
  const std::string svg = PlanToSvg(grid, Plan(), {});

  EXPECT_EQ(Count(svg, "<line"), grid.num_arcs());
}

TEST(PlanSvgTest, DrawsBlockedCellsInsteadOfArcsForBigGrids) {
  // 100 x 60 = 6000 cells; columns 10, 30, 50, 70 and 90 are shelves, blocked
  // from row 5 to row 54: one run per row and shelf.
  const auto shelf = [](int x, int y) { return x % 20 == 10 && y >= 5 && y < 55; };
  const map::WarehouseMap grid = Grid(100, 60, shelf);
  ASSERT_GT(grid.num_nodes(), 5000);
  const std::string svg = PlanToSvg(grid, Forklifts(1), {});

  EXPECT_EQ(Count(svg, "<line"), 0);
  // Background, grid area, the runs, the forklift's end square, its legend swatch.
  EXPECT_EQ(Count(svg, "<rect x="), 1 + 1 + 5 * 50 + 1 + 1);
  EXPECT_EQ(XmlProblem(svg), "");
}

}  // namespace
}  // namespace forklane::plan
