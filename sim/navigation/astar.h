// -----------------------------------------------------------------------------
// File: astar.h
// -----------------------------------------------------------------------------
//
// A* on the occupancy grid's configuration space, the local path planner of
// Vivaldini et al. 2010 (section IV: "the routing system uses the A*
// algorithm in the local path planning"; Fig. 11: the path between two
// consecutive points of the route).
//
//   * Moves: 8-connected; a straight step costs the resolution, a diagonal
//     one sqrt(2) times it. A diagonal step is allowed only when both cells
//     it passes between are passable (no corner cutting), so the body never
//     slips between two blocked cells touching at a corner.
//   * Heuristic: the octile distance, exact on an empty grid and consistent,
//     so the first time the goal is expanded its cost is optimal. Ties on f
//     go to the larger g (deeper first), then to the lower cell index, so a
//     search is deterministic and on open ground expands little more than
//     the path.
//   * Passable cells: not blocked in configuration space (obstacles included
//     unless told otherwise) and, with a corridor, whose centre lies in the
//     corridor of the arc being driven, so that a detour around an
//     unexpected obstacle stays inside that aisle and never wanders through
//     another one.
//   * Smoothing: line-of-sight shortcutting (greedy string pulling): from
//     each kept cell, the path skips ahead while the straight segment between
//     cell centres crosses only passable cells (a segment through a cell
//     corner needs both cells beside it). The smoothed path is never longer
//     than the grid path.
//   * Effort: at most `max_expansions` cells are expanded, then the search
//     gives up (kExpansionLimit).
//
// The returned points start at the exact start position and end at the exact
// goal, with the centres of the kept cells between them (the first and last
// segments are checked from the start's and the goal's cell centres, at most
// half a cell away).
#ifndef FORKLANE_SIM_NAVIGATION_ASTAR_H_
#define FORKLANE_SIM_NAVIGATION_ASTAR_H_

#include <cstdint>
#include <optional>
#include <vector>

#include "sim/navigation/occupancy_grid.h"

namespace forklane::sim {

struct SearchOptions {
  // Restrict the search to the cells whose centres lie in this corridor.
  std::optional<Corridor> corridor;
  // false: plan as if no obstacle had been injected (the map alone).
  bool include_obstacles = true;
  // Cells expanded before the search gives up; a corridor of a 4 m arc at
  // 0.1 m holds about 1 500 cells.
  int64_t max_expansions = 200'000;
};

enum class PathStatus {
  kFound,
  kStartBlocked,    // the start cell is blocked or outside the corridor
  kGoalBlocked,     // the goal cell is blocked or outside the corridor
  kNoPath,          // every reachable cell expanded, goal not among them
  kExpansionLimit,  // gave up after max_expansions
};

struct PathResult {
  PathStatus status = PathStatus::kNoPath;
  // kFound: start, the kept cell centres, goal (see the file comment).
  std::vector<Point> points;
  double length_m = 0.0;       // of `points`
  double grid_length_m = 0.0;  // of the 8-connected cell path A* found (optimal on the grid)
  int64_t expansions = 0;      // cells expanded, <= max_expansions

  bool found() const { return status == PathStatus::kFound; }
};

// The shortest path from `start` to `goal` under `options`, smoothed.
PathResult FindPath(const OccupancyGrid& grid, Point start, Point goal,
                    const SearchOptions& options = {});

// True when every segment of the polyline `points` crosses only passable
// cells under `options` (the same test as the smoothing, between the cells
// containing consecutive points). A single point is clear when its cell is
// passable.
bool PathClear(const OccupancyGrid& grid, const std::vector<Point>& points,
               const SearchOptions& options = {});

}  // namespace forklane::sim

#endif  // FORKLANE_SIM_NAVIGATION_ASTAR_H_
