// The fleet monitor service (forklane.fleet.v1.FleetMonitor, proto/forklane/
// fleet/v1/fleet_monitor_service.proto): one bidirectional stream per
// forklift; progress goes into the core's ProgressMonitor, whose decisions
// (the paper's status 0/1/2) the service acts on: status 1 asks routing to
// replan (Steps 5-6) and sends the new route down the stream; status 2 takes
// the forklift out of service and raises an operator alert. State changes and
// alerts fan out to WatchFleet subscribers.
//
// With a task-allocation stub, the monitor closes the loop of an order: when a
// route dispatched for an order is done it reports the order DONE, and when a
// forklift is taken out of service (status 2) it releases the forklift there,
// so that its unfinished orders are queued again and reassigned.
//
// It also records every forklift's executed trajectory from the NodeEvents of
// its reports (GetTrajectories), which the conflict checker can verify.
//
// Faults (faults.h, docs/faults.md): InjectFault passes a fault on to the
// simulated world (world faults to every forklift, also to each one that
// connects later; a forklift's own fault to it alone). A forklift taken out
// of service leaves a wreck where it last reported: a KILL_FORKLIFT fault
// with that position, sent to the others, whose arcs the monitor closes in
// routing. ClearFault takes a fault away and reopens in routing the arcs it
// had made forklifts report blocked (or that its wreck closed).
//
// Metrics: forklane_fleet_forklifts{state} (gauge),
// forklane_fleet_reroutes_total, forklane_fleet_alerts_total,
// forklane_fleet_progress_reports_total, forklane_fleet_orders_done_total,
// forklane_fleet_faults_injected_total{kind}, forklane_fleet_faults_active
// (gauge), forklane_fleet_closed_arcs (gauge: arcs closed in routing for
// faults and wrecks).
#ifndef FORKLANE_SERVICES_FLEET_MONITOR_FLEET_MONITOR_SERVICE_H_
#define FORKLANE_SERVICES_FLEET_MONITOR_FLEET_MONITOR_SERVICE_H_

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/synchronization/mutex.h"
#include "core/fleet/clock.h"
#include "core/fleet/progress_monitor.h"
#include "core/map/warehouse_map.h"
#include "forklane/allocation/v1/allocation_service.grpc.pb.h"
#include "forklane/fleet/v1/fleet_monitor_service.grpc.pb.h"
#include "forklane/routing/v1/routing_service.grpc.pb.h"
#include "services/common/event_log.h"
#include "services/common/metrics.h"
#include "services/fleet_monitor/faults.h"

namespace forklane::services::fleet_monitor {

namespace fleet_v1 = ::forklane::fleet::v1;
namespace common_v1 = ::forklane::common::v1;

class FleetMonitorService final : public fleet_v1::FleetMonitor::Service {
 public:
  // `routing` may be null (then status 1 is reported but no route replanned);
  // `allocation` may be null (then no order states are reported). `map`,
  // `clock` and `metrics` must outlive the service.
  FleetMonitorService(const map::WarehouseMap& map, const fleet::Clock& clock,
                      fleet::MonitorConfig config, Metrics& metrics,
                      std::shared_ptr<::forklane::routing::v1::Routing::StubInterface> routing,
                      std::shared_ptr<::forklane::allocation::v1::TaskAllocation::StubInterface> allocation =
                          nullptr);
  ~FleetMonitorService() override;

  grpc::Status Connect(grpc::ServerContext* context,
                       grpc::ServerReaderWriter<fleet_v1::MonitorMessage, fleet_v1::ForkliftMessage>* stream)
      override;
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
  // whose time is over; call it periodically.
  void CheckSilence();
  // Ends every stream (Connect and WatchFleet) so that a shutdown can drain.
  void Stop();

 private:
  using Stream = grpc::ServerReaderWriter<fleet_v1::MonitorMessage, fleet_v1::ForkliftMessage>;
  std::atomic<bool> stopping_{false};  // Stop() was called: streams end, forklifts stay as they are
  struct Session {
    Stream* stream = nullptr;
    grpc::ServerContext* context = nullptr;
    absl::Mutex write_mu;
    common_v1::Route route;  // the last route sent
  };
  // What the monitor keeps of a forklift beyond its stream (and beyond the
  // core's ProgressMonitor): where it is, what it serves, where it went.
  struct Record {
    std::string home_node;  // of its first Hello
    std::string last_node;  // the last node reached (or of the last Hello)
    std::string order_id;   // the order its current route serves, until done
    int order_done_step = -1;  // the route step whose service (the last unload) finishes it
    std::string last_done_order_id;  // the last order it finished
    std::vector<fleet_v1::Visit> trajectory;
    bool out_of_service = false;
    double battery = 1.0;  // as last reported
    double speed_factor = 1.0;     // its top speed as a fraction of the fleet's, as last reported
    double stalled_until_s = 0.0;  // its drive is stopped until then, as last reported
    std::optional<double> heading_deg;  // of its pose, as last reported
    bool stuck = false;  // out of service only because routing found no way for it
    // x, y as last reported, also out of service (the core's snapshot stops
    // following it then, but its body still counts for the others: BodySeen).
    std::optional<std::pair<double, double>> position;
  };

  absl::Status Handle(const std::string& id, const fleet_v1::Progress& progress);
  // Appends a NodeEvent to the forklift's trajectory.
  static void AddEvent(Record& r, const fleet_v1::NodeEvent& event);
  // The order of `id` is done when this returns true (its last unload is
  // over, or its route is), judged from the core's progress and `events`.
  bool OrderFinished(const std::string& id, const Record& r, const fleet_v1::Progress& progress) const
      ABSL_SHARED_LOCKS_REQUIRED(mu_);
  // Tells task allocation that `order_id` is done (retried a few times).
  void ReportDone(const std::string& id, const std::string& order_id);
  // Tells task allocation that the forklift is out of service.
  void ReleaseInAllocation(const std::string& id);
  // Tells routing that the forklift is out of service (its reservations go).
  void ReleaseInRouting(const std::string& id);
  // Removes the wreck (KILL_FORKLIFT fault) of `id`, if any: its arcs reopen
  // and every other forklift is told. `why` goes to the log.
  void TowWreckOf(const std::string& id, absl::string_view why) ABSL_LOCKS_EXCLUDED(mu_);
  // Cancels the stream of `id`, if connected; a forklift still alive
  // reconnects (ForkliftAgent) and starts afresh (Connect).
  void EndSession(const std::string& id) ABSL_LOCKS_EXCLUDED(mu_);
  // Out of service (marked so, its trajectory closed at `time_s`) and
  // released in task allocation (its orders queued again) and routing.
  void Release(const std::string& id, double time_s) ABSL_LOCKS_EXCLUDED(mu_);
  // A forklift that said Goodbye before its stream ended: out of service and
  // released, with a fleet event but no alert and no wreck.
  void SignOff(const std::string& id, const std::string& reason) ABSL_LOCKS_EXCLUDED(mu_);
  // Tells the forklifts near `id` of its body as `progress` reports it
  // (BodySeen, for their protective fields), and keeps its position.
  void RelayBody(const std::string& id, const ::forklane::fleet::v1::Progress& progress) ABSL_LOCKS_EXCLUDED(mu_);
  // `depth` > 0: a reroute this one asked for (of a forklift crossing a
  // stuck one); it does not reroute others in turn.
  void Act(const std::string& id, const fleet::Decision& decision, int depth = 0) ABSL_LOCKS_EXCLUDED(mu_);
  // Reroutes (at depth 1) every forklift routing named in `response` as
  // crossing `id`, with `reason`.
  void RerouteCrossing(const std::string& id, const ::forklane::routing::v1::ReplanResponse& response,
                       const std::string& reason) ABSL_LOCKS_EXCLUDED(mu_);
  // Routing's Replan of `id` as `decision` says (closing its faulty arc),
  // from where it really is: on its way along an arc, or stalled.
  grpc::Status Replan(const std::string& id, const fleet::Decision& decision,
                      ::forklane::routing::v1::ReplanResponse* response) ABSL_LOCKS_EXCLUDED(mu_);
  absl::Status SendRoute(const std::string& id, const common_v1::Route& route) ABSL_LOCKS_EXCLUDED(mu_);
  void Publish(fleet_v1::FleetEvent event);
  // Writes to one session; false when its stream is closed.
  static bool Send(Session& session, const fleet_v1::MonitorMessage& message);
  // Writes to every connected forklift but `except`.
  void SendToAll(const fleet_v1::MonitorMessage& message, const std::string& except = "") ABSL_LOCKS_EXCLUDED(mu_);
  // Leaves the wreck of forklift `id`, just taken out of service, at its
  // last position: in the fault book, with the other forklifts, and as
  // closed arcs in routing.
  void LeaveWreck(const std::string& id) ABSL_LOCKS_EXCLUDED(mu_);
  // Opens in routing the arcs that a cleared world fault had closed.
  void ReopenArcsOf(const fleet_v1::Fault& cleared) ABSL_LOCKS_EXCLUDED(mu_);
  // Opens (or closes) `arcs` in routing, logging each with the fault's id.
  void SetArcsInRouting(const std::vector<map::ArcIndex>& arcs, bool open, const std::string& fault_id)
      ABSL_LOCKS_EXCLUDED(mu_);
  void UpdateFaultGauges() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  fleet_v1::ForkliftStatus StatusOf(const fleet::ForkliftSnapshot& snapshot) const
      ABSL_SHARED_LOCKS_REQUIRED(mu_);
  void UpdateGauges() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const map::WarehouseMap& map_;
  const fleet::Clock& clock_;
  Metrics& metrics_;
  std::shared_ptr<::forklane::routing::v1::Routing::StubInterface> routing_;
  std::shared_ptr<::forklane::allocation::v1::TaskAllocation::StubInterface> allocation_;

  mutable absl::Mutex mu_;
  fleet::ProgressMonitor monitor_ ABSL_GUARDED_BY(mu_);
  absl::flat_hash_map<std::string, std::shared_ptr<Session>> sessions_ ABSL_GUARDED_BY(mu_);
  absl::flat_hash_map<std::string, Record> records_ ABSL_GUARDED_BY(mu_);
  FaultBook faults_ ABSL_GUARDED_BY(mu_);
  // Forklifts whose report Handle is acting on (a replan may take a while):
  // their next report waits on the link, so they are not silent.
  absl::flat_hash_set<std::string> acting_ ABSL_GUARDED_BY(mu_);
  // Arcs closed in routing because a forklift reported them blocked or a
  // wreck stands in them; reopened when the fault behind them is cleared.
  absl::flat_hash_set<map::ArcIndex> closed_arcs_ ABSL_GUARDED_BY(mu_);

  EventLog<fleet_v1::FleetEvent> events_{1024};  // recent, for WatchFleet

  prometheus::Family<prometheus::Gauge>* forklifts_;
  prometheus::Counter* reroutes_;
  prometheus::Counter* alerts_;
  prometheus::Counter* reports_;
  prometheus::Counter* orders_done_;
  prometheus::Family<prometheus::Counter>* faults_injected_;
  prometheus::Gauge* faults_active_;
  prometheus::Gauge* closed_arcs_gauge_;
};

}  // namespace forklane::services::fleet_monitor

#endif  // FORKLANE_SERVICES_FLEET_MONITOR_FLEET_MONITOR_SERVICE_H_
