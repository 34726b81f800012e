// Google Benchmark of one assignment round (core/allocation/allocator.h):
// Allocate for F idle forklifts and 1,000 queued orders in a warehouse that
// grows with the fleet, with the exact Hungarian method ("exact", the method
// before issue 13 at every size) and the default parameters ("default":
// exact up to 10^8 work (s^2 l), candidates above). Travel times come from a
// precomputed table as in the allocation service (one hash lookup a pair),
// Manhattan distance at 1 m/s. Figures: docs/benchmarks.md.
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/str_cat.h"
#include "bench/bench_main.h"
#include "benchmark/benchmark.h"
#include "core/allocation/allocator.h"
#include "core/common/version.h"
#include "core/map/warehouse_map.h"

namespace {

using namespace forklane;  // NOLINT

constexpr int kOrders = 1000;

// A hall of about 8 nodes per forklift: a square grid, a depot per forklift,
// a loading station on every third other node, unloading docks on row 0.
struct Warehouse {
  map::WarehouseMap map;
  std::vector<allocation::IdleForklift> forklifts;
  std::vector<allocation::Order> orders;
  absl::flat_hash_map<std::pair<map::NodeIndex, map::NodeIndex>, double> travel;
};

Warehouse Build(int forklifts) {
  const int side = static_cast<int>(std::ceil(std::sqrt(8.0 * forklifts)));
  std::vector<map::NodeSpec> nodes;
  std::vector<map::ArcSpec> arcs;
  std::vector<map::StationSpec> stations;
  std::vector<std::string> loading, unloading, depots;
  std::mt19937 rng(2010);
  auto id = [](int x, int y) { return absl::StrCat("n", x, "_", y); };
  int depot_count = 0;
  for (int y = 0; y < side; ++y) {
    for (int x = 0; x < side; ++x) {
      map::NodeKind kind = map::NodeKind::kAisle;
      if (y == 0 && x % 4 == 0) {
        kind = map::NodeKind::kUnloading;
        stations.push_back({absl::StrCat("U", x), id(x, y), map::StationKind::kUnloading, std::nullopt});
        unloading.push_back(stations.back().id);
      } else if (y > 0 && (x + y) % 7 == 0 && depot_count < forklifts) {
        kind = map::NodeKind::kDepot;
        stations.push_back({absl::StrCat("D", depot_count), id(x, y), map::StationKind::kDepot, std::nullopt});
        depots.push_back(id(x, y));
        ++depot_count;
      } else if (y > 0 && (x + 2 * y) % 3 == 0) {
        kind = map::NodeKind::kShelf;
        stations.push_back({absl::StrCat("L", x, "_", y), id(x, y), map::StationKind::kLoading, std::nullopt});
        loading.push_back(stations.back().id);
      }
      nodes.push_back({id(x, y), static_cast<double>(x) * 3.0, static_cast<double>(y) * 3.0, kind});
      if (x + 1 < side) arcs.push_back({id(x, y), id(x + 1, y), std::nullopt, true, std::nullopt});
      if (y + 1 < side) arcs.push_back({id(x, y), id(x, y + 1), std::nullopt, true, std::nullopt});
    }
  }
  Warehouse w{*map::WarehouseMap::Create("bench-hall", nodes, arcs, stations), {}, {}, {}};
  for (int f = 0; f < static_cast<int>(depots.size()); ++f) {
    w.forklifts.push_back({absl::StrCat("F", f), *w.map.FindNode(depots[static_cast<size_t>(f)])});
  }
  std::uniform_int_distribution<size_t> pick_l(0, loading.size() - 1), pick_u(0, unloading.size() - 1);
  for (int o = 0; o < kOrders; ++o) {
    allocation::Order order;
    order.id = absl::StrCat("o-", o);
    order.request_id = absl::StrCat("r-", o);
    order.pickup_station = loading[pick_l(rng)];
    order.dropoff_station = unloading[pick_u(rng)];
    w.orders.push_back(order);
  }
  // The table the service fetches from routing: every start and order end to
  // every pickup and dropoff.
  std::vector<map::NodeIndex> from, to;
  for (const auto& f : w.forklifts) from.push_back(f.node);
  for (const auto& o : w.orders) {
    for (const std::string& s : {o.pickup_station, o.dropoff_station}) {
      from.push_back(w.map.FindStation(s)->node);
      to.push_back(w.map.FindStation(s)->node);
    }
  }
  for (map::NodeIndex a : from) {
    for (map::NodeIndex b : to) {
      w.travel[{a, b}] = std::abs(w.map.node(a).x - w.map.node(b).x) + std::abs(w.map.node(a).y - w.map.node(b).y);
    }
  }
  return w;
}

void BM_AssignmentRound(benchmark::State& state) {
  const Warehouse w = Build(static_cast<int>(state.range(0)));
  const bool exact = state.range(1) == 1;
  const allocation::TravelTimeFn travel = [&w](map::NodeIndex a, map::NodeIndex b) {
    const auto it = w.travel.find({a, b});
    return it == w.travel.end() ? -1.0 : it->second;
  };
  allocation::AllocationParams params;
  params.service = {20.0, 20.0};
  if (exact) params.exact_max_work = int64_t{1} << 60;
  double cost = 0.0;
  size_t pairs = 0;
  allocation::AllocationStats stats;
  for (auto _ : state) {
    absl::StatusOr<allocation::Allocation> a = allocation::Allocate(w.orders, w.forklifts, w.map, travel, params);
    if (!a.ok()) {
      state.SkipWithError(std::string(a.status().message()).c_str());
      return;
    }
    cost = 0.0;
    for (const auto& x : a->assignments) cost += x.cost_s;
    pairs = a->assignments.size();
    stats = a->stats;
  }
  state.counters["forklifts"] = static_cast<double>(w.forklifts.size());
  state.counters["pairs"] = static_cast<double>(pairs);
  state.counters["cost_s"] = cost;
  state.counters["passes"] = stats.passes;
  state.counters["candidates"] = static_cast<double>(stats.candidate_pairs);
  state.SetLabel(exact ? "exact" : (stats.exact ? "default(exact)" : "default(candidates)"));
}
BENCHMARK(BM_AssignmentRound)
    ->ArgNames({"forklifts", "exact"})
    ->ArgsProduct({{100, 300, 1000}, {1, 0}})
    ->Unit(benchmark::kMillisecond);

}  // namespace

FL_BENCHMARK_MAIN("assignment_microbench", "one assignment round at fleet sizes")
