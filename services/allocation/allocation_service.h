// The task-allocation service (forklane.allocation.v1.TaskAllocation,
// proto/forklane/allocation/v1/allocation_service.proto): a thin gRPC shell
// over the allocation core (core/allocation: OrderBook, SizeFleet, Allocate,
// SplitIntoStops) with its orders persisted in an OrderStore. Calls are
// serialized on one mutex; a call that changes orders applies the change to a
// copy of the book, commits it to the store and only then adopts the copy
// (O(orders) per change, fine for a first version), so memory and disk never
// disagree and nothing is changed on error.
//
// Travel times (sizing and assignment) come from the routing core run
// in-process on the same map and motion model (SippPlanner::TimeToGoal, the
// turn-free times that routing's TravelTimes RPC also serves). That is fine
// while the service talks to nobody; later it will ask the routing service.
//
// Domain metrics (besides the RPC metrics of services/common/metrics.h):
//   forklane_allocation_orders_submitted_total    counter, orders created
//                                                 (idempotent retries not counted)
//   forklane_allocation_orders{state}             gauge, orders per state
//   forklane_allocation_assignments_total         counter, order-forklift pairs made
//   forklane_allocation_orders_completed_total    counter, orders that reached DONE
#ifndef FORKLANE_SERVICES_ALLOCATION_ALLOCATION_SERVICE_H_
#define FORKLANE_SERVICES_ALLOCATION_ALLOCATION_SERVICE_H_

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/allocation/fleet_sizing.h"
#include "core/allocation/order.h"
#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/routing/sipp_planner.h"
#include "forklane/allocation/v1/allocation_service.grpc.pb.h"
#include "services/allocation/convert.h"
#include "services/allocation/order_store.h"
#include "services/common/metrics.h"

namespace forklane::services::allocation {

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
  grpc::Status CancelOrder(Ctx*, const allocation_v1::CancelOrderRequest*,
                           allocation_v1::CancelOrderResponse*) override;
  grpc::Status SizeFleet(Ctx*, const allocation_v1::SizeFleetRequest*, allocation_v1::SizeFleetResponse*) override;
  grpc::Status AssignOrders(Ctx*, const allocation_v1::AssignOrdersRequest*,
                            allocation_v1::AssignOrdersResponse*) override;
  grpc::Status ReportOrderState(Ctx*, const allocation_v1::ReportOrderStateRequest*,
                                allocation_v1::ReportOrderStateResponse*) override;
  grpc::Status ReleaseForklift(Ctx*, const allocation_v1::ReleaseForkliftRequest*,
                               allocation_v1::ReleaseForkliftResponse*) override;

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
  // Turn-free driving time in seconds, -1 when unreachable (TravelTimeFn).
  double Travel(map::NodeIndex from, map::NodeIndex to) const;
  // Applies `moves` at `time` to a copy of the book, commits them to the store
  // in one transaction, then adopts the copy. All or nothing.
  absl::Status ApplyMoves(const std::vector<Move>& moves, Ticks time) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void UpdateGauges() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const map::WarehouseMap& map_;
  ::forklane::allocation::ServiceTimes times_;
  ::forklane::routing::SippPlanner planner_;
  OrderStore& store_;
  Metrics& metrics_;
  mutable absl::Mutex mu_;
  ::forklane::allocation::OrderBook book_ ABSL_GUARDED_BY(mu_);
  int next_number_ ABSL_GUARDED_BY(mu_) = 1;  // of the next order id, "o-<n>"
  prometheus::Counter* submitted_;
  prometheus::Family<prometheus::Gauge>* orders_;
  prometheus::Counter* assignments_;
  prometheus::Counter* completed_;
};

}  // namespace forklane::services::allocation

#endif  // FORKLANE_SERVICES_ALLOCATION_ALLOCATION_SERVICE_H_
