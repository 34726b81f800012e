// forklane-forklift: one simulated forklift. By default a physical one: it
// runs the on-board stack (docs/vehicle.md: kinematics, odometry and
// reflectors into an EKF, the local planner), senses obstacles and takes
// injected faults. With --motion ideal it follows its routes exactly at the
// planned times. Connects to the
// fleet monitor, reports progress, and stops cleanly on SIGTERM/SIGINT.
#include <functional>
#include <iostream>
#include <string>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "core/common/cli.h"
#include "core/map/map_json.h"
#include "services/common/logging.h"
#include "services/common/malloc_arenas.h"
#include "services/common/metrics.h"
#include "services/common/server_runner.h"
#include "services/common/warehouse_clock.h"
#include "forklift/forklift_agent.h"
#include "spdlog/spdlog.h"

ABSL_FLAG(std::string, id, "", "This forklift's id (unique in the fleet)");
ABSL_FLAG(std::string, fleet, "127.0.0.1:50054", "Fleet monitor address, host:port");
ABSL_FLAG(std::string, map, "", "Warehouse map: JSON (docs/map-format.md) or a MovingAI .map grid");
ABSL_FLAG(std::string, node, "", "Node where the forklift stands at start");
ABSL_FLAG(double, heading, 0.0, "Its heading there, degrees counter-clockwise from +x");
ABSL_FLAG(double, time_scale, 1.0, "Warehouse seconds per wall-clock second");
ABSL_FLAG(double, clock_epoch, 0.0, "Unix time at which the warehouse clock read 0; 0: now");
ABSL_FLAG(std::string, metrics_listen, "",
          "Prometheus /metrics listen address, host:port (empty: none; several forklifts on one host need "
          "distinct ports)");
ABSL_FLAG(double, report_hz, 10.0, "Progress reports per wall-clock second");
ABSL_FLAG(std::string, motion, "physical",
          "physical: the on-board stack (docs/vehicle.md), which senses obstacles and takes injected faults; "
          "ideal: exactly on the planned times, senses nothing");
ABSL_FLAG(uint64_t, seed, 0, "Seed of its odometry and sensor noise (0: derived from --id)");
ABSL_FLAG(std::string, trace_file, "",
          "Appends its true pose at every simulated step to this CSV file (time_s,x,y,theta); physical only");
ABSL_FLAG(std::string, log_level, "info", "trace, debug, info, warn, error, critical or off");

namespace {

int Fail(const absl::Status& status) {
  std::cerr << "forklane-forklift: " << status.message() << "\n";
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  namespace svc = forklane::services;
  svc::LimitMallocArenas();
  svc::BlockTerminationSignals();
  forklane::cli::ParseFlags(argc, argv, "forklane-forklift",
                            "one simulated forklift, linked to the fleet monitor.\n\n"
                            "  forklane-forklift --id F1 --node D1 --map sim/scenarios/paper-warehouse.json "
                            "--fleet 127.0.0.1:50054",
                            "forklift");
  if (absl::Status s = svc::InitLogging("forklift", absl::GetFlag(FLAGS_log_level)); !s.ok()) return Fail(s);
  if (absl::GetFlag(FLAGS_id).empty()) return Fail(absl::InvalidArgumentError("--id is required"));
  if (absl::GetFlag(FLAGS_map).empty()) return Fail(absl::InvalidArgumentError("--map is required"));
  absl::StatusOr<forklane::map::WarehouseMap> warehouse = forklane::map::LoadMapFile(absl::GetFlag(FLAGS_map));
  if (!warehouse.ok()) return Fail(warehouse.status());
  const std::optional<forklane::map::NodeIndex> node = warehouse->FindNode(absl::GetFlag(FLAGS_node));
  if (!node) {
    return Fail(absl::NotFoundError(absl::StrCat("--node: node '", absl::GetFlag(FLAGS_node), "' is not in map '",
                                                 warehouse->name(), "'")));
  }
  if (!(absl::GetFlag(FLAGS_report_hz) > 0.0) || absl::GetFlag(FLAGS_report_hz) > 1000.0) {
    return Fail(absl::InvalidArgumentError("--report_hz must be in (0, 1000]"));
  }
  absl::StatusOr<forklane::fleet::ScaledSystemClock> clock =
      svc::MakeWarehouseClock(absl::GetFlag(FLAGS_time_scale), absl::GetFlag(FLAGS_clock_epoch));
  if (!clock.ok()) return Fail(clock.status());
  forklane::forklift::AgentConfig config;
  const std::string motion = absl::GetFlag(FLAGS_motion);
  if (motion == "physical") {
    config.motion = forklane::forklift::MotionKind::kPhysical;
  } else if (motion == "ideal") {
    config.motion = forklane::forklift::MotionKind::kIdeal;
  } else {
    return Fail(absl::InvalidArgumentError(absl::StrCat("--motion must be physical or ideal, got '", motion, "'")));
  }
  config.seed = absl::GetFlag(FLAGS_seed) != 0 ? absl::GetFlag(FLAGS_seed)
                                               : std::hash<std::string>{}(absl::GetFlag(FLAGS_id)) | 1;
  config.trace_path = absl::GetFlag(FLAGS_trace_file);
  config.id = absl::GetFlag(FLAGS_id);
  config.fleet_address = absl::GetFlag(FLAGS_fleet);
  config.start = *node;
  config.heading_deg = absl::GetFlag(FLAGS_heading);
  config.report_period = absl::Seconds(1.0 / absl::GetFlag(FLAGS_report_hz));
  svc::Metrics metrics("forklift");
  if (!absl::GetFlag(FLAGS_metrics_listen).empty()) {
    if (absl::Status s = metrics.Expose(absl::GetFlag(FLAGS_metrics_listen)); !s.ok()) return Fail(s);
  }
  absl::StatusOr<std::unique_ptr<forklane::forklift::ForkliftAgent>> agent =
      forklane::forklift::ForkliftAgent::Create(*warehouse, *clock, config, &metrics);
  if (!agent.ok()) return Fail(agent.status());
  std::thread run([&agent] { (*agent)->Run(); });
  const int signal = svc::WaitForTerminationSignal();
  spdlog::info("stopping signal={}", signal);
  (*agent)->Stop();
  run.join();
  return 0;
}
