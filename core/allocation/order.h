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

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "absl/container/btree_set.h"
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
// either succeeds completely or changes nothing. Costs: Submit, Find, Get,
// CheckMove and Transition are O(log n) in the number of orders (and the
// record's own size); the counts by state are kept as the book changes
// (O(1) to read); Scan pages through the orders (optionally of one state or
// one forklift) in O(page + log n), never through every order.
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
  // What Submit would return, changing nothing.
  absl::StatusOr<std::string> CheckSubmit(const Order& order) const;

  // kNotFound for an unknown id.
  absl::StatusOr<OrderRecord> Get(absl::string_view id) const;
  // The record of `id`, or null; valid until the book changes.
  const OrderRecord* Find(absl::string_view id) const;
  // A copy of every record (tests, small books); prefer records() or Scan.
  std::vector<OrderRecord> List() const { return records_; }
  const std::vector<OrderRecord>& records() const { return records_; }
  size_t size() const { return records_.size(); }
  // How many orders are in `state` now.
  int Count(OrderState state) const { return counts_[static_cast<size_t>(state)]; }
  // The positions (in records()) of the orders in `state`, ascending.
  const absl::btree_set<size_t>& InState(OrderState state) const {
    return by_state_[static_cast<size_t>(state)];
  }
  // The positions of the orders that name `forklift` (assigned, in progress,
  // or final with it), ascending; null when there are none.
  const absl::btree_set<size_t>* OfForklift(absl::string_view forklift) const;
  // The positions of the orders `forklift` holds now (assigned or in
  // progress), ascending; null when it holds none.
  const absl::btree_set<size_t>* HeldBy(absl::string_view forklift) const;

  // One page of records, in submission order, from position `from` on:
  // at most `limit` of them (limit >= 1), only those in `state` and/or of
  // `forklift` when given; `next` is the position to continue from, absent
  // when nothing further matches.
  struct Page {
    std::vector<const OrderRecord*> records;
    std::optional<size_t> next;
  };
  Page Scan(size_t from, size_t limit, std::optional<OrderState> state,
            const std::optional<std::string>& forklift) const;

  // Moves order `id` to state `to` at `time`. Going to kAssigned needs the
  // forklift's id (and only that transition takes one); going back to
  // kQueued releases the forklift. Errors: kNotFound (unknown id),
  // kFailedPrecondition (CheckTransition), kInvalidArgument (forklift missing
  // or empty for kAssigned, given for another state, or `time` earlier than
  // the order's last event).
  absl::Status Transition(absl::string_view id, OrderState to, Ticks time,
                          std::optional<std::string> forklift = std::nullopt);
  // The error Transition would return for these arguments (OK: it would
  // succeed), changing nothing.
  absl::Status CheckMove(absl::string_view id, OrderState to, Ticks time,
                         const std::optional<std::string>& forklift) const;

 private:
  static constexpr size_t kStates = 6;
  void Index(size_t pos, bool add);

  std::vector<OrderRecord> records_;
  absl::flat_hash_map<std::string, size_t> by_id_;
  absl::flat_hash_map<std::string, size_t> by_request_id_;
  std::array<int, kStates> counts_{};
  std::array<absl::btree_set<size_t>, kStates> by_state_;
  absl::flat_hash_map<std::string, absl::btree_set<size_t>> by_forklift_;
  absl::flat_hash_map<std::string, absl::btree_set<size_t>> held_;  // assigned or in progress
};

}  // namespace forklane::allocation

#endif  // FORKLANE_CORE_ALLOCATION_ORDER_H_
