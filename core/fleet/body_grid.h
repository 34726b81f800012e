// -----------------------------------------------------------------------------
// File: body_grid.h
// -----------------------------------------------------------------------------
//
// A uniform grid hash over the warehouse floor: items (forklift bodies) by the
// square cell of side `cell_m` their position falls in. With cells at least as
// wide as the range asked about, every item within that range of a point is in
// the point's cell or one of its eight neighbours, so ForEachNear visits
// O(items nearby), whatever the size of the fleet or of the floor. Only
// occupied cells are stored. Not thread-safe (the supervisor's lock guards it).
#ifndef FORKLANE_CORE_FLEET_BODY_GRID_H_
#define FORKLANE_CORE_FLEET_BODY_GRID_H_

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "absl/container/flat_hash_map.h"

namespace forklane::fleet {

template <typename T>
class BodyGrid {
 public:
  using Cell = int64_t;

  // `cell_m` > 0.
  explicit BodyGrid(double cell_m) : cell_m_(cell_m) {}

  double cell_m() const { return cell_m_; }

  // The cell of (x, y), for finite coordinates (far-off ones share the
  // border cells, which stays correct, only slower).
  Cell CellOf(double x, double y) const { return Key(Coord(x), Coord(y)); }

  void Insert(Cell cell, T item) { cells_[cell].push_back(item); }
  // Removes `item` from `cell` (where it was inserted); a no-op if absent.
  void Remove(Cell cell, T item) {
    const auto it = cells_.find(cell);
    if (it == cells_.end()) return;
    std::vector<T>& v = it->second;
    const auto pos = std::find(v.begin(), v.end(), item);
    if (pos == v.end()) return;
    *pos = v.back();
    v.pop_back();
    if (v.empty()) cells_.erase(it);
  }
  // Moves `item` from cell `from` to cell `to`.
  void Move(Cell from, Cell to, T item) {
    if (from == to) return;
    Remove(from, item);
    Insert(to, item);
  }

  // Calls fn(item) for every item in the cell of (x, y) and its eight
  // neighbours: a superset of those within cell_m() of it.
  template <typename Fn>
  void ForEachNear(double x, double y, Fn&& fn) const {
    const int64_t cx = Coord(x), cy = Coord(y);
    for (int64_t dx = -1; dx <= 1; ++dx) {
      for (int64_t dy = -1; dy <= 1; ++dy) {
        const auto it = cells_.find(Key(cx + dx, cy + dy));
        if (it == cells_.end()) continue;
        for (const T& item : it->second) fn(item);
      }
    }
  }

  size_t occupied_cells() const { return cells_.size(); }

 private:
  static constexpr int64_t kLimit = int64_t{1} << 30;
  int64_t Coord(double v) const {
    const double c = std::floor(v / cell_m_);
    if (!(c > -static_cast<double>(kLimit))) return -kLimit;  // NaN too
    if (c > static_cast<double>(kLimit)) return kLimit;
    return static_cast<int64_t>(c);
  }
  static Cell Key(int64_t cx, int64_t cy) { return cx * (int64_t{4} * kLimit) + cy; }

  double cell_m_;
  absl::flat_hash_map<Cell, std::vector<T>> cells_;
};

}  // namespace forklane::fleet

#endif  // FORKLANE_CORE_FLEET_BODY_GRID_H_
