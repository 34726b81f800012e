// -----------------------------------------------------------------------------
// File: occupancy_grid.h
// -----------------------------------------------------------------------------
//
// The forklift's metric map for local navigation (Vivaldini et al. 2010,
// section IV: "the routing system uses the A* algorithm in the local path
// planning"; Fig. 4: the local navigation runs on board beside the
// auto-localization). The router plans on the topological map (nodes and
// arcs); the local planner needs the space between them. The JSON map has no
// shelves or walls, so the grid derives them: the free space is the union of
// a corridor of `corridor_width_m` centred on every arc and a disc of
// `node_radius_m` at every node; every other cell is occupied (racks, walls).
// On the paper warehouse (3 m aisles between 3 m racks) the default 2.4 m
// corridor leaves the aisle's 0.3 m on each side to the racks.
//
// Layers, all over the same cells:
//   * map occupancy: fixed when the grid is built;
//   * injected obstacles (issue 4's fault "an obstacle at a position"): circles
//     and axis-aligned boxes, added and removed by id;
//   * configuration space: the cells where the centre of a disc-shaped
//     forklift body of `robot_radius_m` cannot stand, so that a path of points
//     through free configuration-space cells keeps the whole body clear. A
//     cell is blocked by the map when its centre is within robot_radius_m of
//     the centre of an occupied map cell, and blocked by an obstacle when its
//     centre is within robot_radius_m of the obstacle's shape.
// The grid covers the bounding box of the map's nodes grown by the free
// space's reach (max of half the corridor width and the node radius) plus
// `margin_m`, so the free space is always ringed by occupied cells. Cell
// centres lie on multiples of the resolution, so nodes at such coordinates sit
// on cell centres. Cells outside the grid count as occupied.
//
// Arcs are straight segments between their nodes (an arc's `length` is a
// routing cost and does not bend the corridor). Not thread-safe.
#ifndef FORKLANE_SIM_NAVIGATION_OCCUPANCY_GRID_H_
#define FORKLANE_SIM_NAVIGATION_OCCUPANCY_GRID_H_

#include <cstdint>
#include <map>
#include <string>
#include <variant>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/map/dimensions.h"
#include "core/map/geometry.h"
#include "core/map/warehouse_map.h"

namespace forklane::sim {

// A position in the warehouse frame, metres: the map's point
// (core/map/geometry.h, with Distance and DistanceToSegment).
using Point = map::Point;

// Column x, row y; (0, 0) is the cell at the grid's origin (lowest x and y).
struct Cell {
  int x = 0;
  int y = 0;

  friend bool operator==(const Cell&, const Cell&) = default;
};

struct GridConfig {
  double resolution_m = 0.1;      // cell side, > 0
  // Free width centred on every arc, > 0 (core/map/dimensions.h).
  double corridor_width_m = map::kCorridorWidthM;
  // Free disc at every node, >= 0: the corridor's half width, so that turning
  // at a node never needs more room than the aisle.
  double node_radius_m = map::kCorridorWidthM / 2.0;
  double margin_m = 1.0;          // occupied border beyond the free space, >= 0
  double robot_radius_m = 0.5;    // forklift body as a disc (configuration space), >= 0

  // kInvalidArgument naming the bad field.
  absl::Status Validate() const;
};

// The region around one arc that the local planner may use: cells whose
// centre is within `half_width_m` of the segment a-b, or within
// `end_radius_m` of a or b (the two end nodes' discs).
struct Corridor {
  Point a;
  Point b;
  double half_width_m = 0.0;
  double end_radius_m = 0.0;

  bool Contains(Point p) const;
};

struct CircleObstacle {
  Point centre;
  double radius_m = 0.0;  // > 0
};

struct BoxObstacle {  // axis-aligned
  Point min;
  Point max;  // max.x > min.x and max.y > min.y
};

using ObstacleShape = std::variant<CircleObstacle, BoxObstacle>;

class OccupancyGrid {
 public:
  // Larger grids are refused (kInvalidArgument): 16 M cells, about 100 MB.
  static constexpr int64_t kMaxCells = 16'000'000;

  // Builds the grid of `map` (see the file comment). kInvalidArgument for an
  // invalid config, a map without nodes, or a grid over kMaxCells.
  static absl::StatusOr<OccupancyGrid> Build(const map::WarehouseMap& map,
                                             const GridConfig& config = {});

  const GridConfig& config() const { return config_; }
  int width() const { return width_; }    // cells along x
  int height() const { return height_; }  // cells along y
  double resolution_m() const { return config_.resolution_m; }
  // World position of the lower-left corner of cell (0, 0).
  Point origin() const { return origin_; }

  bool InBounds(Cell c) const { return c.x >= 0 && c.y >= 0 && c.x < width_ && c.y < height_; }
  // The cell containing p (possibly out of bounds).
  Cell WorldToCell(Point p) const;
  // The centre of cell c.
  Point CellToWorld(Cell c) const;

  // Occupied by the map (racks, walls) or an obstacle; true out of bounds.
  bool Occupied(Cell c) const;
  // Occupied by the map alone; true out of bounds.
  bool OccupiedByMap(Cell c) const;
  // Configuration space: a forklift centred in c would touch the map or (with
  // include_obstacles) an obstacle. True out of bounds.
  bool Blocked(Cell c, bool include_obstacles = true) const;

  // The corridor of the arc from a to b with this grid's corridor width and
  // node radius: the free space that arc contributed to the grid.
  Corridor CorridorBetween(Point a, Point b) const;

  // Adds an obstacle under `id`. kAlreadyExists when `id` is in use,
  // kInvalidArgument for a degenerate or non-finite shape, kResourceExhausted
  // beyond 65535 obstacles. Parts outside the grid are ignored.
  absl::Status AddObstacle(absl::string_view id, const ObstacleShape& shape);
  // kNotFound when no obstacle has `id`.
  absl::Status RemoveObstacle(absl::string_view id);
  // The obstacles, by id.
  const std::map<std::string, ObstacleShape>& obstacles() const { return obstacles_; }

 private:
  OccupancyGrid() = default;

  size_t Index(Cell c) const {
    return static_cast<size_t>(c.y) * static_cast<size_t>(width_) + static_cast<size_t>(c.x);
  }
  // Marks the free cells of the map and computes their configuration space.
  void Rasterize(const map::WarehouseMap& map);
  void InflateMap();
  // Adds `delta` (+1 or -1) to the obstacle counters of the cells `shape` covers.
  void StampObstacle(const ObstacleShape& shape, int delta);

  GridConfig config_;
  Point origin_;
  int width_ = 0;
  int height_ = 0;
  std::vector<uint8_t> map_occupied_;  // 1: rack or wall
  std::vector<uint8_t> map_blocked_;   // 1: within robot radius of an occupied map cell
  // Per cell, how many obstacles occupy it / block it in configuration space.
  std::vector<uint16_t> obstacle_occupied_;
  std::vector<uint16_t> obstacle_blocked_;
  std::map<std::string, ObstacleShape> obstacles_;
};

}  // namespace forklane::sim

#endif  // FORKLANE_SIM_NAVIGATION_OCCUPANCY_GRID_H_
