// The fleet monitor service (forklane.fleet.v1.FleetMonitor, proto/forklane/
// fleet/v1/fleet_monitor_service.proto): a thin shell over the fleet core's
// Supervisor (core/fleet/supervisor.h), which makes every decision. The
// service converts the wire to domain values and back (convert.h), keeps the
// forklifts' streams (session_registry.h), carries out the commands the
// supervisor returns (routes and stops down the streams, bodies seen, fault
// notices, fleet events to WatchFleet, ended links, log lines), implements
// the supervisor's ports over the routing and task-allocation stubs
// (grpc_ports.h) and exports its stats as metrics.
//
// Metrics: forklane_fleet_forklifts{state} (gauge),
// forklane_fleet_reroutes_total, forklane_fleet_alerts_total, forklane_fleet_waits_total,
// forklane_fleet_sent_home_total,
// forklane_fleet_progress_reports_total, forklane_fleet_orders_done_total,
// forklane_fleet_faults_injected_total{kind}, forklane_fleet_faults_active
// (gauge), forklane_fleet_closed_arcs (gauge: arcs closed in routing for
// faults and wrecks), forklane_fleet_bodies_dropped_total (BodySeen messages
// not queued for a forklift that had kMaxQueuedWrites waiting: one that does
// not read), forklane_fleet_message_wait_seconds (from a forklift's message
// read to its handling starting: the queue for the workers) and
// forklane_fleet_messages_waiting (gauge: forklifts with a message read and
// not handled yet), forklane_fleet_message_handling_seconds (its handling, the supervisor's
// decisions and the writes they queue), forklane_fleet_report_age_seconds
// (warehouse seconds from the time a progress report names to its handling
// starting: the link's delay, the wait and any clock skew together) and
// forklane_fleet_link_write_seconds (from a message queued for a forklift to
// its write done).
//
// The forklifts' streams (Connect) use gRPC's callback API: no thread per
// stream. Each stream has one read outstanding at a time; what it reads is
// handled on a pool of `workers` threads (the supervisor's calls may block on
// routing and task allocation, which callback threads must not), and the
// next read starts when the handling is done: a forklift's messages are
// handled one at a time and in order, and one that sends faster than it is
// handled waits in gRPC's flow control. Writes are queued per stream and
// sent one after the other; a writer never waits for a forklift.
#ifndef FORKLANE_SERVICES_FLEET_MONITOR_FLEET_MONITOR_SERVICE_H_
#define FORKLANE_SERVICES_FLEET_MONITOR_FLEET_MONITOR_SERVICE_H_

#include <memory>

#include "absl/container/flat_hash_set.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "core/fleet/clock.h"
#include "core/fleet/progress_monitor.h"
#include "core/fleet/supervisor.h"
#include "core/map/warehouse_map.h"
#include "forklane/allocation/v1/allocation_service.grpc.pb.h"
#include "forklane/fleet/v1/fleet_monitor_service.grpc.pb.h"
#include "forklane/routing/v1/routing_service.grpc.pb.h"
#include "services/common/event_log.h"
#include "services/common/metrics.h"
#include "services/common/worker_pool.h"
#include "services/fleet_monitor/grpc_ports.h"
#include "services/fleet_monitor/session_registry.h"

namespace forklane::services::fleet_monitor {

namespace fleet_v1 = ::forklane::fleet::v1;

class FleetMonitorService final : public fleet_v1::FleetMonitor::WithCallbackMethod_Connect<fleet_v1::FleetMonitor::Service> {
 public:
  // Threads that handle the forklifts' messages.
  static constexpr int kDefaultWorkers = 8;
  // Messages waiting to be written to one stream beyond which bodies seen
  // are dropped (routes, stops and fault notices are always queued).
  static constexpr size_t kMaxQueuedWrites = 256;

  // `routing` may be null (then status 1 is reported but no route replanned);
  // `allocation` may be null (then no order states are reported). `map`,
  // `clock` and `metrics` must outlive the service.
  FleetMonitorService(const map::WarehouseMap& map, const fleet::Clock& clock, fleet::MonitorConfig config,
                      Metrics& metrics,
                      std::shared_ptr<::forklane::routing::v1::Routing::StubInterface> routing,
                      std::shared_ptr<::forklane::allocation::v1::TaskAllocation::StubInterface> allocation =
                          nullptr,
                      int workers = kDefaultWorkers);
  ~FleetMonitorService() override;

  using WithCallbackMethod_Connect::Connect;
  grpc::ServerBidiReactor<fleet_v1::ForkliftMessage, fleet_v1::MonitorMessage>* Connect(
      grpc::CallbackServerContext* context) override;
  grpc::Status Dispatch(grpc::ServerContext* context, const fleet_v1::DispatchRequest* request,
                        fleet_v1::DispatchResponse* response) override;
  grpc::Status ListForklifts(grpc::ServerContext* context, const fleet_v1::ListForkliftsRequest* request,
                             fleet_v1::ListForkliftsResponse* response) override;
  grpc::Status WatchFleet(grpc::ServerContext* context, const fleet_v1::WatchFleetRequest* request,
                          grpc::ServerWriter<fleet_v1::FleetEvent>* writer) override;
  grpc::Status GetTrajectories(grpc::ServerContext* context, const fleet_v1::GetTrajectoriesRequest* request,
                               fleet_v1::GetTrajectoriesResponse* response) override;
  grpc::Status InjectFault(grpc::ServerContext* context, const fleet_v1::Fault* request,
                           fleet_v1::Fault* response) override;
  grpc::Status ListFaults(grpc::ServerContext* context, const fleet_v1::ListFaultsRequest* request,
                          fleet_v1::ListFaultsResponse* response) override;
  grpc::Status ClearFault(grpc::ServerContext* context, const fleet_v1::ClearFaultRequest* request,
                          fleet_v1::Fault* response) override;

  // Takes silent forklifts out of service (status 2) and ends the stalls
  // whose time is over; call it periodically. A forklift whose message has
  // been read and waits for a worker is not silent.
  void CheckSilence();
  // Waits up to `wait` for forklifts queued for a reroute and reroutes them
  // (Supervisor::RerouteDeferred); call it in a loop on a thread of its own.
  bool RerouteQueued(absl::Duration wait);
  // Ends every stream (Connect and WatchFleet) so that a shutdown can drain;
  // the forklifts stay as they are.
  void Stop();

 private:
  class Link;  // one forklift's stream (its reactor)

  // The supervisor's stats as Prometheus metrics, updated as they change
  // (under the supervisor's lock: whoever sees a change also sees its metric).
  class StatsExporter final : public fleet::StatsObserver {
   public:
    explicit StatsExporter(prometheus::Registry& registry);
    void StatsChanged(const fleet::SupervisorStats& stats) override;

   private:
    absl::Mutex mu_;
    fleet::SupervisorStats exported_ ABSL_GUARDED_BY(mu_);
    prometheus::Family<prometheus::Gauge>* forklifts_;
    prometheus::Counter* reroutes_;
    prometheus::Counter* alerts_;
    prometheus::Counter* waits_;
    prometheus::Counter* sent_home_;
    prometheus::Counter* reports_;
    prometheus::Counter* orders_done_;
    prometheus::Family<prometheus::Counter>* faults_injected_;
    prometheus::Gauge* faults_active_;
    prometheus::Gauge* closed_arcs_;
  };
  // Carries out the supervisor's commands of one call, in order, and keeps
  // the first route that could not be written.
  class Executor final : public fleet::CommandSink {
   public:
    explicit Executor(FleetMonitorService& service) : service_(service) {}
    void Execute(const fleet::Commands& commands) override;
    // kNotFound (no link) or kUnavailable (its stream is closed) for the
    // first route not written; OK otherwise.
    const absl::Status& route_failure() const { return route_failure_; }

   private:
    FleetMonitorService& service_;
    absl::Status route_failure_;
  };

  const map::WarehouseMap& map_;
  const fleet::Clock& clock_;
  Metrics& metrics_;
  std::unique_ptr<GrpcRoutingPort> routing_;
  std::unique_ptr<GrpcAllocationPort> allocation_;
  StatsExporter stats_;
  fleet::Supervisor supervisor_;
  SessionRegistry sessions_;
  EventLog<fleet_v1::FleetEvent> events_{1024};  // recent, for WatchFleet
  // Forklifts with a message read and not handled yet (waiting for a worker
  // or being handled).
  absl::Mutex waiting_mu_;
  absl::flat_hash_set<std::string> waiting_ ABSL_GUARDED_BY(waiting_mu_);
  prometheus::Gauge* messages_waiting_;  // waiting_.size()
  prometheus::Counter* bodies_dropped_;
  prometheus::Histogram* message_wait_;      // read -> its handling starts
  prometheus::Histogram* message_handling_;  // its handling, to the next read
  prometheus::Histogram* report_age_;        // a report's own time -> its handling starts
  prometheus::Histogram* write_time_;        // a message queued -> its write done
  // Last: destroyed first, after running what is queued (the links' handling
  // uses everything above).
  WorkerPool workers_;
};

}  // namespace forklane::services::fleet_monitor

#endif  // FORKLANE_SERVICES_FLEET_MONITOR_FLEET_MONITOR_SERVICE_H_
