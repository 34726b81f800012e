#include "sim/navigation/occupancy_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"

namespace forklane::sim {
namespace {

// Geometric tests allow this much (metres), so that a cell centre exactly on
// a corridor's edge counts as inside whatever the rounding.
constexpr double kEpsilon = 1e-9;

absl::Status CheckField(bool ok, absl::string_view field, absl::string_view requirement,
                        double value) {
  if (ok) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat("grid config: ", field, " must be ", requirement, ", got ", value));
}

bool IsFinite(Point p) { return std::isfinite(p.x) && std::isfinite(p.y); }

double DistanceToShape(const ObstacleShape& shape, Point p) {
  if (const auto* circle = std::get_if<CircleObstacle>(&shape)) {
    return std::max(0.0, map::Distance(p, circle->centre) - circle->radius_m);
  }
  const auto& box = std::get<BoxObstacle>(shape);
  const double dx = std::max({0.0, box.min.x - p.x, p.x - box.max.x});
  const double dy = std::max({0.0, box.min.y - p.y, p.y - box.max.y});
  return std::hypot(dx, dy);
}

// The shape's bounding box grown by `grow`.
std::pair<Point, Point> ShapeBounds(const ObstacleShape& shape, double grow) {
  if (const auto* circle = std::get_if<CircleObstacle>(&shape)) {
    const double r = circle->radius_m + grow;
    return {{circle->centre.x - r, circle->centre.y - r},
            {circle->centre.x + r, circle->centre.y + r}};
  }
  const auto& box = std::get<BoxObstacle>(shape);
  return {{box.min.x - grow, box.min.y - grow}, {box.max.x + grow, box.max.y + grow}};
}

absl::Status ValidateShape(absl::string_view id, const ObstacleShape& shape) {
  if (const auto* circle = std::get_if<CircleObstacle>(&shape)) {
    if (!IsFinite(circle->centre) || !(circle->radius_m > 0.0) ||
        !std::isfinite(circle->radius_m)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "obstacle '", id, "': a circle needs a finite centre and a finite radius > 0 m, got (",
          circle->centre.x, ", ", circle->centre.y, ") radius ", circle->radius_m));
    }
    return absl::OkStatus();
  }
  const auto& box = std::get<BoxObstacle>(shape);
  if (!IsFinite(box.min) || !IsFinite(box.max) || !(box.max.x > box.min.x) ||
      !(box.max.y > box.min.y)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "obstacle '", id, "': a box needs finite corners with max > min on both axes, got (",
        box.min.x, ", ", box.min.y, ")-(", box.max.x, ", ", box.max.y, ")"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status GridConfig::Validate() const {
  FL_RETURN_IF_ERROR(CheckField(std::isfinite(resolution_m) && resolution_m > 0.0, "resolution_m",
                                "a finite number > 0 m", resolution_m));
  FL_RETURN_IF_ERROR(CheckField(std::isfinite(corridor_width_m) && corridor_width_m > 0.0,
                                "corridor_width_m", "a finite number > 0 m", corridor_width_m));
  FL_RETURN_IF_ERROR(CheckField(std::isfinite(node_radius_m) && node_radius_m >= 0.0,
                                "node_radius_m", "a finite number >= 0 m", node_radius_m));
  FL_RETURN_IF_ERROR(CheckField(std::isfinite(margin_m) && margin_m >= 0.0, "margin_m",
                                "a finite number >= 0 m", margin_m));
  return CheckField(std::isfinite(robot_radius_m) && robot_radius_m >= 0.0, "robot_radius_m",
                    "a finite number >= 0 m", robot_radius_m);
}

bool Corridor::Contains(Point p) const {
  return map::DistanceToSegment(p, a, b) <= half_width_m + kEpsilon ||
         map::Distance(p, a) <= end_radius_m + kEpsilon ||
         map::Distance(p, b) <= end_radius_m + kEpsilon;
}

absl::StatusOr<OccupancyGrid> OccupancyGrid::Build(const map::WarehouseMap& map,
                                                   const GridConfig& config) {
  FL_RETURN_IF_ERROR(config.Validate());
  if (map.num_nodes() == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("map '", map.name(), "': no nodes, so no area to build a grid over"));
  }
  const map::Node& node0 = map.nodes().front();
  double min_x = node0.x, max_x = min_x, min_y = node0.y, max_y = min_y;
  for (const map::Node& node : map.nodes()) {
    min_x = std::min(min_x, node.x);
    max_x = std::max(max_x, node.x);
    min_y = std::min(min_y, node.y);
    max_y = std::max(max_y, node.y);
  }
  const double extent =
      std::max(config.corridor_width_m / 2.0, config.node_radius_m) + config.margin_m;
  const double res = config.resolution_m;
  // Cell k's centre is at (first + k) * res on each axis.
  const double first_x = std::floor((min_x - extent) / res);
  const double first_y = std::floor((min_y - extent) / res);
  const double cells_x = std::ceil((max_x + extent) / res) - first_x + 1.0;
  const double cells_y = std::ceil((max_y + extent) / res) - first_y + 1.0;
  if (cells_x * cells_y > static_cast<double>(kMaxCells)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "map '", map.name(), "': a grid of ", cells_x, " x ", cells_y, " cells at ", res,
        " m exceeds the limit of ", kMaxCells, " cells; use a coarser resolution"));
  }
  OccupancyGrid grid;
  grid.config_ = config;
  grid.origin_ = {(first_x - 0.5) * res, (first_y - 0.5) * res};
  grid.width_ = static_cast<int>(cells_x);
  grid.height_ = static_cast<int>(cells_y);
  const size_t n = static_cast<size_t>(grid.width_) * static_cast<size_t>(grid.height_);
  grid.map_occupied_.assign(n, 1);
  grid.obstacle_occupied_.assign(n, 0);
  grid.obstacle_blocked_.assign(n, 0);
  grid.Rasterize(map);
  grid.InflateMap();
  return grid;
}

Cell OccupancyGrid::WorldToCell(Point p) const {
  // Clamped to one cell beyond the grid so that far-away points stay out of
  // bounds without overflowing an int.
  auto axis = [&](double v, double o, int n) {
    return static_cast<int>(
        std::clamp(std::floor((v - o) / config_.resolution_m), -1.0, static_cast<double>(n)));
  };
  return {axis(p.x, origin_.x, width_), axis(p.y, origin_.y, height_)};
}

Point OccupancyGrid::CellToWorld(Cell c) const {
  return {origin_.x + (c.x + 0.5) * config_.resolution_m,
          origin_.y + (c.y + 0.5) * config_.resolution_m};
}

bool OccupancyGrid::Occupied(Cell c) const {
  if (!InBounds(c)) return true;
  const size_t i = Index(c);
  return map_occupied_[i] != 0 || obstacle_occupied_[i] != 0;
}

bool OccupancyGrid::OccupiedByMap(Cell c) const {
  return !InBounds(c) || map_occupied_[Index(c)] != 0;
}

bool OccupancyGrid::Blocked(Cell c, bool include_obstacles) const {
  if (!InBounds(c)) return true;
  const size_t i = Index(c);
  return map_blocked_[i] != 0 || (include_obstacles && obstacle_blocked_[i] != 0);
}

Corridor OccupancyGrid::CorridorBetween(Point a, Point b) const {
  return {a, b, config_.corridor_width_m / 2.0, config_.node_radius_m};
}

void OccupancyGrid::Rasterize(const map::WarehouseMap& map) {
  // Visits the cells whose centres may lie in the box lo-hi.
  auto for_cells_in = [&](Point lo, Point hi, auto&& visit) {
    const Cell c0 = WorldToCell(lo);
    const Cell c1 = WorldToCell(hi);
    for (int y = std::max(c0.y, 0); y <= std::min(c1.y, height_ - 1); ++y) {
      for (int x = std::max(c0.x, 0); x <= std::min(c1.x, width_ - 1); ++x) visit(Cell{x, y});
    }
  };
  const double hw = config_.corridor_width_m / 2.0;
  for (const map::Arc& arc : map.arcs()) {
    const Point a{map.node(arc.from).x, map.node(arc.from).y};
    const Point b{map.node(arc.to).x, map.node(arc.to).y};
    for_cells_in({std::min(a.x, b.x) - hw, std::min(a.y, b.y) - hw},
                 {std::max(a.x, b.x) + hw, std::max(a.y, b.y) + hw}, [&](Cell c) {
                   if (map::DistanceToSegment(CellToWorld(c), a, b) <= hw + kEpsilon) {
                     map_occupied_[Index(c)] = 0;
                   }
                 });
  }
  const double r = config_.node_radius_m;
  for (const map::Node& node : map.nodes()) {
    const Point p{node.x, node.y};
    for_cells_in({p.x - r, p.y - r}, {p.x + r, p.y + r}, [&](Cell c) {
      if (map::Distance(CellToWorld(c), p) <= r + kEpsilon) map_occupied_[Index(c)] = 0;
    });
  }
}

void OccupancyGrid::InflateMap() {
  map_blocked_ = map_occupied_;
  const double res = config_.resolution_m;
  const double r = config_.robot_radius_m;
  const int reach = static_cast<int>(std::floor(r / res + kEpsilon));
  std::vector<Cell> disc;  // offsets within the robot radius
  for (int dy = -reach; dy <= reach; ++dy) {
    for (int dx = -reach; dx <= reach; ++dx) {
      if (std::hypot(dx * res, dy * res) <= r + kEpsilon) disc.push_back({dx, dy});
    }
  }
  // The occupied cell nearest to a free cell always has a free neighbour (a
  // step from it towards the free cell gets closer), so stamping the disc
  // around those border cells alone inflates the whole map.
  for (int y = 0; y < height_; ++y) {
    for (int x = 0; x < width_; ++x) {
      if (!map_occupied_[Index({x, y})]) continue;
      bool border = false;
      for (int dy = -1; dy <= 1 && !border; ++dy) {
        for (int dx = -1; dx <= 1 && !border; ++dx) {
          const Cell n{x + dx, y + dy};
          border = InBounds(n) && !map_occupied_[Index(n)];
        }
      }
      if (!border) continue;
      for (const Cell& d : disc) {
        const Cell t{x + d.x, y + d.y};
        if (InBounds(t)) map_blocked_[Index(t)] = 1;
      }
    }
  }
}

void OccupancyGrid::StampObstacle(const ObstacleShape& shape, int delta) {
  const double r = config_.robot_radius_m;
  const auto [lo, hi] = ShapeBounds(shape, r);
  const Cell c0 = WorldToCell(lo);
  const Cell c1 = WorldToCell(hi);
  for (int y = std::max(c0.y, 0); y <= std::min(c1.y, height_ - 1); ++y) {
    for (int x = std::max(c0.x, 0); x <= std::min(c1.x, width_ - 1); ++x) {
      const Cell c{x, y};
      const double d = DistanceToShape(shape, CellToWorld(c));
      const size_t i = Index(c);
      if (d <= kEpsilon)
        obstacle_occupied_[i] = static_cast<uint16_t>(obstacle_occupied_[i] + delta);
      if (d <= r + kEpsilon)
        obstacle_blocked_[i] = static_cast<uint16_t>(obstacle_blocked_[i] + delta);
    }
  }
}

absl::Status OccupancyGrid::AddObstacle(absl::string_view id, const ObstacleShape& shape) {
  if (id.empty()) return absl::InvalidArgumentError("obstacle id must not be empty");
  FL_RETURN_IF_ERROR(ValidateShape(id, shape));
  if (obstacles_.contains(std::string(id))) {
    return absl::AlreadyExistsError(absl::StrCat("obstacle '", id, "' already exists"));
  }
  if (obstacles_.size() >= std::numeric_limits<uint16_t>::max()) {
    return absl::ResourceExhaustedError(absl::StrCat("obstacle '", id, "': the grid already holds ",
                                                     obstacles_.size(),
                                                     " obstacles, the most it can"));
  }
  obstacles_.emplace(std::string(id), shape);
  StampObstacle(shape, +1);
  return absl::OkStatus();
}

absl::Status OccupancyGrid::RemoveObstacle(absl::string_view id) {
  const auto it = obstacles_.find(std::string(id));
  if (it == obstacles_.end()) return absl::NotFoundError(absl::StrCat("no obstacle '", id, "'"));
  StampObstacle(it->second, -1);
  obstacles_.erase(it);
  return absl::OkStatus();
}

}  // namespace forklane::sim
