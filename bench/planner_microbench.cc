// Google Benchmark micro-benchmarks of the routing core's hot paths: one
// single-forklift search on a MovingAI-sized grid against a loaded
// reservation table, and reservation-table lookups. Figures: docs/benchmarks.md.
#include <cstdio>
#include <random>
#include <string_view>
#include <vector>

#include "absl/strings/str_cat.h"
#include "bench/bench_main.h"
#include "benchmark/benchmark.h"
#include "core/common/version.h"
#include "core/map/warehouse_map.h"
#include "core/routing/reservation_table.h"
#include "core/routing/sipp_planner.h"

namespace {

using namespace forklane;  // NOLINT

// An open w x h grid with every 4th column a shelf row (gaps every 10 cells).
map::WarehouseMap Grid(int w, int h) {
  std::vector<map::NodeSpec> nodes;
  std::vector<map::ArcSpec> arcs;
  auto free = [](int x, int y) { return !(x % 4 == 2 && y % 10 != 0); };
  auto id = [](int x, int y) { return absl::StrCat("x", x, "y", y); };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (!free(x, y)) continue;
      nodes.push_back({id(x, y), static_cast<double>(x), static_cast<double>(y), map::NodeKind::kAisle});
      if (x + 1 < w && free(x + 1, y)) arcs.push_back({id(x, y), id(x + 1, y), 1.0, true, std::nullopt});
      if (y + 1 < h && free(x, y + 1)) arcs.push_back({id(x, y), id(x, y + 1), 1.0, true, std::nullopt});
    }
  }
  return *map::WarehouseMap::Create("bench-grid", std::move(nodes), std::move(arcs), {});
}

void BM_SippSearch(benchmark::State& state) {
  const map::WarehouseMap grid = Grid(120, 60);
  map::MotionModel motion;
  // range(2): the turn rate in deg/s, 0 for free turns (classic MAPF); the
  // services' default is 5 deg/s (a quarter turn takes 18 s).
  motion.turn_rate_dps = state.range(2) == 0 ? std::numeric_limits<double>::infinity()
                                             : static_cast<double>(state.range(2));
  routing::SippPlanner planner(grid, motion);
  routing::ReservationTable table(grid.num_nodes(), grid.num_arcs());
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> pick(0, grid.num_nodes() - 1);
  // Load the table with `range(0)` random timed walks.
  for (int r = 0; r < state.range(0); ++r) {
    map::NodeIndex v(pick(rng));
    Ticks t = std::uniform_int_distribution<int>(0, 100)(rng) * 1000;
    for (int k = 0; k < 80; ++k) {
      (void)table.Reserve(table.NodeResource(v), t, t + 999, routing::OwnerId(r));
      const auto& moves = grid.moves_from(v);
      v = moves[static_cast<size_t>(std::uniform_int_distribution<int>(0, static_cast<int>(moves.size()) - 1)(rng))].to;
      t += 1000;
    }
  }
  routing::MissionRequest request;
  request.forklift = routing::OwnerId(100000);
  request.start = *grid.FindNode("x0y0");
  routing::Stop goal;
  goal.node = *grid.FindNode("x119y59");
  request.stops = {goal};
  request.park_at_end = false;
  const auto mode = static_cast<routing::PlannerMode>(state.range(1));
  int64_t expansions = 0;
  int64_t labels = 0;
  for (auto _ : state) {
    auto result = planner.Plan(request, table, mode);
    expansions += result->stats.expansions;
    labels += result->stats.labels;
    benchmark::DoNotOptimize(result);
  }
  state.counters["expansions"] = benchmark::Counter(static_cast<double>(expansions),
                                                    benchmark::Counter::kAvgIterations);
  state.counters["labels"] = benchmark::Counter(static_cast<double>(labels),
                                                benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_SippSearch)
    ->ArgsProduct({{0, 200, 1000}, {1, 2}, {0, 5}})
    ->ArgNames({"walks", "mode", "turn_dps"})
    ->Unit(benchmark::kMicrosecond);

void BM_TableLookup(benchmark::State& state) {
  routing::ReservationTable table(1, 0);
  const auto n = static_cast<int>(state.range(0));
  const routing::ResourceId r = table.NodeResource(map::NodeIndex(0));
  for (int i = 0; i < n; ++i) (void)table.Reserve(r, i * 10, i * 10 + 5, routing::OwnerId(i % 7));
  std::mt19937 rng(3);
  std::uniform_int_distribution<Ticks> t(0, n * 10);
  for (auto _ : state) benchmark::DoNotOptimize(table.FirstEndingAtOrAfter(r, t(rng)));
}
BENCHMARK(BM_TableLookup)->Range(8, 1 << 20);

}  // namespace

FL_BENCHMARK_MAIN("planner_microbench", "the routing core's hot paths")
