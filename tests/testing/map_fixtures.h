// -----------------------------------------------------------------------------
// File: map_fixtures.h
// -----------------------------------------------------------------------------
//
// Small hand-drawn maps, motion models and inspection helpers shared by the
// routing tests. Maps built here are test input: invalid specs are a bug in
// the test, so the builders abort with the error instead of returning it.
#ifndef FORKLANE_TESTS_TESTING_MAP_FIXTURES_H_
#define FORKLANE_TESTS_TESTING_MAP_FIXTURES_H_

#include <optional>
#include <ostream>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/string_view.h"
#include "core/check/conflict_checker.h"
#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/routing/fleet_planner.h"
#include "core/routing/route.h"

namespace forklane::testing {

// WarehouseMap::Create, aborting the test program with its error message when
// the specs are invalid.
map::WarehouseMap MapOrDie(std::string name, std::vector<map::NodeSpec> nodes,
                           std::vector<map::ArcSpec> arcs,
                           std::vector<map::StationSpec> stations = {});

// Nodes `ids` 1 m apart on the x axis (ids[i] at x = i, y = 0), joined by
// two-way arcs of 1 m between neighbours.
map::WarehouseMap CorridorMap(const std::vector<std::string>& ids,
                              std::vector<map::StationSpec> stations = {});

// "x<c>y<r>": the id of the grid cell in column c, row r.
std::string GridNodeId(int x, int y);

// A 4-connected `width` x `height` grid: node "x<c>y<r>" at (c, r) for every
// cell not in `blocked` ({column, row} pairs), two-way 1 m arcs between
// neighbouring free cells, and `stations`. The map carries its GridInfo.
map::WarehouseMap GridMap(int width, int height,
                          const std::vector<std::pair<int, int>>& blocked = {},
                          std::vector<map::StationSpec> stations = {});

// A GridMap of random size, each side drawn in [min_side, max_side], with
// each cell blocked at `blocked_percent` percent, drawn from `rng` (width,
// height, then the cells row by row).
map::WarehouseMap RandomGridMap(std::mt19937& rng, int min_side, int max_side, int blocked_percent);

// The index of node `id`; aborts when the map has no such node.
map::NodeIndex NodeOf(const map::WarehouseMap& map, absl::string_view id);
// The arc joining nodes `a` and `b`; aborts when there is none.
map::ArcIndex ArcOf(const map::WarehouseMap& map, absl::string_view a, absl::string_view b);

// Motion models: 1 m/s, no load or unload time, no safety margin; turning is
// free (pure timing) or 5 deg/s (a 90-degree turn costs 18 s).
map::MotionModel FreeTurnMotion();
map::MotionModel SlowTurnMotion();

// The node ids a route visits, in order.
std::vector<std::string> NodesOf(const routing::Route& route, const map::WarehouseMap& map);
// Each step as "id[arrive,depart]" in ticks (ms), e.g. "B[1000,3000]".
std::vector<std::string> TimelineOf(const routing::Route& route, const map::WarehouseMap& map);

// Heading changes (> 1 degree) along `route`, counted from the geometry alone:
// from the start heading (absent: the first turn is free) along every arc,
// through the heading of every served stop that fixes one.
int CountTurns(const routing::Route& route, const map::WarehouseMap& map,
               std::optional<double> start_heading_deg, const std::vector<routing::Stop>& stops);

// The fleet's plan (FleetPlanner::ExportPlan) verified by the independent
// conflict checker.
check::CheckReport CheckFleet(const routing::FleetPlanner& fleet, const map::MotionModel& motion);
// One problem message per line ("" when the report is clean), for failure output.
std::string DescribeProblems(const check::CheckReport& report);

}  // namespace forklane::testing

namespace forklane::routing {
// Prints outcomes by name ("no_route_in_window") in test failure messages.
void PrintTo(PlanOutcome outcome, std::ostream* os);
}  // namespace forklane::routing

#endif  // FORKLANE_TESTS_TESTING_MAP_FIXTURES_H_
