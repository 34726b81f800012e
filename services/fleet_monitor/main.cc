// forklane-fleet-monitor: the fleet monitor service. One bidirectional stream
// per forklift; compares progress with the planned time windows; reroutes
// (status 1, through the routing service) or takes a forklift out of service
// (status 2); streams fleet events. Stops gracefully on SIGTERM/SIGINT.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <iostream>
#include <string>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "core/common/cli.h"
#include "core/fleet/clock.h"
#include "core/map/map_json.h"
#include "services/common/client.h"
#include "services/common/logging.h"
#include "services/common/malloc_arenas.h"
#include "services/common/metrics.h"
#include "services/common/server_runner.h"
#include "services/common/warehouse_clock.h"
#include "services/fleet_monitor/fleet_monitor_service.h"
#include "spdlog/spdlog.h"

ABSL_FLAG(std::string, listen, "0.0.0.0:50054", "gRPC listen address, host:port");
ABSL_FLAG(std::string, metrics_listen, "0.0.0.0:9104", "Prometheus /metrics listen address, host:port");
ABSL_FLAG(std::string, map, "", "Warehouse map: JSON (docs/map-format.md) or a MovingAI .map grid");
ABSL_FLAG(std::string, routing, "", "Routing service address, host:port (empty: no rerouting)");
ABSL_FLAG(std::string, allocation, "",
          "Task-allocation address, host:port (empty: order states and lost forklifts are not reported)");
ABSL_FLAG(double, time_scale, 1.0, "Warehouse seconds per wall-clock second");
ABSL_FLAG(double, clock_epoch, 0.0,
          "Unix time at which the warehouse clock read 0 (shared by all processes); 0: now");
ABSL_FLAG(double, lateness_tolerance, 5.0, "Warehouse seconds a forklift may be late before a reroute");
ABSL_FLAG(double, silence_timeout, 10.0, "Warehouse seconds of silence before status 2");
ABSL_FLAG(double, silence_min_wall, 2.0,
          "Wall-clock seconds of silence that are never taken for a lost forklift, whatever the time scale "
          "(a link's hiccup is in wall time: at 40x, 10 warehouse seconds are a quarter of a wall second)");
ABSL_FLAG(int, workers, forklane::services::fleet_monitor::FleetMonitorService::kDefaultWorkers,
          "Threads that handle the forklifts' messages (the streams themselves need none)");
ABSL_FLAG(double, trajectory_retention_s, 600.0,
          "Warehouse seconds a visit of an executed trajectory is kept after it ended, for GetTrajectories "
          "(0: every visit, for a run checked whole at its end)");
ABSL_FLAG(double, reroute_lead, 0.5,
          "Warehouse seconds from asking routing for a new route (a reroute, a way home) to the route's first "
          "departure, at least (more when routing takes longer): the time the route needs to reach the forklift");
ABSL_FLAG(int, fan_out_parallel, 3,
          "Forklifts through a newly blocked arc rerouted at once, 1 to 16 (routing plans one at a time; their round "
          "trips overlap); 1: one after the other");
ABSL_FLAG(double, drain_seconds, 5.0, "On SIGTERM, time given to running calls, s");
ABSL_FLAG(std::string, log_level, "info", "trace, debug, info, warn, error, critical or off");

namespace {

int Fail(const absl::Status& status) {
  std::cerr << "forklane-fleet-monitor: " << status.message() << "\n";
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  namespace svc = forklane::services;
  svc::LimitMallocArenas();
  svc::BlockTerminationSignals();
  forklane::cli::ParseFlags(argc, argv, "forklane-fleet-monitor",
                            "the fleet monitor: watches every forklift against its time windows.\n\n"
                            "  forklane-fleet-monitor --map sim/scenarios/paper-warehouse.json --routing 127.0.0.1:50052",
                            "services/fleet_monitor");
  if (absl::Status s = svc::InitLogging("fleet", absl::GetFlag(FLAGS_log_level)); !s.ok()) return Fail(s);
  if (absl::GetFlag(FLAGS_map).empty()) return Fail(absl::InvalidArgumentError("--map is required (see --help)"));
  absl::StatusOr<forklane::map::WarehouseMap> warehouse = forklane::map::LoadMapFile(absl::GetFlag(FLAGS_map));
  if (!warehouse.ok()) return Fail(warehouse.status());
  absl::StatusOr<forklane::fleet::ScaledSystemClock> clock =
      svc::MakeWarehouseClock(absl::GetFlag(FLAGS_time_scale), absl::GetFlag(FLAGS_clock_epoch));
  if (!clock.ok()) return Fail(clock.status());
  forklane::fleet::MonitorConfig config;
  if (!(absl::GetFlag(FLAGS_lateness_tolerance) >= 0) || !(absl::GetFlag(FLAGS_silence_timeout) > 0) ||
      !(absl::GetFlag(FLAGS_silence_min_wall) >= 0) || !std::isfinite(absl::GetFlag(FLAGS_silence_min_wall))) {
    return Fail(absl::InvalidArgumentError(
        "--lateness_tolerance must be >= 0, --silence_timeout > 0 and --silence_min_wall a number >= 0"));
  }
  config.lateness_tolerance = forklane::DurationToTicksCeil(absl::GetFlag(FLAGS_lateness_tolerance));
  // The timeout in warehouse seconds, but never less than the wall floor.
  const double silence_s = std::max(absl::GetFlag(FLAGS_silence_timeout),
                                    absl::GetFlag(FLAGS_silence_min_wall) * absl::GetFlag(FLAGS_time_scale));
  config.silence_timeout = forklane::DurationToTicksCeil(silence_s);
  const double retention_s = absl::GetFlag(FLAGS_trajectory_retention_s);
  if (!(retention_s >= 0) || !std::isfinite(retention_s)) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--trajectory_retention_s must be a number >= 0 (0 keeps every visit), got ", retention_s)));
  }
  config.trajectory_retention = forklane::DurationToTicksCeil(retention_s);
  const double lead_s = absl::GetFlag(FLAGS_reroute_lead);
  if (!(lead_s >= 0 && lead_s <= 3600)) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--reroute_lead must be a number of warehouse seconds in [0, 3600], got ", lead_s)));
  }
  config.min_routing_lead = forklane::DurationToTicksCeil(lead_s);
  config.fan_out_parallel = absl::GetFlag(FLAGS_fan_out_parallel);
  if (config.fan_out_parallel < 1 || config.fan_out_parallel > 16) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--fan_out_parallel must be between 1 and 16, got ", config.fan_out_parallel)));
  }

  std::shared_ptr<forklane::routing::v1::Routing::StubInterface> routing;
  if (!absl::GetFlag(FLAGS_routing).empty()) {
    routing = forklane::routing::v1::Routing::NewStub(svc::MakeChannel(absl::GetFlag(FLAGS_routing)));
  }
  std::shared_ptr<forklane::allocation::v1::TaskAllocation::StubInterface> allocation;
  if (!absl::GetFlag(FLAGS_allocation).empty()) {
    allocation = forklane::allocation::v1::TaskAllocation::NewStub(svc::MakeChannel(absl::GetFlag(FLAGS_allocation)));
  }
  svc::Metrics metrics("fleet_monitor");
  if (absl::Status s = metrics.Expose(absl::GetFlag(FLAGS_metrics_listen)); !s.ok()) return Fail(s);
  if (absl::GetFlag(FLAGS_workers) < 1 || absl::GetFlag(FLAGS_workers) > 256) {
    return Fail(absl::InvalidArgumentError("--workers must be between 1 and 256"));
  }
  svc::fleet_monitor::FleetMonitorService service(*warehouse, *clock, config, metrics, routing, allocation,
                                                  absl::GetFlag(FLAGS_workers));
  absl::StatusOr<std::unique_ptr<svc::ServerRunner>> server =
      svc::ServerRunner::Start({absl::GetFlag(FLAGS_listen), {"forklane.fleet.v1.FleetMonitor"}}, {&service});
  if (!server.ok()) return Fail(server.status());
  (*server)->SetServing(true);
  spdlog::info("serving map={} grpc_port={} metrics_port={} routing={} silence_timeout_s={:g}", warehouse->name(),
               (*server)->port(), metrics.port(),
               absl::GetFlag(FLAGS_routing).empty() ? "none" : absl::GetFlag(FLAGS_routing), silence_s);
  std::atomic<bool> running{true};
  std::thread silence([&] {
    while (running.load()) {
      service.CheckSilence();
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  // The forklifts queued for a reroute (a long chain of forklifts in each
  // other's way, the routes past a new wreck), at once, on their own thread.
  std::thread reroutes([&] {
    while (running.load()) service.RerouteQueued(absl::Milliseconds(200));
  });
  const int signal = svc::WaitForTerminationSignal();
  spdlog::info("shutting down signal={}", signal);
  running = false;
  silence.join();
  reroutes.join();
  (*server)->SetServing(false);
  service.Stop();
  (*server)->Shutdown(absl::Seconds(absl::GetFlag(FLAGS_drain_seconds)));
  spdlog::info("stopped");
  return 0;
}
