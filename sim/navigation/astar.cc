#include "sim/navigation/astar.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <queue>

#include "absl/container/flat_hash_map.h"

namespace forklane::sim {
namespace {

constexpr double kSqrt2 = 1.4142135623730951;

// Which cells the search and the line-of-sight test may enter.
class Passability {
 public:
  Passability(const OccupancyGrid& grid, const SearchOptions& options)
      : grid_(grid), options_(options) {}

  bool operator()(Cell c) const {
    if (grid_.Blocked(c, options_.include_obstacles)) return false;
    return !options_.corridor || options_.corridor->Contains(grid_.CellToWorld(c));
  }

 private:
  const OccupancyGrid& grid_;
  const SearchOptions& options_;
};

// True when the segment between the centres of a and b crosses only passable
// cells; where it passes exactly through a cell corner, both cells beside the
// corner must be passable (as for a diagonal move).
bool LineClear(Cell a, Cell b, const Passability& passable) {
  if (!passable(a)) return false;
  const int nx = std::abs(b.x - a.x);
  const int ny = std::abs(b.y - a.y);
  const int sx = b.x > a.x ? 1 : -1;
  const int sy = b.y > a.y ? 1 : -1;
  Cell c = a;
  for (int ix = 0, iy = 0; ix < nx || iy < ny;) {
    // Which cell border the segment crosses next: compare the parameters
    // (ix + 0.5) / nx and (iy + 0.5) / ny in integers.
    const int64_t decision =
        static_cast<int64_t>(1 + 2 * ix) * ny - static_cast<int64_t>(1 + 2 * iy) * nx;
    if (decision == 0) {  // through a corner
      if (!passable({c.x + sx, c.y}) || !passable({c.x, c.y + sy})) return false;
      c.x += sx;
      c.y += sy;
      ++ix;
      ++iy;
    } else if (decision < 0) {
      c.x += sx;
      ++ix;
    } else {
      c.y += sy;
      ++iy;
    }
    if (!passable(c)) return false;
  }
  return true;
}

double Octile(Cell a, Cell b, double res) {
  const int dx = std::abs(a.x - b.x);
  const int dy = std::abs(a.y - b.y);
  return res * (std::max(dx, dy) - std::min(dx, dy) + kSqrt2 * std::min(dx, dy));
}

double PolylineLength(const std::vector<Point>& points) {
  double length = 0.0;
  for (size_t i = 1; i < points.size(); ++i) length += map::Distance(points[i - 1], points[i]);
  return length;
}

struct OpenEntry {
  double f = 0.0;
  double g = 0.0;
  int64_t index = 0;
};

// Orders the priority queue: lowest f first, then highest g, then lowest index.
struct OpenAfter {
  bool operator()(const OpenEntry& a, const OpenEntry& b) const {
    if (a.f != b.f) return a.f > b.f;
    if (a.g != b.g) return a.g < b.g;
    return a.index > b.index;
  }
};

struct Visit {
  double g = 0.0;
  int64_t parent = -1;
  bool closed = false;
};

}  // namespace

PathResult FindPath(const OccupancyGrid& grid, Point start, Point goal,
                    const SearchOptions& options) {
  PathResult result;
  const Passability passable(grid, options);
  const Cell start_cell = grid.WorldToCell(start);
  const Cell goal_cell = grid.WorldToCell(goal);
  if (!passable(start_cell)) {
    result.status = PathStatus::kStartBlocked;
    return result;
  }
  if (!passable(goal_cell)) {
    result.status = PathStatus::kGoalBlocked;
    return result;
  }
  const double res = grid.resolution_m();
  const int64_t width = grid.width();
  auto index_of = [&](Cell c) { return static_cast<int64_t>(c.y) * width + c.x; };
  auto cell_of = [&](int64_t i) {
    return Cell{static_cast<int>(i % width), static_cast<int>(i / width)};
  };
  const int64_t goal_index = index_of(goal_cell);

  absl::flat_hash_map<int64_t, Visit> visits;
  std::priority_queue<OpenEntry, std::vector<OpenEntry>, OpenAfter> open;
  visits[index_of(start_cell)] = Visit{};
  open.push({Octile(start_cell, goal_cell, res), 0.0, index_of(start_cell)});
  bool reached = false;
  while (!open.empty()) {
    const OpenEntry top = open.top();
    open.pop();
    Visit& visit = visits[top.index];
    if (visit.closed || top.g > visit.g) continue;  // a stale entry
    if (result.expansions >= options.max_expansions) {
      result.status = PathStatus::kExpansionLimit;
      return result;
    }
    ++result.expansions;
    visit.closed = true;
    if (top.index == goal_index) {
      reached = true;
      break;
    }
    const Cell c = cell_of(top.index);
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if (dx == 0 && dy == 0) continue;
        const Cell n{c.x + dx, c.y + dy};
        if (!passable(n)) continue;
        const bool diagonal = dx != 0 && dy != 0;
        if (diagonal && (!passable({c.x + dx, c.y}) || !passable({c.x, c.y + dy}))) continue;
        const double g = top.g + (diagonal ? kSqrt2 * res : res);
        const int64_t ni = index_of(n);
        auto [it, inserted] = visits.try_emplace(ni, Visit{g, top.index, false});
        if (!inserted) {
          if (it->second.closed || g >= it->second.g) continue;
          it->second.g = g;
          it->second.parent = top.index;
        }
        open.push({g + Octile(n, goal_cell, res), g, ni});
      }
    }
  }
  if (!reached) {
    result.status = PathStatus::kNoPath;
    return result;
  }

  std::vector<Cell> cells;
  for (int64_t i = goal_index; i >= 0; i = visits[i].parent) cells.push_back(cell_of(i));
  std::reverse(cells.begin(), cells.end());
  result.grid_length_m = visits[goal_index].g;

  // Line-of-sight shortcutting: keep a cell only when the last kept one
  // cannot see the cell after it.
  std::vector<Cell> kept = {cells.front()};
  for (size_t i = 1; i < cells.size(); ++i) {
    if (i + 1 < cells.size() && LineClear(kept.back(), cells[i + 1], passable)) continue;
    kept.push_back(cells[i]);
  }
  result.points.push_back(start);
  for (size_t i = 1; i + 1 < kept.size(); ++i) result.points.push_back(grid.CellToWorld(kept[i]));
  result.points.push_back(goal);
  result.length_m = PolylineLength(result.points);
  result.status = PathStatus::kFound;
  return result;
}

bool PathClear(const OccupancyGrid& grid, const std::vector<Point>& points,
               const SearchOptions& options) {
  const Passability passable(grid, options);
  if (points.size() == 1) return passable(grid.WorldToCell(points.front()));
  for (size_t i = 1; i < points.size(); ++i) {
    if (!LineClear(grid.WorldToCell(points[i - 1]), grid.WorldToCell(points[i]), passable)) {
      return false;
    }
  }
  return true;
}

}  // namespace forklane::sim
