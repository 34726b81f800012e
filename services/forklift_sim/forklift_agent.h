// A simulated forklift's link to the fleet monitor (first version of the
// forklift simulator): it opens the Connect stream, says Hello, follows the
// routes that come down at their planned times (sim::RouteFollower) and
// reports its progress at a fixed rate and on every node reached. If the link
// drops it reconnects, with backoff, until Stop().
//
// Metrics (when given a registry): forklane_forklift_connected (gauge, 1
// while the stream is up), forklane_forklift_connects_total,
// forklane_forklift_routes_received_total,
// forklane_forklift_progress_reports_total,
// forklane_forklift_node_events_total{event="arrived"|"departed"}.
#ifndef FORKLANE_SERVICES_FORKLIFT_SIM_FORKLIFT_AGENT_H_
#define FORKLANE_SERVICES_FORKLIFT_SIM_FORKLIFT_AGENT_H_

#include <atomic>
#include <memory>
#include <string>

#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "core/fleet/clock.h"
#include "core/map/warehouse_map.h"
#include "forklane/fleet/v1/fleet_monitor_service.grpc.pb.h"
#include "services/common/metrics.h"
#include "sim/route_follower.h"

namespace forklane::services::forklift_sim {

struct AgentConfig {
  std::string id;
  std::string fleet_address;  // host:port of the fleet monitor
  map::NodeIndex start = map::kNoNode;
  double heading_deg = 0.0;
  absl::Duration report_period = absl::Milliseconds(100);  // wall time
};

class ForkliftAgent {
 public:
  // `map`, `clock` and `metrics` (if not null) must outlive the agent.
  ForkliftAgent(const map::WarehouseMap& map, const fleet::Clock& clock, AgentConfig config,
                Metrics* metrics = nullptr);

  // Runs until Stop() (call it from another thread). Returns after the link
  // is closed.
  void Run();
  void Stop();

 private:
  // One connected session; returns when the stream ends or Stop() is called.
  void Session();

  const map::WarehouseMap& map_;
  const fleet::Clock& clock_;
  AgentConfig config_;
  std::atomic<bool> stopping_{false};
  absl::Mutex mu_;
  sim::RouteFollower follower_ ABSL_GUARDED_BY(mu_);
  int reported_step_ ABSL_GUARDED_BY(mu_) = -1;
  bool done_reported_ ABSL_GUARDED_BY(mu_) = true;
  grpc::ClientContext* context_ ABSL_GUARDED_BY(mu_) = nullptr;

  // All null without metrics.
  prometheus::Gauge* connected_ = nullptr;
  prometheus::Counter* connects_ = nullptr;
  prometheus::Counter* routes_ = nullptr;
  prometheus::Counter* reports_ = nullptr;
  prometheus::Counter* arrivals_ = nullptr;
  prometheus::Counter* departures_ = nullptr;
};

}  // namespace forklane::services::forklift_sim

#endif  // FORKLANE_SERVICES_FORKLIFT_SIM_FORKLIFT_AGENT_H_
