#include "sim/navigation/astar.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/sim/navigation/nav_test_maps.h"
#include "tests/testing/status_matchers.h"

namespace forklane::sim {
namespace {

using ::forklane::testing::IsOk;

// The smallest distance from `p` to any segment of `path`.
double Clearance(const std::vector<Point>& path, Point p) {
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 1; i < path.size(); ++i)
    best = std::min(best, DistanceToSegment(p, path[i - 1], path[i]));
  return best;
}

// A 10 m aisle A (0, 0) - B (10, 0), default config; searches in its corridor.
class AStarTest : public ::testing::Test {
 protected:
  AStarTest() : map_(LineMap(10.0)), grid_(*OccupancyGrid::Build(map_)) {
    in_corridor_.corridor = grid_.CorridorBetween(a_, b_);
  }

  const Point a_{0.0, 0.0};
  const Point b_{10.0, 0.0};
  map::WarehouseMap map_;
  OccupancyGrid grid_;
  SearchOptions in_corridor_;
};

TEST_F(AStarTest, FindsTheStraightPathOnAnEmptyCorridor) {
  const PathResult path = FindPath(grid_, a_, b_, in_corridor_);
  ASSERT_TRUE(path.found());
  EXPECT_NEAR(path.length_m, 10.0, 1e-9);
  EXPECT_NEAR(path.grid_length_m, 10.0, 1e-9);
  EXPECT_THAT(path.points, ::testing::ElementsAre(a_, b_));
}

TEST_F(AStarTest, OnOpenGroundExpandsLittleMoreThanThePath) {
  const PathResult path = FindPath(grid_, a_, b_, in_corridor_);
  ASSERT_TRUE(path.found());
  EXPECT_LE(path.expansions, 2 * 101);  // the path has 101 cells
}

TEST_F(AStarTest, GoesAroundAnObstacleThatLeavesRoom) {
  // Blocks y in [-0.4, 1.0] at x = 5 for the body; the aisle leaves it y >= -0.7.
  const CircleObstacle pallet{{5.0, 0.3}, 0.2};
  ASSERT_THAT(grid_.AddObstacle("pallet", pallet), IsOk());
  const PathResult path = FindPath(grid_, a_, b_, in_corridor_);
  ASSERT_TRUE(path.found());
  EXPECT_GT(path.length_m, 10.0 + 0.01);
  EXPECT_LE(path.length_m, path.grid_length_m + 1e-9);  // smoothing never lengthens
  // Clear of the obstacle by the robot radius, to within a cell.
  EXPECT_GE(Clearance(path.points, pallet.centre),
            pallet.radius_m + grid_.config().robot_radius_m - grid_.resolution_m());
  EXPECT_TRUE(PathClear(grid_, path.points, in_corridor_));
  for (const Point& p : path.points) EXPECT_TRUE(in_corridor_.corridor->Contains(p));
}

TEST_F(AStarTest, NoPathWhenAnObstacleFillsTheCorridor) {
  ASSERT_THAT(grid_.AddObstacle("wall", BoxObstacle{{4.8, -2.0}, {5.2, 2.0}}), IsOk());
  const PathResult path = FindPath(grid_, a_, b_, in_corridor_);
  EXPECT_EQ(path.status, PathStatus::kNoPath);
  EXPECT_TRUE(path.points.empty());
}

TEST_F(AStarTest, CanPlanAsIfNoObstacleHadBeenInjected) {
  ASSERT_THAT(grid_.AddObstacle("wall", BoxObstacle{{4.8, -2.0}, {5.2, 2.0}}), IsOk());
  SearchOptions map_only = in_corridor_;
  map_only.include_obstacles = false;
  EXPECT_TRUE(FindPath(grid_, a_, b_, map_only).found());
}

TEST_F(AStarTest, ReportsABlockedStart) {
  ASSERT_THAT(grid_.AddObstacle("pallet", CircleObstacle{{0.0, 0.0}, 0.3}), IsOk());
  EXPECT_EQ(FindPath(grid_, a_, b_, in_corridor_).status, PathStatus::kStartBlocked);
}

TEST_F(AStarTest, ReportsABlockedGoal) {
  ASSERT_THAT(grid_.AddObstacle("pallet", CircleObstacle{{10.0, 0.0}, 0.3}), IsOk());
  EXPECT_EQ(FindPath(grid_, a_, b_, in_corridor_).status, PathStatus::kGoalBlocked);
}

TEST_F(AStarTest, AStartOutsideTheCorridorCountsAsBlocked) {
  SearchOptions short_corridor;
  short_corridor.corridor = grid_.CorridorBetween({6.0, 0.0}, b_);
  EXPECT_EQ(FindPath(grid_, {2.0, 0.0}, b_, short_corridor).status, PathStatus::kStartBlocked);
}

TEST_F(AStarTest, GivesUpAtTheExpansionLimit) {
  SearchOptions limited = in_corridor_;
  limited.max_expansions = 20;
  const PathResult path = FindPath(grid_, a_, b_, limited);
  EXPECT_EQ(path.status, PathStatus::kExpansionLimit);
  EXPECT_EQ(path.expansions, 20);
}

TEST_F(AStarTest, PathClearSeesAnObstacleOnASegment) {
  EXPECT_TRUE(PathClear(grid_, {a_, b_}, in_corridor_));
  ASSERT_THAT(grid_.AddObstacle("pallet", CircleObstacle{{5.0, 0.3}, 0.2}), IsOk());
  EXPECT_FALSE(PathClear(grid_, {a_, b_}, in_corridor_));
  SearchOptions map_only = in_corridor_;
  map_only.include_obstacles = false;
  EXPECT_TRUE(PathClear(grid_, {a_, b_}, map_only));
}

TEST(AStarCorridorTest, TheCorridorKeepsADetourInItsAisle) {
  const map::WarehouseMap map = LoopMap();
  OccupancyGrid grid = *OccupancyGrid::Build(map);
  ASSERT_THAT(grid.AddObstacle("wall", BoxObstacle{{4.8, -2.0}, {5.2, 2.0}}), IsOk());
  const Point a{0.0, 0.0}, b{10.0, 0.0};
  // Anywhere on the grid, the way round is through the other aisle ...
  const PathResult anywhere = FindPath(grid, a, b);
  ASSERT_TRUE(anywhere.found());
  EXPECT_GT(anywhere.length_m, 18.0);  // 22 m along the arcs, less the corners cut
  EXPECT_LT(anywhere.length_m, 22.0);
  double highest = 0.0;
  for (const Point& p : anywhere.points) highest = std::max(highest, p.y);
  EXPECT_GT(highest, 5.0);  // through the aisle C - D
  // ... which the arc's corridor forbids.
  SearchOptions in_corridor;
  in_corridor.corridor = grid.CorridorBetween(a, b);
  EXPECT_EQ(FindPath(grid, a, b, in_corridor).status, PathStatus::kNoPath);
}

// Shortest 8-connected distances (no corner cutting) from `start` over the
// grid's configuration space: the brute-force reference for A*.
std::vector<double> Dijkstra(const OccupancyGrid& grid, Cell start) {
  const double res = grid.resolution_m();
  const auto index = [&](Cell c) {
    return static_cast<size_t>(c.y) * static_cast<size_t>(grid.width()) + static_cast<size_t>(c.x);
  };
  std::vector<double> dist(static_cast<size_t>(grid.width()) * static_cast<size_t>(grid.height()),
                           std::numeric_limits<double>::infinity());
  using Entry = std::pair<double, size_t>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open;
  dist[index(start)] = 0.0;
  open.push({0.0, index(start)});
  while (!open.empty()) {
    const auto [d, i] = open.top();
    open.pop();
    if (d > dist[i]) continue;
    const Cell c{static_cast<int>(i % static_cast<size_t>(grid.width())),
                 static_cast<int>(i / static_cast<size_t>(grid.width()))};
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const Cell n{c.x + dx, c.y + dy};
        if ((dx == 0 && dy == 0) || grid.Blocked(n)) continue;
        const bool diagonal = dx != 0 && dy != 0;
        if (diagonal && (grid.Blocked({c.x + dx, c.y}) || grid.Blocked({c.x, c.y + dy}))) continue;
        const double nd = d + (diagonal ? std::sqrt(2.0) * res : res);
        if (nd < dist[index(n)]) {
          dist[index(n)] = nd;
          open.push({nd, index(n)});
        }
      }
    }
  }
  return dist;
}

TEST(AStarOptimalityTest, MatchesDijkstraOnRandomGrids) {
  // A 3 m aisle with a wide free capsule, no inflation, a quarter-metre grid
  // strewn with one-cell crates.
  GridConfig config;
  config.resolution_m = 0.25;
  config.corridor_width_m = 4.0;
  config.node_radius_m = 0.0;
  config.margin_m = 0.5;
  config.robot_radius_m = 0.0;
  const map::WarehouseMap map = LineMap(3.0);
  std::mt19937 rng(20101013);
  std::bernoulli_distribution crate(0.3);
  int found = 0, unreachable = 0;
  for (int trial = 0; trial < 30; ++trial) {
    OccupancyGrid grid = *OccupancyGrid::Build(map, config);
    std::vector<Cell> free;
    for (int y = 0; y < grid.height(); ++y) {
      for (int x = 0; x < grid.width(); ++x) {
        if (grid.Blocked({x, y})) continue;
        if (crate(rng)) {
          const Point c = grid.CellToWorld({x, y});
          ASSERT_THAT(grid.AddObstacle(absl::StrCat("crate-", x, "-", y),
                                       BoxObstacle{{c.x - 0.1, c.y - 0.1}, {c.x + 0.1, c.y + 0.1}}),
                      IsOk());
        } else {
          free.push_back({x, y});
        }
      }
    }
    ASSERT_GE(free.size(), 2u);
    std::uniform_int_distribution<size_t> pick(0, free.size() - 1);
    for (int query = 0; query < 10; ++query) {
      const Cell s = free[pick(rng)];
      const Cell g = free[pick(rng)];
      const std::vector<double> dist = Dijkstra(grid, s);
      const double want = dist[static_cast<size_t>(g.y) * static_cast<size_t>(grid.width()) +
                               static_cast<size_t>(g.x)];
      const PathResult path = FindPath(grid, grid.CellToWorld(s), grid.CellToWorld(g));
      SCOPED_TRACE(absl::StrCat("trial ", trial, " query ", query, ": (", s.x, ",", s.y, ") -> (",
                                g.x, ",", g.y, ")"));
      if (std::isinf(want)) {
        EXPECT_EQ(path.status, PathStatus::kNoPath);
        ++unreachable;
      } else {
        ASSERT_TRUE(path.found());
        EXPECT_NEAR(path.grid_length_m, want, 1e-9);
        EXPECT_LE(path.length_m, path.grid_length_m + 1e-9);
        EXPECT_TRUE(PathClear(grid, path.points));
        ++found;
      }
    }
  }
  // Both outcomes were exercised.
  EXPECT_GT(found, 100);
  EXPECT_GT(unreachable, 0);
}

}  // namespace
}  // namespace forklane::sim
