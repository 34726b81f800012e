// The dispatcher of the task-allocation service (DESIGN.md's data flow of one
// order; docs/allocation.md, "Dispatching"): a loop that turns queued orders
// into missions on the floor.
//
// Every round (Run calls Round every `interval` of wall time):
//   1. the fleet monitor lists the forklifts; the idle ones (parked, in
//      service, at a known node) are the candidates, except for those whose
//      battery asks for a charger (Fig. 3: "to a charger when the battery
//      asks"):
//      - one parked at a charger station with a battery below
//        `charged_above` is charging: it gets no order and stays there;
//      - one elsewhere with a battery below `charge_below` is sent to the
//        nearest charger station (straight-line distance) that no other
//        forklift stands at or drives to, and stays there once it arrives
//        (no depot return). With every charger taken it gets no order and
//        is sent home as in 3, to wait for a charger;
//      the battery is the listing's (0..1, as the forklift last reported;
//      0 means flat);
//   2. the allocation service assigns queued orders to them (AssignIdle:
//      the Hungarian round of docs/allocation.md); forklifts that hold an
//      order are left out;
//   3. every candidate left without an order that is not at its home depot
//      is sent home first (Fig. 3's "back to depot when idle"), so that it
//      frees the station it parked at before the new missions are planned
//      (where home is, and when to go: the depot rule, core/allocation/depot.h);
//   4. for each assignment routing plans the mission (stops: load at the
//      pickup, unload at the dropoff, once per pallet, then back to the
//      forklift's depot, Fig. 3) from a lead ahead and reserves it; the
//      order goes IN_PROGRESS and the fleet monitor sends the route down
//      the forklift's stream. The monitor reports DONE once the last unload
//      is over.
// The lead: a route must reach its forklift before its first departure, or
// the forklift drives all of it late, out of the windows it was planned in
// (and the others were planned around). Under load, planning and sending
// take a while (routing plans one mission at a time; a round's trips wait
// on each other): the lead is the larger of `lead_s` and 1.5 times the
// longest planning plus the longest sending (each of the last 64 trips,
// sending at least lead_s / 2), in warehouse time. A route that comes back
// from routing too late anyway (its first departure closer than that
// sending time) is not sent: routing
// takes the mission back and parks the forklift where it stands, in one call
// (ReleaseForklift with park_node), and the trip is tried again after its
// backoff, with the longer lead. (Should routing have given the node to
// another forklift meanwhile, the route is sent after all: late, as the
// lesser harm, and the fleet monitor reroutes it.)
// The trips of each step (1; 2 and 3's depot returns with the missions of
// forklifts parked on a station; the other missions) are planned and sent
// `parallel` at a time, so that one mission's wait on the fleet monitor and
// on its order's commit does not hold up the next one's planning (routing
// plans one mission at a time, against what it has reserved); each step
// waits for the one before.
// Each round first reconciles (Reconcile below). An order whose mission
// cannot be planned or sent goes back to QUEUED and is
// tried again in a later round, no sooner than its backoff (doubling from one
// round up to `max_backoff`); so are a depot return and a charger trip that
// could not be planned or sent. Rounds run one at a time.
//
// Metrics: forklane_allocation_dispatches_total{outcome} with outcome
// "dispatched", "no_route" (routing found no route now), "late" (planned
// too late to be sent), "failed" (a call failed);
// forklane_allocation_dispatch_lead_seconds (the lead now, warehouse
// seconds); forklane_allocation_depot_returns_total;
// forklane_allocation_charger_trips_total (low-battery forklifts sent to a
// charger); forklane_allocation_round_duration_seconds (a round, from the
// listing to the last mission sent).
#ifndef FORKLANE_SERVICES_ALLOCATION_DISPATCHER_H_
#define FORKLANE_SERVICES_ALLOCATION_DISPATCHER_H_

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/time/time.h"
#include "core/common/recent_max.h"
#include "core/fleet/clock.h"
#include "core/map/warehouse_map.h"
#include "forklane/fleet/v1/fleet_monitor_service.grpc.pb.h"
#include "forklane/routing/v1/routing_service.grpc.pb.h"
#include "services/allocation/allocation_service.h"
#include "absl/functional/any_invocable.h"
#include "absl/synchronization/mutex.h"
#include "services/common/metrics.h"
#include "services/common/worker_pool.h"

namespace forklane::services::allocation {

struct DispatcherConfig {
  absl::Duration interval = absl::Milliseconds(250);  // wall time between rounds
  double lead_s = 2.0;  // warehouse seconds between planning and the mission's start, at least
  absl::Duration rpc_timeout = absl::Seconds(5);
  absl::Duration max_backoff = absl::Seconds(10);  // wall time
  // Battery levels (0..1), 0 <= charge_below < charged_above <= 1: an idle
  // forklift below `charge_below` is sent to a charger; one at a charger
  // takes orders (or goes home) again once it reaches `charged_above`.
  double charge_below = 0.3;
  double charged_above = 0.9;
  int parallel = 4;  // trips planned and sent at once (1: one after the other)
};

class Dispatcher {
 public:
  // Everything given must outlive the dispatcher.
  Dispatcher(const map::WarehouseMap& map, const fleet::Clock& clock, AllocationService& service,
             std::shared_ptr<::forklane::routing::v1::Routing::StubInterface> routing,
             std::shared_ptr<::forklane::fleet::v1::FleetMonitor::StubInterface> fleet, Metrics& metrics,
             DispatcherConfig config = {});

  // One round (see the file comment). Errors: the fleet monitor could not
  // be asked (nothing was changed then).
  absl::Status Round();

  // Catches up on orders the fleet monitor finished but could not report
  // (task allocation was unreachable then): an idle forklift whose last
  // finished order (last_done_order_id) is the one it still holds in
  // progress here has that order DONE. Part of every round; returns the
  // orders so finished.
  std::vector<std::string> Reconcile(const ::forklane::fleet::v1::ListForkliftsResponse& fleet);

  // Rounds until Stop().
  void Run();
  void Stop() { stopping_ = true; }
  ~Dispatcher();

 private:
  struct Candidate {
    std::string id;
    map::NodeIndex node = map::kNoNode;
    map::NodeIndex home = map::kNoNode;  // its home node; kNoNode when unknown
  };

  // The charger nodes that a forklift in service stands at or drives to.
  absl::flat_hash_set<map::NodeIndex> TakenChargers(const ::forklane::fleet::v1::ListForkliftsResponse& fleet) const;
  bool AtCharger(map::NodeIndex node) const;

  // Plans and dispatches one assigned order; false when it went back to the queue.
  bool Dispatch(const DispatchItem& item, const Candidate& forklift);
  // Sends an idle forklift without an order to its home depot
  // (DepotToReturnTo, core/allocation/depot.h), if it is to go anywhere.
  void SendHome(const Candidate& forklift);
  // The charger nearest to `forklift` (straight-line) not in `taken`;
  // nullptr when every charger is taken.
  const map::Station* NearestFreeCharger(const Candidate& forklift,
                                         const absl::flat_hash_set<map::NodeIndex>& taken) const;
  // Sends a low-battery forklift to `charger` (a trip that could not be
  // planned or sent waits for its backoff).
  void SendToCharger(const Candidate& forklift, const map::Station& charger);
  // Runs `trips` at most config_.parallel at a time; returns when all are done.
  void RunAtOnce(std::vector<absl::AnyInvocable<void() &&>> trips);
  // Plans `stops` for `forklift`, which stands at `stands` (the fleet
  // monitor's listing), from the lead ahead and sends the route; the
  // outcome label.
  std::string PlanAndSend(const std::string& forklift, map::NodeIndex stands,
                          const std::vector<std::string>& stations, const std::string& order_id);
  // Routing takes back the mission of `forklift` (not sent) and parks it at
  // `node`, where it stands; false when routing could not.
  bool TakeBack(const std::string& forklift, const std::string& node);

  // The lead of a mission planned now (see the file comment), and the
  // longest send of late; a trip's planning and sending took these.
  Ticks Lead() const ABSL_LOCKS_EXCLUDED(lead_mu_);
  Ticks SendGuard() const ABSL_LOCKS_EXCLUDED(lead_mu_);
  Ticks SendGuardLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(lead_mu_);
  void Took(Ticks planning, std::optional<Ticks> sending) ABSL_LOCKS_EXCLUDED(lead_mu_);
  std::unique_ptr<grpc::ClientContext> Call() const;
  // Whether the backoff of `key` (an order id, "home:<forklift>" or
  // "charge:<forklift>") still holds it back; BackOff doubles it.
  bool HeldBack(const std::string& key) const ABSL_LOCKS_EXCLUDED(backoff_mu_);
  void BackOff(const std::string& key) ABSL_LOCKS_EXCLUDED(backoff_mu_);
  void ClearBackOff(const std::string& key) ABSL_LOCKS_EXCLUDED(backoff_mu_);

  const map::WarehouseMap& map_;
  const fleet::Clock& clock_;
  AllocationService& service_;
  std::shared_ptr<::forklane::routing::v1::Routing::StubInterface> routing_;
  std::shared_ptr<::forklane::fleet::v1::FleetMonitor::StubInterface> fleet_;
  DispatcherConfig config_;
  std::vector<const map::Station*> chargers_;  // the charger stations of the map
  std::atomic<bool> stopping_{false};
  bool listing_failed_ = false;  // the last round's listing failed; only touched by Round

  struct Backoff {
    absl::Time next_try;
    absl::Duration wait;
  };
  mutable absl::Mutex backoff_mu_;  // the trips of a round run at once
  absl::flat_hash_map<std::string, Backoff> backoff_ ABSL_GUARDED_BY(backoff_mu_);  // by key, see HeldBack
  std::unique_ptr<WorkerPool> pool_;  // the trips' threads; none when config_.parallel is 1

  // The last trips' planning and sending times (warehouse ticks).
  mutable absl::Mutex lead_mu_;
  RecentMax planning_ ABSL_GUARDED_BY(lead_mu_){64};
  RecentMax sending_ ABSL_GUARDED_BY(lead_mu_){64};
  prometheus::Gauge* lead_seconds_;

  prometheus::Family<prometheus::Counter>* dispatches_;
  prometheus::Counter* depot_returns_;
  prometheus::Counter* charger_trips_;
  prometheus::Histogram* round_seconds_;
};

}  // namespace forklane::services::allocation

#endif  // FORKLANE_SERVICES_ALLOCATION_DISPATCHER_H_
