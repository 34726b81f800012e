// Google Benchmark of the physical forklift's cost (sim/vehicle/vehicle.h):
// CPU per 1000 s of warehouse time on the paper warehouse, the figure that
// bounds how many forklift processes run at 50x real time on 2 cores. One
// forklift drives F1's mission of sim/scenarios/paper-orders.json (713 s)
// and stands at its depot for the rest. Figures: docs/vehicle.md.
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "benchmark/benchmark.h"
#include "core/map/map_json.h"
#include "core/routing/fleet_planner.h"
#include "sim/vehicle/vehicle.h"

namespace {

using namespace forklane;  // NOLINT

routing::Stop StationStop(const map::WarehouseMap& m, const char* id, plan::Action action) {
  const map::Station* station = m.FindStation(id);
  routing::Stop stop;
  stop.node = station->node;
  stop.action = action;
  stop.station = id;
  stop.service = action == plan::Action::kNone ? 0 : 20 * kTicksPerSecond;
  stop.heading_deg = station->heading_deg;
  return stop;
}

void BM_VehicleThousandSeconds(benchmark::State& state) {
  absl::StatusOr<map::WarehouseMap> m =
      map::LoadMapFile(std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json");
  if (!m.ok()) {
    state.SkipWithError(std::string(m.status().message()).c_str());
    return;
  }
  const map::MotionModel motion;
  routing::FleetPlanner fleet(*m, motion);
  const map::NodeIndex depot = *m->FindNode("D1");
  const absl::StatusOr<routing::OwnerId> f = fleet.AddForklift("F1", depot, 0, 0.0);
  const absl::StatusOr<routing::PlanResult> planned =
      fleet.PlanMission(*f,
                        {StationStop(*m, "D-05", plan::Action::kLoad),
                         StationStop(*m, "dock-2", plan::Action::kUnload),
                         StationStop(*m, "A-02", plan::Action::kLoad),
                         StationStop(*m, "dock-1", plan::Action::kUnload),
                         StationStop(*m, "depot-1", plan::Action::kNone)},
                        0, routing::PlannerMode::kTimeWindowsManeuvers);
  if (!planned.ok() || planned->outcome != routing::PlanOutcome::kFeasible) {
    state.SkipWithError("planning F1's mission failed");
    return;
  }
  for (auto _ : state) {
    state.PauseTiming();
    absl::StatusOr<sim::Vehicle> vehicle =
        sim::Vehicle::Create(*m, motion, sim::VehicleConfig{}, depot, 0.0, 0);
    vehicle->SetRoute(planned->route, 0);
    state.ResumeTiming();
    vehicle->AdvanceTo(1000 * kTicksPerSecond);
    benchmark::DoNotOptimize(vehicle->true_pose());
    if (!vehicle->route_done()) state.SkipWithError("the mission did not end");
  }
}
BENCHMARK(BM_VehicleThousandSeconds)->Unit(benchmark::kMillisecond);

void BM_VehicleCreate(benchmark::State& state) {
  absl::StatusOr<map::WarehouseMap> m =
      map::LoadMapFile(std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json");
  if (!m.ok()) {
    state.SkipWithError(std::string(m.status().message()).c_str());
    return;
  }
  for (auto _ : state) {
    absl::StatusOr<sim::Vehicle> vehicle = sim::Vehicle::Create(
        *m, map::MotionModel{}, sim::VehicleConfig{}, map::NodeIndex(0), 0.0, 0);
    benchmark::DoNotOptimize(vehicle->now());
  }
}
BENCHMARK(BM_VehicleCreate)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
