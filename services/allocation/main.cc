// forklane-allocation: the task-allocation service. Loads the warehouse map
// and every stored order, serves forklane.allocation.v1.TaskAllocation over
// gRPC (with health and reflection) and Prometheus metrics over HTTP, and
// stops gracefully on SIGTERM/SIGINT. Given the routing and fleet-monitor
// addresses, it also dispatches: queued orders become missions on the floor
// (services/allocation/dispatcher.h).
#include <functional>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/common/cli.h"
#include "core/fleet/clock.h"
#include "core/map/map_json.h"
#include "services/allocation/allocation_service.h"
#include "services/allocation/dispatcher.h"
#include "services/allocation/order_store.h"
#include "services/common/client.h"
#include "services/common/background_task.h"
#include "services/common/logging.h"
#include "services/common/malloc_arenas.h"
#include "services/common/metrics.h"
#include "services/common/server_runner.h"
#include "services/common/warehouse_clock.h"
#include "spdlog/spdlog.h"

ABSL_FLAG(std::string, listen, "0.0.0.0:50053", "gRPC listen address, host:port");
ABSL_FLAG(std::string, metrics_listen, "0.0.0.0:9103", "Prometheus /metrics listen address, host:port");
ABSL_FLAG(std::string, map, "", "Warehouse map: JSON (docs/map-format.md) or a MovingAI .map grid");
ABSL_FLAG(std::string, db, "forklane-orders.db", "SQLite database of the orders (':memory:' keeps none)");
ABSL_FLAG(double, load_time, 20.0, "Time to load a pallet, s");
ABSL_FLAG(double, unload_time, 20.0, "Time to unload a pallet, s");
ABSL_FLAG(double, speed, 1.0, "Forklifts' maximum speed, m/s");
ABSL_FLAG(std::string, routing, "", "Routing service address, host:port (with --fleet: dispatch orders)");
ABSL_FLAG(std::string, fleet, "", "Fleet monitor address, host:port (with --routing: dispatch orders)");
ABSL_FLAG(double, time_scale, 1.0, "Warehouse seconds per wall-clock second");
ABSL_FLAG(double, clock_epoch, 0.0,
          "Unix time at which the warehouse clock read 0 (shared by all processes); 0: now");
ABSL_FLAG(absl::Duration, dispatch_interval, absl::Milliseconds(250), "Wall time between dispatch rounds");
ABSL_FLAG(double, dispatch_lead, 2.0,
          "Warehouse seconds between asking routing for a mission and its start, at least (more when planning and "
          "sending take longer: forklane_allocation_dispatch_lead_seconds)");
ABSL_FLAG(int, dispatch_parallel, 4,
          "Trips of a dispatch round planned and sent at once, 1..64 (1: one after the other; routing plans "
          "one at a time, the others meanwhile wait on the fleet monitor and their order's commit)");
ABSL_FLAG(double, charge_below, 0.3,
          "Battery level (0..1) below which an idle forklift is sent to a charger instead of taking orders");
ABSL_FLAG(double, charged_above, 0.9,
          "Battery level (0..1) a forklift at a charger must reach before it takes orders or goes home");
ABSL_FLAG(double, drain_seconds, 5.0, "On SIGTERM, time given to running calls, s");
ABSL_FLAG(bool, warm_station_tables, true,
          "Make every station's travel-time table (the assignment's costs) at the start, beside the first "
          "requests, as many as the cache's 256 MB hold");
ABSL_FLAG(std::string, log_level, "info", "trace, debug, info, warn, error, critical or off");

namespace {

int Fail(const absl::Status& status) {
  std::cerr << "forklane-allocation: " << status.message() << "\n";
  return 1;
}

// 0 <= --charge_below < --charged_above <= 1.
absl::Status ValidateBatteryLevels(double charge_below, double charged_above) {
  if (!(charge_below >= 0 && charge_below < 1)) {
    return absl::InvalidArgumentError(absl::StrCat("--charge_below must be in [0, 1), got ", charge_below));
  }
  if (!(charged_above > 0 && charged_above <= 1)) {
    return absl::InvalidArgumentError(absl::StrCat("--charged_above must be in (0, 1], got ", charged_above));
  }
  if (!(charge_below < charged_above)) {
    return absl::InvalidArgumentError(absl::StrCat("--charge_below (", charge_below,
                                                   ") must be below --charged_above (", charged_above, ")"));
  }
  return absl::OkStatus();
}

}  // namespace

int main(int argc, char** argv) {
  forklane::services::LimitMallocArenas();
  forklane::services::BlockTerminationSignals();
  forklane::cli::ParseFlags(argc, argv, "forklane-allocation",
                            "the task-allocation service: owns the orders, sizes the fleet and assigns\n"
                            "queued orders to idle forklifts.\n\n"
                            "  forklane-allocation --map sim/scenarios/paper-warehouse.json --db orders.db",
                            "services/allocation");
  if (absl::Status s = forklane::services::InitLogging("allocation", absl::GetFlag(FLAGS_log_level)); !s.ok()) {
    return Fail(s);
  }
  if (absl::Status s = ValidateBatteryLevels(absl::GetFlag(FLAGS_charge_below), absl::GetFlag(FLAGS_charged_above));
      !s.ok()) {
    return Fail(s);
  }
  if (absl::GetFlag(FLAGS_map).empty()) return Fail(absl::InvalidArgumentError("--map is required (see --help)"));
  forklane::map::MotionModel motion;
  motion.max_speed_mps = absl::GetFlag(FLAGS_speed);
  motion.load_seconds = absl::GetFlag(FLAGS_load_time);
  motion.unload_seconds = absl::GetFlag(FLAGS_unload_time);
  if (absl::Status s = motion.Validate(); !s.ok()) return Fail(s);
  absl::StatusOr<forklane::map::WarehouseMap> warehouse = forklane::map::LoadMapFile(absl::GetFlag(FLAGS_map));
  if (!warehouse.ok()) return Fail(warehouse.status());
  absl::StatusOr<std::unique_ptr<forklane::services::allocation::OrderStore>> store =
      forklane::services::allocation::OrderStore::Open(absl::GetFlag(FLAGS_db));
  if (!store.ok()) return Fail(store.status());

  std::optional<forklane::fleet::ScaledSystemClock> clock;  // set when dispatching
  forklane::services::Metrics metrics("allocation");
  if (absl::Status s = metrics.Expose(absl::GetFlag(FLAGS_metrics_listen)); !s.ok()) return Fail(s);
  absl::StatusOr<std::unique_ptr<forklane::services::allocation::AllocationService>> service =
      forklane::services::allocation::AllocationService::Create(*warehouse, motion, **store, metrics);
  if (!service.ok()) return Fail(service.status());
  // One channel to routing, for travel times and for the dispatcher's plans.
  std::shared_ptr<grpc::Channel> routing_channel;
  if (!absl::GetFlag(FLAGS_routing).empty()) {  // travel times from routing (before any call is served)
    routing_channel = forklane::services::MakeChannel(absl::GetFlag(FLAGS_routing));
    (*service)->SetRouting(forklane::routing::v1::Routing::NewStub(routing_channel));
  }
  absl::StatusOr<std::unique_ptr<forklane::services::ServerRunner>> server = forklane::services::ServerRunner::Start(
      {absl::GetFlag(FLAGS_listen), {"forklane.allocation.v1.TaskAllocation"}}, {service->get()});
  if (!server.ok()) return Fail(server.status());

  // Dispatching needs both peers; without them the service only answers calls.
  std::unique_ptr<forklane::services::allocation::Dispatcher> dispatcher;
  std::thread dispatch_thread;
  const std::string routing_address = absl::GetFlag(FLAGS_routing);
  const std::string fleet_address = absl::GetFlag(FLAGS_fleet);
  if (routing_address.empty() != fleet_address.empty()) {
    return Fail(absl::InvalidArgumentError("--routing and --fleet go together (both, or neither)"));
  }
  if (!routing_address.empty()) {
    forklane::services::allocation::DispatcherConfig config;
    config.interval = absl::GetFlag(FLAGS_dispatch_interval);
    config.lead_s = absl::GetFlag(FLAGS_dispatch_lead);
    config.charge_below = absl::GetFlag(FLAGS_charge_below);
    config.charged_above = absl::GetFlag(FLAGS_charged_above);
    config.parallel = absl::GetFlag(FLAGS_dispatch_parallel);
    if (config.parallel < 1 || config.parallel > 64) {
      return Fail(absl::InvalidArgumentError(
          absl::StrCat("--dispatch_parallel must be in 1..64, got ", config.parallel)));
    }
    if (config.interval <= absl::ZeroDuration() || !(config.lead_s >= 0)) {
      return Fail(absl::InvalidArgumentError("--dispatch_interval must be > 0 and --dispatch_lead >= 0"));
    }
    absl::StatusOr<forklane::fleet::ScaledSystemClock> made =
        forklane::services::MakeWarehouseClock(absl::GetFlag(FLAGS_time_scale), absl::GetFlag(FLAGS_clock_epoch));
    if (!made.ok()) return Fail(made.status());
    clock.emplace(*made);
    dispatcher = std::make_unique<forklane::services::allocation::Dispatcher>(
        *warehouse, *clock, **service, forklane::routing::v1::Routing::NewStub(routing_channel),
        forklane::fleet::v1::FleetMonitor::NewStub(forklane::services::MakeChannel(fleet_address)), metrics, config);
    dispatch_thread = std::thread([&] { dispatcher->Run(); });
  }
  (*server)->SetServing(true);
  spdlog::info("serving map={} db={} grpc_port={} metrics_port={} dispatching={}", warehouse->name(),
               (*store)->path(), (*server)->port(), metrics.port(), dispatcher != nullptr);
  // The stations' travel-time tables (the assignment's costs), made beside
  // the first requests.
  std::unique_ptr<forklane::services::BackgroundTask> warm;
  if (absl::GetFlag(FLAGS_warm_station_tables)) {
    warm = forklane::services::WarmStationTablesInBackground(
        [&](const std::function<bool()>& stop) { return (*service)->WarmStationTables(stop); });
  }
  const int signal = forklane::services::WaitForTerminationSignal();
  spdlog::info("shutting down signal={}", signal);
  warm.reset();  // stops and joins it
  (*server)->SetServing(false);
  if (dispatcher != nullptr) {
    dispatcher->Stop();
    dispatch_thread.join();
  }
  (*service)->Stop();
  (*server)->Shutdown(absl::Seconds(absl::GetFlag(FLAGS_drain_seconds)));
  spdlog::info("stopped");
  return 0;
}
