// Google Benchmark of the fleet supervisor's report handling
// (core/fleet/supervisor.h) with a fleet of N connected forklifts: the cost
// of one progress report, its body relay included, and how many stream
// writes its commands ask for. Figures: docs/benchmarks.md, "Fleet monitor".
//
// Two fleets, each of N = 100 .. 2,000 forklifts reporting in turn (a
// warehouse second is one report of each):
//   * parked: every forklift idle at its depot, in the parking zone of the
//     generated warehouse (sim/scenarios/generate_warehouse.py: depots 3 m
//     apart along parking lanes 8 m apart, two spurs per lane), so that each
//     has dozens of others within the body-relay range; idle, they are told
//     of no body (writes = 0);
//   * moving: forklifts on a route spread over a floor that grows with the
//     fleet (about 8 nodes, 110 m^2, per forklift), each report 0.2 m
//     further on.
// Counters: `writes` (BodySeen messages per report, one per recipient),
// `p50_us` / `p99_us` (per-report latency over the run).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "bench/bench_main.h"
#include "benchmark/benchmark.h"
#include "core/fleet/clock.h"
#include "core/fleet/supervisor.h"
#include "core/map/warehouse_map.h"

namespace {

using namespace forklane;  // NOLINT

class ManualClock final : public fleet::Clock {
 public:
  Ticks Now() const override { return now_; }
  void Advance(Ticks d) { now_ += d; }

 private:
  Ticks now_ = 0;
};

// Counts the stream writes the commands ask for, and drops them.
class CountingSink final : public fleet::CommandSink {
 public:
  void Execute(const fleet::Commands& commands) override {
    for (const fleet::Command& c : commands) {
      if (const auto* body = std::get_if<fleet::BodySeen>(&c)) writes += static_cast<int64_t>(body->to.size());
    }
  }
  int64_t writes = 0;
};

struct Fleet {
  map::WarehouseMap map;
  std::vector<fleet::Pose> poses;  // where forklift i starts (its node)
};

// `n` depots laid out as the generator's parking zone: rows of 3 m pitch,
// two rows (spurs north and south) per parking lane, lanes 8 m apart.
Fleet Parked(int n) {
  std::vector<map::NodeSpec> nodes;
  std::vector<fleet::Pose> poses;
  const int per_row = std::max(10, static_cast<int>(std::sqrt(n * 2.0)));
  for (int i = 0; i < n; ++i) {
    const int row = i / per_row, col = i % per_row;
    const double x = 3.0 * col, y = 8.0 * (row / 2) + (row % 2 == 0 ? 0.0 : 6.0);
    nodes.push_back({absl::StrCat("D", i), x, y, map::NodeKind::kDepot});
    poses.push_back({x, y, 90.0});
  }
  return {*map::WarehouseMap::Create("parked", std::move(nodes), {}, {}), std::move(poses)};
}

// `n` forklifts at random nodes of a floor of 8 n nodes 3.7 m apart.
Fleet Moving(int n) {
  std::vector<map::NodeSpec> nodes;
  const int side = static_cast<int>(std::ceil(std::sqrt(8.0 * n)));
  for (int y = 0; y < side; ++y) {
    for (int x = 0; x < side; ++x) nodes.push_back({absl::StrCat("N", x, "_", y), 3.7 * x, 3.7 * y, map::NodeKind::kAisle});
  }
  std::vector<fleet::Pose> poses;
  std::mt19937 rng(7);
  std::uniform_int_distribution<size_t> pick(0, nodes.size() - 1);
  for (int i = 0; i < n; ++i) {
    const map::NodeSpec& s = nodes[pick(rng)];
    poses.push_back({s.x, s.y, 0.0});
  }
  return {*map::WarehouseMap::Create("moving", std::move(nodes), {}, {}), std::move(poses)};
}

void Run(benchmark::State& state, const Fleet& f, bool moving) {
  const int n = static_cast<int>(f.poses.size());
  ManualClock clock;
  fleet::MonitorConfig config;
  config.silence_timeout = 3600 * kTicksPerSecond;
  fleet::Supervisor supervisor(f.map, clock, config, nullptr, nullptr);
  CountingSink sink;
  std::vector<std::string> ids;
  for (int i = 0; i < n; ++i) {
    ids.push_back(absl::StrCat("F", i));
    fleet::Hello hello;
    hello.forklift = ids.back();
    hello.node = map::NodeIndex(moving ? 0 : i);
    if (!supervisor.Connect(hello, sink).ok()) state.SkipWithError("connect failed");
    if (moving) {  // on a route (a long hold where it connected): told of the bodies near it
      fleet::DispatchedRoute route;
      route.route.steps.push_back({hello.node, 0, 1000 * 3600 * kTicksPerSecond, 0});
      route.route.leg_ends.push_back(0);
      if (!supervisor.Dispatch(ids.back(), std::move(route), "", sink).ok()) state.SkipWithError("dispatch failed");
    }
  }
  std::vector<fleet::Pose> poses = f.poses;
  // One round of reports first: every forklift has a pose.
  for (int i = 0; i < n; ++i) {
    fleet::ForkliftReport r;
    r.pose = poses[static_cast<size_t>(i)];
    (void)supervisor.Report(ids[static_cast<size_t>(i)], r, sink);
  }
  sink.writes = 0;
  std::vector<double> us;
  us.reserve(1 << 20);
  const Ticks step = std::max<Ticks>(1, kTicksPerSecond / n);  // each reports once a warehouse second
  size_t i = 0;
  int64_t reports = 0;
  for (auto _ : state) {
    clock.Advance(step);
    fleet::ForkliftReport r;
    r.time = clock.Now();
    fleet::Pose& p = poses[i];
    if (moving) {
      p.x += 0.2;
      r.speed_mps = 2.0;
    }
    r.pose = p;
    const auto t0 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(supervisor.Report(ids[i], r, sink));
    us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    ++reports;
    i = (i + 1) % static_cast<size_t>(n);
  }
  std::sort(us.begin(), us.end());
  auto pct = [&](double q) { return us.empty() ? 0.0 : us[std::min(us.size() - 1, static_cast<size_t>(q * us.size()))]; };
  state.counters["writes"] = benchmark::Counter(static_cast<double>(sink.writes) / std::max<int64_t>(1, reports));
  state.counters["p50_us"] = pct(0.50);
  state.counters["p99_us"] = pct(0.99);
}

void BM_ReportParked(benchmark::State& state) {
  const Fleet f = Parked(static_cast<int>(state.range(0)));
  Run(state, f, /*moving=*/false);
}
void BM_ReportMoving(benchmark::State& state) {
  const Fleet f = Moving(static_cast<int>(state.range(0)));
  Run(state, f, /*moving=*/true);
}
BENCHMARK(BM_ReportParked)->Arg(100)->Arg(300)->Arg(1000)->Arg(2000)->ArgName("forklifts")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ReportMoving)->Arg(100)->Arg(300)->Arg(1000)->Arg(2000)->ArgName("forklifts")->Unit(benchmark::kMicrosecond);

}  // namespace

FL_BENCHMARK_MAIN("fleet_monitor_bench", "the fleet supervisor's report handling at fleet sizes")
