#include "core/allocation/sparse_assignment.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <functional>
#include <limits>
#include <queue>
#include <utility>

namespace forklane::allocation {

std::vector<int> SolveSparseAssignment(const std::vector<std::vector<Candidate>>& candidates,
                                       int num_columns) {
  const int n = static_cast<int>(candidates.size());
  const int m = std::max(0, num_columns);
  std::vector<int> result(static_cast<size_t>(n), -1);
  if (n == 0 || m == 0) return result;

  // The valid candidates, and big: more than any total of real costs.
  std::vector<std::vector<Candidate>> rows(static_cast<size_t>(n));
  double real_total = 0.0;
  {
    std::vector<int> seen(static_cast<size_t>(m), -1);
    for (int i = 0; i < n; ++i) {
      for (const Candidate& c : candidates[static_cast<size_t>(i)]) {
        if (c.column < 0 || c.column >= m || !std::isfinite(c.cost) || c.cost < 0.0) continue;
        if (seen[static_cast<size_t>(c.column)] == i) continue;
        seen[static_cast<size_t>(c.column)] = i;
        rows[static_cast<size_t>(i)].push_back(c);
        real_total += c.cost;
      }
    }
  }
  const double big = 2.0 * real_total + 1.0;

  // Columns 0..m-1 are the real ones; column m + i is row i's own
  // "unassigned" column (cost big), so every row can be covered.
  const size_t num_cols = static_cast<size_t>(m) + static_cast<size_t>(n);
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> u(static_cast<size_t>(n), 0.0), v(num_cols, 0.0);
  std::vector<int> row_of(num_cols, -1), col_of(static_cast<size_t>(n), -1);
  // Row potentials start at the row's cheapest pair (every reduced cost
  // cost - u - v stays >= 0), which shortens the first searches.
  for (int i = 0; i < n; ++i) {
    double least = big;
    for (const Candidate& c : rows[static_cast<size_t>(i)]) least = std::min(least, c.cost);
    u[static_cast<size_t>(i)] = least;
  }

  std::vector<double> dist(num_cols, kInf);
  std::vector<int> prev(num_cols, -1);  // the row a column was reached from
  std::vector<bool> settled(num_cols, false);
  std::vector<size_t> touched, settled_cols;
  std::vector<std::pair<int, double>> settled_rows;  // row, its distance
  using Entry = std::pair<double, size_t>;            // distance, column
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> heap;

  for (int i0 = 0; i0 < n; ++i0) {
    auto relax = [&](int i, double d_i) {
      const size_t ii = static_cast<size_t>(i);
      auto reach = [&](size_t col, double cost) {
        if (settled[col]) return;
        const double nd = d_i + std::max(0.0, cost - u[ii] - v[col]);
        if (nd < dist[col]) {
          if (dist[col] == kInf) touched.push_back(col);
          dist[col] = nd;
          prev[col] = i;
          heap.push({nd, col});
        }
      };
      for (const Candidate& c : rows[ii]) reach(static_cast<size_t>(c.column), c.cost);
      reach(static_cast<size_t>(m) + ii, big);
    };
    settled_rows.push_back({i0, 0.0});
    relax(i0, 0.0);
    size_t end = 0;
    double found = 0.0;
    while (!heap.empty()) {
      const auto [d, col] = heap.top();
      heap.pop();
      if (settled[col] || d > dist[col]) continue;
      settled[col] = true;
      settled_cols.push_back(col);
      if (row_of[col] < 0) {
        end = col;
        found = d;
        break;
      }
      settled_rows.push_back({row_of[col], d});
      relax(row_of[col], d);
    }
    // Row i0's own column is free, so the search always ends on a free column.
    // Potentials: settled columns and rows move by (found - distance), which
    // keeps every reduced cost >= 0 and makes the path's edges tight.
    for (const size_t col : settled_cols) v[col] -= found - dist[col];
    for (const auto& [row, d] : settled_rows) u[static_cast<size_t>(row)] += found - d;
    // Augment along the path back to i0.
    size_t col = end;
    while (true) {
      const int row = prev[col];
      const int next = col_of[static_cast<size_t>(row)];
      row_of[col] = row;
      col_of[static_cast<size_t>(row)] = static_cast<int>(col);
      if (row == i0) break;
      col = static_cast<size_t>(next);
    }
    for (const size_t t : touched) {
      dist[t] = kInf;
      prev[t] = -1;
      settled[t] = false;
    }
    touched.clear();
    settled_cols.clear();
    settled_rows.clear();
    while (!heap.empty()) heap.pop();
  }

  for (int i = 0; i < n; ++i) {
    const int c = col_of[static_cast<size_t>(i)];
    if (c >= 0 && c < m) result[static_cast<size_t>(i)] = c;
  }
  return result;
}

}  // namespace forklane::allocation
