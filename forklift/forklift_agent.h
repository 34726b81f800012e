// A simulated forklift's link to the fleet monitor: it opens the Connect
// stream, says Hello, drives the routes that come down with its body
// (forklift_body.h: the physical on-board stack, or the ideal follower) and
// reports its progress at a fixed rate: pose, node events, the problems its
// local navigation found (Table II), its battery, its speed. Faults from the
// monitor, and the bodies of other forklifts nearby (BodySeen), go to the
// body. If the link drops it reconnects, with backoff, until Stop();
// a killed forklift reports PROBLEM_FAULT once it has come to rest, then
// closes its stream for good (its process lives on, silent, until stopped).
// With a trace path it appends its true pose at every simulated step to
// that CSV file (sim/vehicle/trace.h).
//
// Metrics (when given a registry): forklane_forklift_connected (gauge, 1
// while the stream is up), forklane_forklift_connects_total,
// forklane_forklift_routes_received_total,
// forklane_forklift_progress_reports_total,
// forklane_forklift_node_events_total{event="arrived"|"departed"},
// forklane_forklift_problems_total{problem}, forklane_forklift_faults_total
// (faults received), forklane_forklift_protective_field_total (times its
// protective field began to slow it for a body ahead),
// forklane_forklift_battery (gauge). If the link drops it stands where it is
// (the monitor plans it afresh when it is back).
#ifndef FORKLANE_FORKLIFT_FORKLIFT_AGENT_H_
#define FORKLANE_FORKLIFT_FORKLIFT_AGENT_H_

#include <atomic>
#include <cstdio>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "core/fleet/clock.h"
#include "core/map/warehouse_map.h"
#include "forklane/fleet/v1/fleet_monitor_service.grpc.pb.h"
#include "services/common/metrics.h"
#include "forklift/forklift_body.h"

namespace forklane::forklift {

struct AgentConfig {
  std::string id;
  std::string fleet_address;  // host:port of the fleet monitor
  map::NodeIndex start = map::kNoNode;
  double heading_deg = 0.0;
  absl::Duration report_period = absl::Milliseconds(100);  // wall time
  MotionKind motion = MotionKind::kPhysical;
  uint64_t seed = 1;
  std::string trace_path;  // empty: no trace
};

class ForkliftAgent {
 public:
  // `map`, `clock` and `metrics` (if not null) must outlive the agent.
  // kInvalidArgument when the body cannot be built; kNotFound when the trace
  // file cannot be written.
  static absl::StatusOr<std::unique_ptr<ForkliftAgent>> Create(const map::WarehouseMap& map,
                                                               const fleet::Clock& clock, AgentConfig config,
                                                               services::Metrics* metrics = nullptr);

  // Runs until Stop() (call it from another thread). Returns after the link
  // is closed.
  void Run();
  void Stop();

 private:
  ForkliftAgent(const map::WarehouseMap& map, const fleet::Clock& clock, AgentConfig config,
                std::unique_ptr<ForkliftBody> body, services::Metrics* metrics);
  // The progress report of now (advances the body); writes the trace.
  ::forklane::fleet::v1::ForkliftMessage Report() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void OnMessage(const ::forklane::fleet::v1::MonitorMessage& message) ABSL_LOCKS_EXCLUDED(mu_);
  // One session; returns when the stream ends or Stop() is called: true if
  // it was connected (its Hello went out). After a lost link the body stops.
  bool Session();

  const map::WarehouseMap& map_;
  const fleet::Clock& clock_;
  AgentConfig config_;
  std::atomic<bool> stopping_{false};
  absl::Mutex mu_;
  std::unique_ptr<ForkliftBody> body_ ABSL_GUARDED_BY(mu_);
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> trace_{nullptr, &std::fclose};
  int reported_step_ ABSL_GUARDED_BY(mu_) = -1;
  bool done_reported_ ABSL_GUARDED_BY(mu_) = true;
  bool death_reported_ ABSL_GUARDED_BY(mu_) = false;  // dead: its last report is sent
  grpc::ClientContext* context_ ABSL_GUARDED_BY(mu_) = nullptr;
  bool linked_ ABSL_GUARDED_BY(mu_) = false;  // its Hello went out on the stream of context_

  // All null without metrics.
  prometheus::Gauge* connected_ = nullptr;
  prometheus::Counter* connects_ = nullptr;
  prometheus::Counter* routes_ = nullptr;
  prometheus::Counter* reports_ = nullptr;
  prometheus::Counter* arrivals_ = nullptr;
  prometheus::Counter* departures_ = nullptr;
  prometheus::Family<prometheus::Counter>* problems_ = nullptr;
  prometheus::Counter* faults_ = nullptr;
  prometheus::Gauge* battery_ = nullptr;
  prometheus::Counter* field_ = nullptr;
  int64_t field_counted_ = 0;  // protective field activations counted in field_
};

}  // namespace forklane::forklift

#endif  // FORKLANE_FORKLIFT_FORKLIFT_AGENT_H_
