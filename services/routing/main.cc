// forklane-routing: the routing service. Loads the warehouse map, serves
// forklane.routing.v1.Routing over gRPC (with health and reflection) and
// Prometheus metrics over HTTP, and stops gracefully on SIGTERM/SIGINT.
#include <functional>
#include <iostream>
#include <limits>
#include <memory>
#include <string>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "core/common/cli.h"
#include "core/map/map_json.h"
#include "services/common/background_task.h"
#include "services/common/logging.h"
#include "services/common/malloc_arenas.h"
#include "services/common/metrics.h"
#include "services/common/server_runner.h"
#include "services/routing/routing_service.h"
#include "spdlog/spdlog.h"

ABSL_FLAG(std::string, listen, "0.0.0.0:50052", "gRPC listen address, host:port");
ABSL_FLAG(std::string, metrics_listen, "0.0.0.0:9102", "Prometheus /metrics listen address, host:port");
ABSL_FLAG(std::string, map, "", "Warehouse map: JSON (docs/map-format.md) or a MovingAI .map grid");
ABSL_FLAG(double, speed, 1.0, "Forklifts' maximum speed, m/s");
ABSL_FLAG(std::string, turn_rate, "5", "Turn rate, deg/s, or inf");
ABSL_FLAG(double, load_time, 20.0, "Time to load a pallet, s");
ABSL_FLAG(double, unload_time, 20.0, "Time to unload a pallet, s");
ABSL_FLAG(double, margin, 1.0, "Safety margin after each node and arc hold, s");
ABSL_FLAG(bool, warm_station_tables, true,
          "Make every station's travel-time tables (the search's potential) at the start, beside the first "
          "requests, as many as the cache's 512 MB hold");
ABSL_FLAG(bool, legs_in_turn, true,
          "Plan a mission's legs in turn (PlanMission and Replan), each stop served at its earliest (much less search in a busy "
          "warehouse); false: the whole mission at its earliest end");
ABSL_FLAG(double, heuristic_weight, 8.0,
          "Weighted A* for PlanMission and Replan (SearchLimits::heuristic_weight), 1 to 1000: each route ends at "
          "most this many times later than the earliest; 1: exact (docs/planner.md)");
ABSL_FLAG(double, drain_seconds, 5.0, "On SIGTERM, time given to running calls, s");
ABSL_FLAG(std::string, log_level, "info", "trace, debug, info, warn, error, critical or off");

namespace {

int Fail(const absl::Status& status) {
  std::cerr << "forklane-routing: " << status.message() << "\n";
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  forklane::services::LimitMallocArenas();
  forklane::services::BlockTerminationSignals();
  forklane::cli::ParseFlags(argc, argv, "forklane-routing",
                            "the routing service: plans and replans conflict-free timed routes.\n\n"
                            "  forklane-routing --map sim/scenarios/paper-warehouse.json",
                            "services/routing");
  if (absl::Status s = forklane::services::InitLogging("routing", absl::GetFlag(FLAGS_log_level)); !s.ok()) {
    return Fail(s);
  }
  if (absl::GetFlag(FLAGS_map).empty()) return Fail(absl::InvalidArgumentError("--map is required (see --help)"));
  forklane::map::MotionModel motion;
  motion.max_speed_mps = absl::GetFlag(FLAGS_speed);
  absl::StatusOr<double> turn_rate = forklane::map::ParseTurnRate(absl::GetFlag(FLAGS_turn_rate));
  if (!turn_rate.ok()) {
    return Fail(absl::InvalidArgumentError(absl::StrCat("--turn_rate: ", turn_rate.status().message())));
  }
  motion.turn_rate_dps = *turn_rate;
  motion.load_seconds = absl::GetFlag(FLAGS_load_time);
  motion.unload_seconds = absl::GetFlag(FLAGS_unload_time);
  motion.safety_margin_seconds = absl::GetFlag(FLAGS_margin);
  if (absl::Status s = motion.Validate(); !s.ok()) return Fail(s);
  const double weight = absl::GetFlag(FLAGS_heuristic_weight);
  if (!(weight >= 1.0 && weight <= forklane::routing::kMaxHeuristicWeight)) {
    return Fail(absl::InvalidArgumentError(absl::StrCat("--heuristic_weight must be a number in [1, ",
                                                        forklane::routing::kMaxHeuristicWeight, "], got ", weight)));
  }
  absl::StatusOr<forklane::map::WarehouseMap> warehouse = forklane::map::LoadMapFile(absl::GetFlag(FLAGS_map));
  if (!warehouse.ok()) return Fail(warehouse.status());

  forklane::services::Metrics metrics("routing");
  if (absl::Status s = metrics.Expose(absl::GetFlag(FLAGS_metrics_listen)); !s.ok()) return Fail(s);
  forklane::services::routing::PlanningOptions options;
  options.legs_in_turn = absl::GetFlag(FLAGS_legs_in_turn);
  options.heuristic_weight = weight;
  forklane::services::routing::RoutingService service(*warehouse, motion, metrics, options);
  absl::StatusOr<std::unique_ptr<forklane::services::ServerRunner>> server =
      forklane::services::ServerRunner::Start({absl::GetFlag(FLAGS_listen), {"forklane.routing.v1.Routing"}},
                                              {&service});
  if (!server.ok()) return Fail(server.status());
  (*server)->SetServing(true);
  spdlog::info("serving map={} nodes={} arcs={} grpc_port={} metrics_port={}", warehouse->name(),
               warehouse->num_nodes(), warehouse->num_arcs(), (*server)->port(), metrics.port());
  // The stations' travel-time tables, made beside the first requests.
  std::unique_ptr<forklane::services::BackgroundTask> warm;
  if (absl::GetFlag(FLAGS_warm_station_tables)) {
    warm = forklane::services::WarmStationTablesInBackground(
        [&](const std::function<bool()>& stop) { return service.WarmStationTables(stop); });
  }
  const int signal = forklane::services::WaitForTerminationSignal();
  spdlog::info("shutting down signal={}", signal);
  warm.reset();  // stops and joins it
  (*server)->Shutdown(absl::Seconds(absl::GetFlag(FLAGS_drain_seconds)));
  spdlog::info("stopped");
  return 0;
}
