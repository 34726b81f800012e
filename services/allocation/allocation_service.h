// The task-allocation service (forklane.allocation.v1.TaskAllocation,
// proto/forklane/allocation/v1/allocation_service.proto): a thin gRPC shell
// over the allocation core (core/allocation: CheckServable, OrderBook,
// SizeFleet, Allocate, SplitIntoStops) with its orders persisted in an
// OrderStore. Calls are serialized on one mutex; a call that changes orders
// checks the change against the book (OrderBook::CheckMove, CheckSubmit),
// commits it to the store and only then applies it to the book (O(log n) per
// change, no copy), so memory and disk never disagree and nothing is changed
// on error. A submission does not hold the mutex while its write is synced:
// it is queued for the store's next group commit (order_store.h) under the
// mutex, waited for outside it, and added to the book, in id order, once
// committed; so concurrent submissions share one fsync. Until then it is
// "pending": a retry of it waits for the same commit, and no read, count or
// assignment round sees it. The order gauges are kept from the book's counts
// (O(1) per change).
//
// An assignment round (AssignOrders, AssignIdle) considers the queued orders
// that existed at the round's time (queued at or before `now`); orders
// submitted later, while the round was on its way (a call to routing, the
// lock), wait for the next round. An order whose assignment the lifecycle
// refuses is left queued and logged, and the rest of the round goes on.
//
// Travel times (sizing and assignment) come from the routing service's
// TravelTimes (one call per sizing or assignment round, for the nodes that
// round needs) when SetRouting gave it one; without routing, or when routing
// does not answer, from the routing core run in-process on the same map and
// motion model (SippPlanner::TimeToGoal, the same turn-free times).
//
// Domain metrics (besides the RPC metrics of services/common/metrics.h):
//   forklane_allocation_orders_submitted_total    counter, orders created
//                                                 (idempotent retries not counted)
//   forklane_allocation_orders{state}             gauge, orders per state
//   forklane_allocation_assignments_total         counter, order-forklift pairs made
//   forklane_allocation_orders_completed_total    counter, orders that reached DONE
//   forklane_allocation_reassignments_total       counter, orders put back in the queue
//                                                 because their forklift was released
#ifndef FORKLANE_SERVICES_ALLOCATION_ALLOCATION_SERVICE_H_
#define FORKLANE_SERVICES_ALLOCATION_ALLOCATION_SERVICE_H_

#include <array>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/allocation/fleet_sizing.h"
#include "core/allocation/order.h"
#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/routing/sipp_planner.h"
#include "forklane/allocation/v1/allocation_service.grpc.pb.h"
#include "forklane/routing/v1/routing_service.grpc.pb.h"
#include "services/allocation/convert.h"
#include "services/allocation/order_store.h"
#include "services/common/event_log.h"
#include "services/common/metrics.h"

namespace forklane::services::allocation {

// An order assigned by a dispatch round, and the forklift it went to.
struct DispatchItem {
  std::string forklift_id;
  ::forklane::allocation::Order order;
};

class AllocationService final : public allocation_v1::TaskAllocation::Service {
 public:
  // Loads every order of `store` and replays its events through the core's
  // lifecycle rules. kDataLoss when the stored orders break them (the message
  // names the order). `map`, `store` and `metrics` must outlive the service;
  // `motion` must be valid.
  static absl::StatusOr<std::unique_ptr<AllocationService>> Create(const map::WarehouseMap& map,
                                                                   const map::MotionModel& motion,
                                                                   OrderStore& store, Metrics& metrics);

  using Ctx = grpc::ServerContext;

  grpc::Status SubmitOrder(Ctx*, const allocation_v1::SubmitOrderRequest*,
                           allocation_v1::SubmitOrderResponse*) override;
  grpc::Status GetOrder(Ctx*, const allocation_v1::GetOrderRequest*, allocation_v1::GetOrderResponse*) override;
  grpc::Status ListOrders(Ctx*, const allocation_v1::ListOrdersRequest*,
                          allocation_v1::ListOrdersResponse*) override;
  grpc::Status CountOrders(Ctx*, const allocation_v1::CountOrdersRequest*,
                           allocation_v1::CountOrdersResponse*) override;
  grpc::Status CancelOrder(Ctx*, const allocation_v1::CancelOrderRequest*,
                           allocation_v1::CancelOrderResponse*) override;
  grpc::Status SizeFleet(Ctx*, const allocation_v1::SizeFleetRequest*, allocation_v1::SizeFleetResponse*) override;
  grpc::Status AssignOrders(Ctx*, const allocation_v1::AssignOrdersRequest*,
                            allocation_v1::AssignOrdersResponse*) override;
  grpc::Status ReportOrderState(Ctx*, const allocation_v1::ReportOrderStateRequest*,
                                allocation_v1::ReportOrderStateResponse*) override;
  grpc::Status ReleaseForklift(Ctx*, const allocation_v1::ReleaseForkliftRequest*,
                               allocation_v1::ReleaseForkliftResponse*) override;
  grpc::Status WatchOrders(Ctx*, const allocation_v1::WatchOrdersRequest*,
                           grpc::ServerWriter<allocation_v1::OrderUpdate>*) override;

  // Ends every WatchOrders stream, so that a shutdown can drain.
  void Stop();

  // Travel times from this routing service from now on (see above). Call
  // before serving.
  void SetRouting(std::shared_ptr<::forklane::routing::v1::Routing::StubInterface> routing) {
    routing_ = std::move(routing);
  }

  // For the dispatcher (services/allocation/dispatcher.h), in-process:
  // one assignment round over `forklifts` (idle forklifts by id and node);
  // those that hold an assigned or in-progress order are left out, and so
  // are the queued orders in `held_back`. The assigned orders are ASSIGNED
  // when this returns.
  absl::StatusOr<std::vector<DispatchItem>> AssignIdle(
      const std::vector<::forklane::allocation::IdleForklift>& forklifts, Ticks now,
      const absl::flat_hash_set<std::string>& held_back);
  // Makes the travel-time tables of every station ahead (the in-process
  // travel times: SippPlanner::WarmStations, turn-free) until `stop`;
  // returns how many. Safe beside the calls.
  int WarmStationTables(const std::function<bool()>& stop) const;
  // One lifecycle step of an order (the dispatcher's IN_PROGRESS, or QUEUED
  // when its mission could not be planned or sent), committed.
  absl::Status MoveOrder(const std::string& order_id, ::forklane::allocation::OrderState to, Ticks time);
  // The order `forklift` holds in progress, if any.
  std::optional<std::string> InProgressOrderOf(const std::string& forklift) const;

 private:
  // One state change for ApplyMoves.
  struct Move {
    std::string order_id;
    ::forklane::allocation::OrderState to;
    std::optional<std::string> forklift;  // only for kAssigned
  };

  AllocationService(const map::WarehouseMap& map, const map::MotionModel& motion, OrderStore& store,
                    Metrics& metrics);
  absl::Status Restore();
  // Turn-free driving time in seconds, -1 when unreachable (TravelTimeFn),
  // computed in-process.
  double Travel(map::NodeIndex from, map::NodeIndex to) const;
  // Travel times fetched from routing, by (from, to); empty without routing
  // or when it fails.
  using TravelTable = absl::flat_hash_map<std::pair<map::NodeIndex, map::NodeIndex>, double>;
  TravelTable FetchTravel(const std::vector<map::NodeIndex>& from, const std::vector<map::NodeIndex>& to) const;
  // What sizing and assignment use: `table`, else Travel.
  ::forklane::allocation::TravelTimeFn TravelFn(const TravelTable& table) const;
  // The table for sizing or assigning `orders` from `starts`.
  TravelTable FetchFor(const std::vector<::forklane::allocation::Order>& orders,
                       const std::vector<map::NodeIndex>& starts) const;
  std::vector<::forklane::allocation::Order> QueuedOrders() const ABSL_LOCKS_EXCLUDED(mu_);
  // Applies `moves` at `time` to a copy of the book, commits them to the store
  // in one transaction, then adopts the copy and publishes the changes. All
  // or nothing.
  absl::Status ApplyMoves(const std::vector<Move>& moves, Ticks time) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // The assignment round of AssignOrders and AssignIdle, on validated input.
  absl::StatusOr<::forklane::allocation::Allocation> AssignLocked(
      const std::vector<::forklane::allocation::IdleForklift>& forklifts, Ticks now,
      const absl::flat_hash_set<std::string>& held_back, const TravelTable& travel)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  std::vector<::forklane::allocation::Stop> StopsOf(const std::string& order_id) const
      ABSL_SHARED_LOCKS_REQUIRED(mu_);
  // Queues the order's current state for WatchOrders.
  void Publish(const std::string& order_id) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void UpdateGauges() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Adds the committed pending submissions to the book, in id order, up to
  // the first still waiting for its commit; drops the failed ones.
  void DrainPending() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Whether `forklift` holds an assigned or in-progress order; its id.
  std::optional<std::string> UnfinishedOrderOf(const std::string& forklift) const ABSL_SHARED_LOCKS_REQUIRED(mu_);

  // A submission queued for the store's next commit, not yet in the book.
  struct PendingSubmit {
    ::forklane::allocation::Order order;
    OrderStore::TicketPtr ticket;
  };

  const map::WarehouseMap& map_;
  ::forklane::allocation::ServiceTimes times_;
  ::forklane::routing::SippPlanner planner_;
  OrderStore& store_;
  Metrics& metrics_;
  std::shared_ptr<::forklane::routing::v1::Routing::StubInterface> routing_;
  mutable absl::Mutex mu_;
  ::forklane::allocation::OrderBook book_ ABSL_GUARDED_BY(mu_);
  int next_number_ ABSL_GUARDED_BY(mu_) = 1;  // of the next order id, "o-<n>"
  std::map<int, PendingSubmit> pending_ ABSL_GUARDED_BY(mu_);  // by id number
  absl::flat_hash_map<std::string, int> pending_requests_ ABSL_GUARDED_BY(mu_);  // request_id -> number

  EventLog<allocation_v1::OrderUpdate> updates_{1024};  // for WatchOrders (and resumes)
  prometheus::Counter* submitted_;
  prometheus::Family<prometheus::Gauge>* orders_;
  std::array<prometheus::Gauge*, 6> state_gauges_{};  // by OrderState, as kAllStates
  prometheus::Counter* assignments_;
  prometheus::Counter* completed_;
  prometheus::Counter* reassignments_;
};

}  // namespace forklane::services::allocation

#endif  // FORKLANE_SERVICES_ALLOCATION_ALLOCATION_SERVICE_H_
