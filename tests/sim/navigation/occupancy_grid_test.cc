#include "sim/navigation/occupancy_grid.h"

#include "core/map/dimensions.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/sim/navigation/nav_test_maps.h"
#include "tests/testing/status_matchers.h"

namespace forklane::sim {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::HasSubstr;

// A 10 m aisle with the default config: corridor |y| <= 1.2, discs of 1.2 m
// at both ends, robot radius 0.5 m.
class GridTest : public ::testing::Test {
 protected:
  GridTest() : map_(LineMap(10.0)), grid_(*OccupancyGrid::Build(map_)) {}

  Cell At(double x, double y) const { return grid_.WorldToCell({x, y}); }

  map::WarehouseMap map_;
  OccupancyGrid grid_;
};

TEST_F(GridTest, CoversTheNodesBoundingBoxGrownByTheFreeSpaceAndMargin) {
  // Free space reaches 1.2 m past the nodes, then a 1 m margin: [-2.2, 12.2] x [-2.2, 2.2],
  // to within a cell on each side.
  const double res = grid_.resolution_m();
  const Point o = grid_.origin();
  EXPECT_LE(o.x, -2.2);
  EXPECT_GT(o.x, -2.2 - 2 * res);
  EXPECT_LE(o.y, -2.2);
  EXPECT_GT(o.y, -2.2 - 2 * res);
  EXPECT_GE(o.x + grid_.width() * res, 12.2);
  EXPECT_LT(o.x + grid_.width() * res, 12.2 + 2 * res);
  EXPECT_GE(o.y + grid_.height() * res, 2.2);
  EXPECT_LT(o.y + grid_.height() * res, 2.2 + 2 * res);
}

TEST_F(GridTest, NodesSitOnCellCentres) {
  const Point a = grid_.CellToWorld(At(0.0, 0.0));
  EXPECT_NEAR(a.x, 0.0, 1e-9);
  EXPECT_NEAR(a.y, 0.0, 1e-9);
  const Point b = grid_.CellToWorld(At(10.0, 0.0));
  EXPECT_NEAR(b.x, 10.0, 1e-9);
}

TEST_F(GridTest, WorldAndCellRoundTrip) {
  const Cell c{37, 12};
  EXPECT_EQ(grid_.WorldToCell(grid_.CellToWorld(c)), c);
  const Point p{3.14, -0.27};
  const Point centre = grid_.CellToWorld(grid_.WorldToCell(p));
  EXPECT_LE(std::abs(centre.x - p.x), grid_.resolution_m() / 2 + 1e-9);
  EXPECT_LE(std::abs(centre.y - p.y), grid_.resolution_m() / 2 + 1e-9);
}

TEST_F(GridTest, CorridorOfTheArcIsFree) {
  EXPECT_FALSE(grid_.Occupied(At(5.0, 0.0)));
  EXPECT_FALSE(grid_.Occupied(At(5.0, 1.2)));  // on the corridor's edge
  EXPECT_FALSE(grid_.Occupied(At(5.0, -1.2)));
  EXPECT_FALSE(grid_.Occupied(At(-1.2, 0.0)));  // A's disc
  EXPECT_FALSE(grid_.Occupied(At(10.8, 0.8)));  // B's disc (0.8 * sqrt 2 < 1.2)
}

TEST_F(GridTest, EverythingElseIsOccupied) {
  EXPECT_TRUE(grid_.Occupied(At(5.0, 1.3)));  // the rack beside the aisle
  EXPECT_TRUE(grid_.Occupied(At(5.0, -2.0)));
  EXPECT_TRUE(grid_.Occupied(At(-0.9, 0.9)));  // outside A's disc (1.27 m from A)
  EXPECT_TRUE(grid_.Occupied(At(-2.1, 0.0)));  // the margin
  EXPECT_TRUE(grid_.OccupiedByMap(At(5.0, 1.3)));
}

TEST_F(GridTest, CellsOutsideTheGridAreOccupiedAndBlocked) {
  EXPECT_TRUE(grid_.Occupied({-1, 0}));
  EXPECT_TRUE(grid_.Occupied({grid_.width(), 0}));
  EXPECT_TRUE(grid_.Blocked({0, grid_.height()}));
  EXPECT_FALSE(grid_.InBounds({0, -1}));
}

TEST_F(GridTest, InflationKeepsTheBodyOffTheRacks) {
  // The nearest rack cell centre is at y = 1.3: a 0.5 m body may centre at
  // y <= 0.7, not at 0.8.
  EXPECT_FALSE(grid_.Blocked(At(5.0, 0.0)));
  EXPECT_FALSE(grid_.Blocked(At(5.0, 0.7)));
  EXPECT_TRUE(grid_.Blocked(At(5.0, 0.8)));
  EXPECT_FALSE(grid_.Occupied(At(5.0, 0.8)));  // free, but not for the forklift's centre
  EXPECT_TRUE(grid_.Blocked(At(5.0, -0.8)));
}

TEST(GridInflationTest, ZeroRobotRadiusBlocksExactlyTheOccupiedCells) {
  GridConfig config;
  config.robot_radius_m = 0.0;
  const map::WarehouseMap map = LineMap(3.0);
  absl::StatusOr<OccupancyGrid> grid = OccupancyGrid::Build(map, config);
  ASSERT_THAT(grid, IsOk());
  int mismatches = 0;
  for (int y = 0; y < grid->height(); ++y) {
    for (int x = 0; x < grid->width(); ++x)
      mismatches += grid->Blocked({x, y}) != grid->Occupied({x, y});
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_FALSE(grid->Blocked(grid->WorldToCell({1.5, 1.2})));
}

TEST_F(GridTest, CircleObstacleOccupiesItsCellsAndIsInflated) {
  ASSERT_THAT(grid_.AddObstacle("pallet", CircleObstacle{{5.0, 0.0}, 0.2}), IsOk());
  EXPECT_TRUE(grid_.Occupied(At(5.0, 0.0)));
  EXPECT_TRUE(grid_.Occupied(At(5.2, 0.0)));
  EXPECT_FALSE(grid_.Occupied(At(5.3, 0.0)));
  EXPECT_FALSE(grid_.OccupiedByMap(At(5.0, 0.0)));
  // Configuration space: within 0.2 + 0.5 m of the centre.
  EXPECT_TRUE(grid_.Blocked(At(5.7, 0.0)));
  EXPECT_FALSE(grid_.Blocked(At(5.8, 0.0)));
  EXPECT_FALSE(grid_.Blocked(At(5.7, 0.0), /*include_obstacles=*/false));
}

TEST_F(GridTest, BoxObstacleOccupiesTheCellsInside) {
  ASSERT_THAT(grid_.AddObstacle("crate", BoxObstacle{{4.0, -0.5}, {4.5, 0.5}}), IsOk());
  EXPECT_TRUE(grid_.Occupied(At(4.0, -0.5)));
  EXPECT_TRUE(grid_.Occupied(At(4.5, 0.5)));
  EXPECT_FALSE(grid_.Occupied(At(4.6, 0.0)));
  EXPECT_TRUE(grid_.Blocked(At(5.0, 0.0)));  // 0.5 m from the box
  EXPECT_FALSE(grid_.Blocked(At(5.1, 0.0)));
}

TEST_F(GridTest, RemovingAnObstacleFreesItsCells) {
  ASSERT_THAT(grid_.AddObstacle("pallet", CircleObstacle{{5.0, 0.0}, 0.2}), IsOk());
  ASSERT_THAT(grid_.RemoveObstacle("pallet"), IsOk());
  EXPECT_FALSE(grid_.Occupied(At(5.0, 0.0)));
  EXPECT_FALSE(grid_.Blocked(At(5.0, 0.0)));
  EXPECT_TRUE(grid_.obstacles().empty());
}

TEST_F(GridTest, OverlappingObstaclesAreRemovedIndependently) {
  ASSERT_THAT(grid_.AddObstacle("one", CircleObstacle{{5.0, 0.0}, 0.3}), IsOk());
  ASSERT_THAT(grid_.AddObstacle("two", BoxObstacle{{4.9, -0.1}, {6.0, 0.1}}), IsOk());
  ASSERT_THAT(grid_.RemoveObstacle("one"), IsOk());
  EXPECT_TRUE(grid_.Occupied(At(5.0, 0.0)));    // still under "two"
  EXPECT_FALSE(grid_.Occupied(At(5.0, 0.25)));  // only "one" covered it
  ASSERT_THAT(grid_.RemoveObstacle("two"), IsOk());
  EXPECT_FALSE(grid_.Occupied(At(5.0, 0.0)));
}

TEST_F(GridTest, ObstaclesAreListedById) {
  ASSERT_THAT(grid_.AddObstacle("b", CircleObstacle{{2.0, 0.0}, 0.2}), IsOk());
  ASSERT_THAT(grid_.AddObstacle("a", CircleObstacle{{3.0, 0.0}, 0.2}), IsOk());
  ASSERT_EQ(grid_.obstacles().size(), 2u);
  EXPECT_EQ(grid_.obstacles().begin()->first, "a");
}

TEST_F(GridTest, RejectsADuplicateObstacleId) {
  ASSERT_THAT(grid_.AddObstacle("pallet", CircleObstacle{{5.0, 0.0}, 0.2}), IsOk());
  EXPECT_THAT(grid_.AddObstacle("pallet", CircleObstacle{{2.0, 0.0}, 0.2}),
              StatusIs(absl::StatusCode::kAlreadyExists, HasSubstr("'pallet'")));
}

TEST_F(GridTest, RemovingAnUnknownObstacleIsNotFound) {
  EXPECT_THAT(grid_.RemoveObstacle("ghost"),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("'ghost'")));
}

TEST_F(GridTest, RejectsACircleWithoutRadius) {
  EXPECT_THAT(grid_.AddObstacle("dot", CircleObstacle{{5.0, 0.0}, 0.0}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("obstacle 'dot'")));
  EXPECT_TRUE(grid_.obstacles().empty());
}

TEST_F(GridTest, RejectsAnInvertedBox) {
  EXPECT_THAT(grid_.AddObstacle("crate", BoxObstacle{{5.0, 0.0}, {4.0, 1.0}}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("obstacle 'crate'")));
}

TEST_F(GridTest, AnObstacleOffTheGridChangesNothing) {
  ASSERT_THAT(grid_.AddObstacle("far", CircleObstacle{{100.0, 100.0}, 1.0}), IsOk());
  EXPECT_FALSE(grid_.Blocked(At(5.0, 0.0)));
}

TEST(GridConfigTest, TheCorridorIsTheFleetsAndTheNodeDiscsHalfOfIt) {
  const GridConfig config;
  EXPECT_EQ(config.corridor_width_m, map::kCorridorWidthM);
  EXPECT_EQ(config.corridor_width_m, 2.4);
  EXPECT_EQ(config.node_radius_m, 1.2);
}

TEST(GridBuildTest, RejectsANonPositiveResolution) {
  GridConfig config;
  config.resolution_m = 0.0;
  EXPECT_THAT(OccupancyGrid::Build(LineMap(3.0), config),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("resolution_m")));
}

TEST(GridBuildTest, RejectsANegativeRobotRadius) {
  GridConfig config;
  config.robot_radius_m = -0.1;
  EXPECT_THAT(OccupancyGrid::Build(LineMap(3.0), config),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("robot_radius_m")));
}

TEST(GridBuildTest, RejectsAMapWithoutNodes) {
  const map::WarehouseMap empty = testing::MapOrDie("empty", {}, {});
  EXPECT_THAT(OccupancyGrid::Build(empty),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("map 'empty'")));
}

TEST(GridBuildTest, RejectsAGridOverTheCellLimit) {
  GridConfig config;
  config.resolution_m = 1e-3;  // 14 400 x 4 400 cells
  EXPECT_THAT(OccupancyGrid::Build(LineMap(10.0), config),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("exceeds the limit")));
}

TEST(CorridorTest, ContainsTheStripAlongTheSegmentAndTheEndDiscs) {
  const Corridor corridor{{0.0, 0.0}, {10.0, 0.0}, 1.0, 2.0};
  EXPECT_TRUE(corridor.Contains({5.0, 1.0}));
  EXPECT_FALSE(corridor.Contains({5.0, 1.1}));
  EXPECT_TRUE(corridor.Contains({10.0, 1.9}));  // B's disc
  EXPECT_FALSE(corridor.Contains({12.1, 0.0}));
}

}  // namespace
}  // namespace forklane::sim
