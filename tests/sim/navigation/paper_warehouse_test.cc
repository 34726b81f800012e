// The navigation layer on the paper's warehouse (sim/scenarios/README.md).
// The tests print the measured figures quoted in docs/navigation.md; they
// assert behaviour, never times.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/map/map_json.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "sim/navigation/astar.h"
#include "sim/navigation/local_planner.h"
#include "sim/navigation/occupancy_grid.h"
#include "tests/testing/status_matchers.h"

namespace forklane::sim {
namespace {

using ::forklane::testing::IsOk;
using Clock = std::chrono::steady_clock;

double MillisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

class PaperWarehouseTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    absl::StatusOr<map::WarehouseMap> loaded =
        map::LoadMapJson(std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json");
    ASSERT_THAT(loaded, IsOk());
    map_ = new map::WarehouseMap(*std::move(loaded));
  }
  static void TearDownTestSuite() {
    delete map_;
    map_ = nullptr;
  }

  Point At(map::NodeIndex n) const { return {map_->node(n).x, map_->node(n).y}; }

  static map::WarehouseMap* map_;
};

map::WarehouseMap* PaperWarehouseTest::map_ = nullptr;

TEST_F(PaperWarehouseTest, GridBuildsWithEveryNodeFreeForTheForklift) {
  constexpr int kBuilds = 5;
  const Clock::time_point start = Clock::now();
  absl::StatusOr<OccupancyGrid> grid;
  for (int i = 0; i < kBuilds; ++i) grid = OccupancyGrid::Build(*map_);
  const double build_ms = MillisecondsSince(start) / kBuilds;
  ASSERT_THAT(grid, IsOk());
  // The nodes' 47 x 24 m box with 2.2 m around it (1.2 m of free space, 1 m
  // of margin), plus the cells' overhang, at 0.1 m.
  const double res = grid->resolution_m();
  EXPECT_GE(grid->width() * res, 47.0 + 2 * 2.2);
  EXPECT_LE(grid->width() * res, 47.0 + 2 * 2.2 + 3 * res);
  EXPECT_GE(grid->height() * res, 24.0 + 2 * 2.2);
  EXPECT_LE(grid->height() * res, 24.0 + 2 * 2.2 + 3 * res);
  int free_cells = 0, reachable_cells = 0;
  for (int y = 0; y < grid->height(); ++y) {
    for (int x = 0; x < grid->width(); ++x) {
      free_cells += !grid->Occupied({x, y});
      reachable_cells += !grid->Blocked({x, y});
    }
  }
  for (map::NodeIndex n : map_->node_indices()) {
    EXPECT_FALSE(grid->Blocked(grid->WorldToCell(At(n)))) << map_->node(n).id;
  }
  std::printf(
      "[ figures  ] paper warehouse grid: %d x %d cells at %.2f m (%d cells), %d free, "
      "%d free for the forklift's centre; build %.2f ms\n",
      grid->width(), grid->height(), grid->resolution_m(), grid->width() * grid->height(),
      free_cells, reachable_cells, build_ms);
}

TEST_F(PaperWarehouseTest, AStarConnectsTheEndsOfEveryArcInsideItsCorridor) {
  const OccupancyGrid grid = *OccupancyGrid::Build(*map_);
  constexpr int kRounds = 20;
  int64_t expansions = 0;
  int64_t most_expansions = 0;
  const Clock::time_point start = Clock::now();
  for (int round = 0; round < kRounds; ++round) {
    for (const map::Arc& arc : map_->arcs()) {
      SearchOptions options;
      options.corridor = grid.CorridorBetween(At(arc.from), At(arc.to));
      const PathResult path = FindPath(grid, At(arc.from), At(arc.to), options);
      if (round == 0) {
        const std::string name =
            absl::StrCat(map_->node(arc.from).id, " -> ", map_->node(arc.to).id);
        ASSERT_TRUE(path.found()) << name;
        // Straight aisles: the path is the arc's straight segment.
        EXPECT_NEAR(path.length_m, Distance(At(arc.from), At(arc.to)), 1e-9) << name;
      }
      expansions += path.expansions;
      most_expansions = std::max(most_expansions, path.expansions);
    }
  }
  const double per_arc_us = MillisecondsSince(start) * 1000.0 / (kRounds * map_->num_arcs());
  std::printf(
      "[ figures  ] A* per arc (in its corridor, no obstacle): %.1f us, %.1f expansions "
      "on average, %lld at most, over %d arcs\n",
      per_arc_us, static_cast<double>(expansions) / (kRounds * map_->num_arcs()),
      static_cast<long long>(most_expansions), map_->num_arcs());
}

TEST_F(PaperWarehouseTest, ALocalPlanGoesAroundAPalletInAnAisle) {
  OccupancyGrid grid = *OccupancyGrid::Build(*map_);
  // Aisle 2 (y = 9) between shelves B-01 (9, 9) and B-02 (13, 9): a pallet
  // left on the north half of the lane.
  const map::NodeIndex from = *map_->FindNode("B-01");
  const map::NodeIndex to = *map_->FindNode("B-02");
  ASSERT_THAT(grid.AddObstacle("pallet", CircleObstacle{{11.0, 9.4}, 0.2}), IsOk());
  LocalPlanRequest request;
  request.now = 100'000;
  request.position = At(from);
  request.speed_mps = 1.0;
  request.arc_start = At(from);
  request.next = {At(to), 104'500, 109'500};
  constexpr int kPlans = 200;
  absl::StatusOr<LocalPlan> plan;
  const Clock::time_point start = Clock::now();
  for (int i = 0; i < kPlans; ++i) plan = PlanLocal(grid, request);
  const double per_plan_us = MillisecondsSince(start) * 1000.0 / kPlans;
  ASSERT_THAT(plan, IsOk());
  EXPECT_EQ(plan->problem, NavProblem::kNone);
  EXPECT_TRUE(plan->detoured);
  const Corridor corridor = grid.CorridorBetween(At(from), At(to));
  for (const Point& p : plan->path) EXPECT_TRUE(corridor.Contains(p));
  std::printf(
      "[ figures  ] local plan with a detour on a 4 m arc: %.1f us; path %.3f m "
      "(detour +%.3f m), cruise %.3f m/s\n",
      per_plan_us, plan->path_length_m, plan->detour_m, plan->speed_mps);
}

}  // namespace
}  // namespace forklane::sim
