#include "core/allocation/allocator.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <utility>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/allocation/sparse_assignment.h"
#include "core/common/status_macros.h"

namespace forklane::allocation {

std::vector<int> SolveAssignment(const std::vector<std::vector<double>>& cost) {
  const size_t rows = cost.size();
  const size_t cols = rows == 0 ? 0 : cost[0].size();
  if (rows == 0 || cols == 0) return std::vector<int>(rows, -1);

  // Forbidden entries cost `big`: more than any assignment of real costs, so
  // one forbidden pair fewer always beats any saving on real costs.
  double real_total = 0.0;
  for (const std::vector<double>& row : cost) {
    for (double c : row) {
      if (c != kForbidden) real_total += c;
    }
  }
  const double big = 2.0 * real_total + 1.0;
  // The search adds the smaller side (n "rows") one by one against the larger
  // (m "columns"), so that a round of many queued orders and a few forklifts
  // costs O(n^2 m), not the O(max^3) of a padded square matrix. 1-based, as in
  // the classical formulation.
  const bool transposed = rows > cols;
  const size_t n = transposed ? cols : rows;
  const size_t m = transposed ? rows : cols;
  auto a = [&](size_t i, size_t j) -> double {
    const double c = transposed ? cost[j - 1][i - 1] : cost[i - 1][j - 1];
    return c == kForbidden ? big : c;
  };

  // Potentials u (rows) and v (columns) keep every reduced cost
  // a(i, j) - u[i] - v[j] >= 0; p[j] is the row matched to column j (0: none),
  // and way[j] the previous column on the shortest augmenting path. Each row
  // is added by a Dijkstra-like search over reduced costs: O(n m) per row.
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0.0), v(m + 1, 0.0);
  std::vector<size_t> p(m + 1, 0), way(m + 1, 0);
  for (size_t i = 1; i <= n; ++i) {
    p[0] = i;
    size_t j0 = 0;
    std::vector<double> min_to(m + 1, kInf);
    std::vector<bool> used(m + 1, false);
    do {
      used[j0] = true;
      const size_t i0 = p[j0];
      double delta = kInf;
      size_t j1 = 0;
      for (size_t j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double reduced = a(i0, j) - u[i0] - v[j];
        if (reduced < min_to[j]) {
          min_to[j] = reduced;
          way[j] = j0;
        }
        if (min_to[j] < delta) {
          delta = min_to[j];
          j1 = j;
        }
      }
      for (size_t j = 0; j <= m; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          min_to[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    // Augment along the path back to column 0.
    do {
      const size_t j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }

  std::vector<int> column_of(rows, -1);
  for (size_t j = 1; j <= m; ++j) {
    if (p[j] == 0) continue;
    const size_t r = transposed ? j - 1 : p[j] - 1;
    const size_t c = transposed ? p[j] - 1 : j - 1;
    if (cost[r][c] != kForbidden) column_of[r] = static_cast<int>(c);
  }
  return column_of;
}

namespace {

// The k cheapest allowed entries of `costs` (indices into it, among those with
// `active` set), cheapest first, ties to the lower index.
void CheapestK(const std::vector<double>& costs, const std::vector<bool>& active, size_t k,
               std::vector<size_t>& scratch, std::vector<size_t>& out) {
  scratch.clear();
  for (size_t j = 0; j < costs.size(); ++j) {
    if (active[j] && costs[j] != kForbidden) scratch.push_back(j);
  }
  auto less = [&](size_t a, size_t b) { return costs[a] != costs[b] ? costs[a] < costs[b] : a < b; };
  if (scratch.size() > k) {
    std::nth_element(scratch.begin(), scratch.begin() + static_cast<std::ptrdiff_t>(k), scratch.end(), less);
    scratch.resize(k);
  }
  std::sort(scratch.begin(), scratch.end(), less);
  out = scratch;
}

}  // namespace

std::vector<int> SolveAssignmentOnCandidates(const std::vector<std::vector<double>>& cost,
                                             int candidates, AllocationStats* stats) {
  const size_t n = cost.size();
  const size_t m = n == 0 ? 0 : cost[0].size();
  const size_t k = static_cast<size_t>(std::max(1, candidates));
  std::vector<int> column_of(n, -1);
  std::vector<bool> order_open(n, true), forklift_open(m, true);
  AllocationStats local;
  AllocationStats& s = stats != nullptr ? *stats : local;
  s.exact = false;
  std::vector<size_t> scratch, best;
  std::vector<double> column_costs(n);
  for (int pass = 0; pass < kCandidatePasses; ++pass) {
    // Candidates: each open order's k cheapest open forklifts, and each open
    // forklift's k cheapest open orders.
    std::vector<size_t> rows;  // open orders, in input order
    std::vector<int> row_index(n, -1);
    for (size_t i = 0; i < n; ++i) {
      if (!order_open[i]) continue;
      row_index[i] = static_cast<int>(rows.size());
      rows.push_back(i);
    }
    std::vector<std::vector<Candidate>> lists(rows.size());
    for (size_t r = 0; r < rows.size(); ++r) {
      CheapestK(cost[rows[r]], forklift_open, k, scratch, best);
      for (size_t j : best) lists[r].push_back({static_cast<int>(j), cost[rows[r]][j]});
    }
    for (size_t j = 0; j < m; ++j) {
      if (!forklift_open[j]) continue;
      for (size_t i = 0; i < n; ++i) column_costs[i] = cost[i][j];
      CheapestK(column_costs, order_open, k, scratch, best);
      for (size_t i : best) lists[static_cast<size_t>(row_index[i])].push_back({static_cast<int>(j), cost[i][j]});
    }
    int64_t pairs = 0;
    for (auto& list : lists) {
      std::sort(list.begin(), list.end(), [](const Candidate& a, const Candidate& b) { return a.column < b.column; });
      list.erase(std::unique(list.begin(), list.end(),
                             [](const Candidate& a, const Candidate& b) { return a.column == b.column; }),
                 list.end());
      pairs += static_cast<int64_t>(list.size());
    }
    if (pairs == 0) break;
    ++s.passes;
    s.candidate_pairs += pairs;
    const std::vector<int> solved = SolveSparseAssignment(lists, static_cast<int>(m));
    int assigned = 0;
    for (size_t r = 0; r < rows.size(); ++r) {
      if (solved[r] < 0) continue;
      column_of[rows[r]] = solved[r];
      order_open[rows[r]] = false;
      forklift_open[static_cast<size_t>(solved[r])] = false;
      ++assigned;
    }
    if (assigned == 0) break;
  }
  // What the passes left: each open order in input order takes the cheapest
  // open forklift that can reach it, so that no order waits while a forklift
  // that can reach it stays idle.
  for (size_t i = 0; i < n; ++i) {
    if (!order_open[i]) continue;
    size_t pick = m;
    for (size_t j = 0; j < m; ++j) {
      if (forklift_open[j] && cost[i][j] != kForbidden && (pick == m || cost[i][j] < cost[i][pick])) pick = j;
    }
    if (pick == m) continue;
    column_of[i] = static_cast<int>(pick);
    order_open[i] = false;
    forklift_open[pick] = false;
    ++s.greedy_pairs;
  }
  return column_of;
}

absl::StatusOr<Allocation> Allocate(const std::vector<Order>& orders,
                                    const std::vector<IdleForklift>& forklifts,
                                    const map::WarehouseMap& map, const TravelTimeFn& travel,
                                    const AllocationParams& params) {
  if (!Reachable(params.service.load_s) || !Reachable(params.service.unload_s) ||
      !Reachable(params.lateness_weight)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "allocation: load ", params.service.load_s, " s, unload ", params.service.unload_s,
        " s and lateness_weight ", params.lateness_weight, " must be finite and >= 0"));
  }
  if (params.candidates < 1 || params.exact_max_work < 0) {
    return absl::InvalidArgumentError(absl::StrCat("allocation: candidates ", params.candidates,
                                                   " must be >= 1 and exact_max_work ",
                                                   params.exact_max_work, " >= 0"));
  }
  absl::flat_hash_set<std::string> forklift_ids;
  for (const IdleForklift& forklift : forklifts) {
    if (!forklift_ids.insert(forklift.id).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("allocation: forklift '", forklift.id, "' is listed twice"));
    }
    if (!map.Contains(forklift.node)) {
      return absl::InvalidArgumentError(absl::StrCat("allocation: forklift '", forklift.id,
                                                     "': node ", forklift.node.value(),
                                                     " is not a node of map '", map.name(),
                                                     "'"));
    }
  }

  absl::flat_hash_set<std::string> order_ids;
  std::vector<std::vector<double>> cost;
  cost.reserve(orders.size());
  // The approaches to one pickup are the same for every order from it.
  absl::flat_hash_map<map::NodeIndex, std::vector<double>> approach_to;
  for (const Order& order : orders) {
    if (!order_ids.insert(order.id).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("allocation: order '", order.id, "' is listed twice"));
    }
    FL_ASSIGN_OR_RETURN(const ServableOrder servable,
                        CheckServable(order, map, travel, params.service));
    auto [it, inserted] = approach_to.try_emplace(servable.pickup);
    if (inserted) {
      it->second.reserve(forklifts.size());
      for (const IdleForklift& forklift : forklifts) it->second.push_back(travel(forklift.node, servable.pickup));
    }
    const std::vector<double>& approaches = it->second;
    std::vector<double>& row = cost.emplace_back();
    row.reserve(forklifts.size());
    const double due_in_s = order.due_time.has_value() ? TicksToSeconds(*order.due_time - params.now) : 0.0;
    for (const double approach_s : approaches) {
      if (!Reachable(approach_s)) {
        row.push_back(kForbidden);
        continue;
      }
      double lateness_s = 0.0;
      if (order.due_time.has_value()) {
        const double finish_s = approach_s + servable.service_s;
        lateness_s = std::max(0.0, finish_s - due_in_s);
      }
      row.push_back(approach_s + params.lateness_weight * lateness_s);
    }
  }

  Allocation allocation;
  const int64_t small = static_cast<int64_t>(std::min(orders.size(), forklifts.size()));
  const int64_t large = static_cast<int64_t>(std::max(orders.size(), forklifts.size()));
  const std::vector<int> column_of = small * small * large <= params.exact_max_work
                                         ? SolveAssignment(cost)
                                         : SolveAssignmentOnCandidates(cost, params.candidates, &allocation.stats);
  for (size_t i = 0; i < orders.size(); ++i) {
    if (column_of[i] < 0) {
      allocation.unassigned_orders.push_back(orders[i].id);
      continue;
    }
    const size_t f = static_cast<size_t>(column_of[i]);
    allocation.assignments.push_back({orders[i].id, forklifts[f].id, cost[i][f]});
  }
  return allocation;
}

absl::string_view StopKindName(StopKind kind) {
  switch (kind) {
    case StopKind::kLoad: return "load";
    case StopKind::kUnload: return "unload";
    case StopKind::kDepot: return "depot";
  }
  return "unknown";
}

std::vector<Stop> SplitIntoStops(const Order& order, absl::string_view depot_station,
                                 bool return_to_depot) {
  std::vector<Stop> stops;
  for (int trip = 0; trip < order.pallets; ++trip) {
    stops.push_back({order.pickup_station, StopKind::kLoad});
    stops.push_back({order.dropoff_station, StopKind::kUnload});
  }
  if (return_to_depot) stops.push_back({std::string(depot_station), StopKind::kDepot});
  return stops;
}

}  // namespace forklane::allocation
