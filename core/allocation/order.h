// -----------------------------------------------------------------------------
// File: order.h
// -----------------------------------------------------------------------------
//
// Transport orders and their lifecycle, for the task-allocation service
// (Vivaldini et al. 2010, section III, Step 1: "according to the requests, the
// routing system checks the quantity of robotic forklifts necessary to execute
// the tasks, and assigns each task to a forklift"; "one task cannot be
// attributed to several robotic forklifts").
//
// An Order asks for `pallets` pallets to be carried from a loading station to
// an unloading station. Its lifecycle (docs/allocation.md has the table):
//
//   queued -> assigned -> in_progress -> done | failed
//   queued | assigned -> cancelled
//   assigned | in_progress -> queued      (reassignment: forklift taken out)
//
// done, failed and cancelled are final. CheckTransition is the single source
// of truth for these rules; OrderBook applies them and records each order's
// forklift and history.
#ifndef FORKLANE_CORE_ALLOCATION_ORDER_H_
#define FORKLANE_CORE_ALLOCATION_ORDER_H_

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/common/time.h"
#include "core/map/warehouse_map.h"

namespace forklane::allocation {

inline constexpr int kMaxPalletsPerOrder = 100;

struct Order {
  std::string id;
  // Idempotency key chosen by the client: resubmitting the same request is
  // harmless (see OrderBook::Submit).
  std::string request_id;
  std::string pickup_station;   // a loading station of the map
  std::string dropoff_station;  // an unloading station of the map
  int pallets = 1;              // one pallet per trip, in [1, kMaxPalletsPerOrder]
  std::optional<Ticks> due_time;  // warehouse time by which it should be done
  Ticks created = 0;

  friend bool operator==(const Order&, const Order&) = default;
};

enum class OrderState { kQueued, kAssigned, kInProgress, kDone, kFailed, kCancelled };

// "ORDER_STATE_QUEUED", "ORDER_STATE_ASSIGNED", "ORDER_STATE_IN_PROGRESS",
// "ORDER_STATE_DONE", "ORDER_STATE_FAILED", "ORDER_STATE_CANCELLED".
absl::string_view OrderStateName(OrderState state);

// OK when an order may go from `from` to `to` (see the file comment);
// otherwise kFailedPrecondition naming both states. Staying in the same state
// is not a transition and is refused too.
absl::Status CheckTransition(OrderState from, OrderState to);

// The order rules (docs/allocation.md, "Orders"). Each rule is written once,
// here, and ValidateOrder applies all of them. CheckServable (fleet_sizing.h)
// adds the one rule that needs travel times and is how an order gets in: the
// service's SubmitOrder before it queues one, SizeFleet and Allocate on their
// input. Every error names the order (its id, or its request_id when the id
// is empty) and the field and value that is wrong.

// An order has an id and a request_id. kInvalidArgument otherwise:
// "order with request_id 'r7': empty id", "order 'o7': empty request_id".
absl::Status CheckOrderIds(const Order& order);

// An order carries 1..kMaxPalletsPerOrder pallets (both ends included).
// kInvalidArgument otherwise: "order 'o1': pallets 0 outside [1, 100]".
absl::Status CheckPallets(const Order& order);

// A due time, when there is one, is a warehouse time (>= 0; it may lie
// before the order's creation: such an order is simply late). kInvalidArgument
// otherwise: "order 'o1': due_time -5 ms is negative".
absl::Status CheckDueTime(const Order& order);

// The pickup and dropoff are given, two different stations of `map`, the
// pickup a loading station and the dropoff an unloading one. Checked in that
// order (the same station cannot be of both kinds, so pickup == dropoff is
// reported as itself). Errors:
//   kInvalidArgument: "order 'o1': empty pickup_station" (or dropoff_station);
//     "order 'o1': pickup and dropoff are both station 'L1'";
//     "order 'o1': pickup station 'D1' is of kind depot, not loading";
//   kNotFound: "order 'o1': station 'L9' is not a station of map 'line'
//     (pickup station 'L9')".
absl::Status CheckStations(const Order& order, const map::WarehouseMap& map);

// Every rule above, in the order CheckOrderIds, CheckStations, CheckPallets,
// CheckDueTime; the first error is returned.
absl::Status ValidateOrder(const Order& order, const map::WarehouseMap& map);

struct OrderEvent {
  OrderState state = OrderState::kQueued;
  Ticks time = 0;

  friend bool operator==(const OrderEvent&, const OrderEvent&) = default;
};

struct OrderRecord {
  Order order;
  OrderState state = OrderState::kQueued;
  // Set while assigned or in progress and kept once the order is final; cleared
  // when the order goes back to the queue.
  std::optional<std::string> forklift;
  // Every state the order has been in, oldest first; starts with
  // (kQueued, order.created).
  std::vector<OrderEvent> history;
};

// The orders known to the allocator, in submission order. Every operation
// either succeeds completely or changes nothing.
class OrderBook {
 public:
  // Adds `order` in state kQueued and returns its id. Idempotency: when an
  // order with the same request_id exists and has the same content (pickup,
  // dropoff, pallets, due_time; the id and the creation time may differ, as a
  // client retry gets fresh ones), returns that order's id and adds nothing.
  // Errors: kInvalidArgument for an empty id or request_id (CheckOrderIds);
  // kAlreadyExists for a known request_id with different content, or a known
  // order id. Submit does not know the map: call ValidateOrder first.
  absl::StatusOr<std::string> Submit(const Order& order);

  // kNotFound for an unknown id.
  absl::StatusOr<OrderRecord> Get(absl::string_view id) const;
  std::vector<OrderRecord> List() const { return records_; }

  // Moves order `id` to state `to` at `time`. Going to kAssigned needs the
  // forklift's id (and only that transition takes one); going back to
  // kQueued releases the forklift. Errors: kNotFound (unknown id),
  // kFailedPrecondition (CheckTransition), kInvalidArgument (forklift missing
  // or empty for kAssigned, given for another state, or `time` earlier than
  // the order's last event).
  absl::Status Transition(absl::string_view id, OrderState to, Ticks time,
                          std::optional<std::string> forklift = std::nullopt);

 private:
  std::vector<OrderRecord> records_;
  absl::flat_hash_map<std::string, size_t> by_id_;
  absl::flat_hash_map<std::string, size_t> by_request_id_;
};

}  // namespace forklane::allocation

#endif  // FORKLANE_CORE_ALLOCATION_ORDER_H_
