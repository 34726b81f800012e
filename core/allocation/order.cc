#include "core/allocation/order.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"

namespace forklane::allocation {
namespace {

// True when the two orders ask for the same transport (ids and creation
// times aside).
bool SameContent(const Order& a, const Order& b) {
  return a.pickup_station == b.pickup_station && a.dropoff_station == b.dropoff_station &&
         a.pallets == b.pallets && a.due_time == b.due_time;
}

// Checks that `station_id` is a station of kind `kind`; `role` is "pickup" or
// "dropoff" (messages as in order.h, CheckStations).
absl::Status CheckStation(const Order& order, const map::WarehouseMap& map,
                          absl::string_view role, absl::string_view station_id,
                          map::StationKind kind) {
  const map::Station* station = map.FindStation(station_id);
  if (station == nullptr) {
    return absl::NotFoundError(absl::StrCat("order '", order.id, "': station '", station_id,
                                            "' is not a station of map '", map.name(), "' (",
                                            role, " station '", station_id, "')"));
  }
  if (station->kind != kind) {
    return absl::InvalidArgumentError(
        absl::StrCat("order '", order.id, "': ", role, " station '", station_id, "' is of kind ",
                     map::StationKindName(station->kind), ", not ",
                     map::StationKindName(kind)));
  }
  return absl::OkStatus();
}

}  // namespace

absl::string_view OrderStateName(OrderState state) {
  switch (state) {
    case OrderState::kQueued: return "ORDER_STATE_QUEUED";
    case OrderState::kAssigned: return "ORDER_STATE_ASSIGNED";
    case OrderState::kInProgress: return "ORDER_STATE_IN_PROGRESS";
    case OrderState::kDone: return "ORDER_STATE_DONE";
    case OrderState::kFailed: return "ORDER_STATE_FAILED";
    case OrderState::kCancelled: return "ORDER_STATE_CANCELLED";
  }
  return "ORDER_STATE_UNKNOWN";
}

absl::Status CheckTransition(OrderState from, OrderState to) {
  using S = OrderState;
  bool allowed = false;
  switch (from) {
    case S::kQueued:
      allowed = to == S::kAssigned || to == S::kCancelled;
      break;
    case S::kAssigned:
      allowed = to == S::kInProgress || to == S::kQueued || to == S::kCancelled;
      break;
    case S::kInProgress:
      allowed = to == S::kDone || to == S::kFailed || to == S::kQueued;
      break;
    case S::kDone:
    case S::kFailed:
    case S::kCancelled:
      allowed = false;
      break;
  }
  if (allowed) return absl::OkStatus();
  return absl::FailedPreconditionError(absl::StrCat("an order cannot go from ",
                                                    OrderStateName(from), " to ",
                                                    OrderStateName(to)));
}

absl::Status CheckOrderIds(const Order& order) {
  if (order.id.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("order with request_id '", order.request_id, "': empty id"));
  }
  if (order.request_id.empty()) {
    return absl::InvalidArgumentError(absl::StrCat("order '", order.id, "': empty request_id"));
  }
  return absl::OkStatus();
}

absl::Status CheckPallets(const Order& order) {
  if (order.pallets < 1 || order.pallets > kMaxPalletsPerOrder) {
    return absl::InvalidArgumentError(absl::StrCat("order '", order.id, "': pallets ",
                                                   order.pallets, " outside [1, ",
                                                   kMaxPalletsPerOrder, "]"));
  }
  return absl::OkStatus();
}

absl::Status CheckDueTime(const Order& order) {
  if (order.due_time.has_value() && *order.due_time < 0) {
    return absl::InvalidArgumentError(absl::StrCat("order '", order.id, "': due_time ",
                                                   *order.due_time, " ms is negative"));
  }
  return absl::OkStatus();
}

absl::Status CheckStations(const Order& order, const map::WarehouseMap& map) {
  if (order.pickup_station.empty()) {
    return absl::InvalidArgumentError(absl::StrCat("order '", order.id, "': empty pickup_station"));
  }
  if (order.dropoff_station.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("order '", order.id, "': empty dropoff_station"));
  }
  // Checked before the kinds: the same station cannot be both of the right
  // kinds, so the kind checks below would hide the real mistake.
  if (order.pickup_station == order.dropoff_station) {
    return absl::InvalidArgumentError(
        absl::StrCat("order '", order.id, "': pickup and dropoff are both station '",
                     order.pickup_station, "'"));
  }
  FL_RETURN_IF_ERROR(
      CheckStation(order, map, "pickup", order.pickup_station, map::StationKind::kLoading));
  return CheckStation(order, map, "dropoff", order.dropoff_station,
                      map::StationKind::kUnloading);
}

absl::Status ValidateOrder(const Order& order, const map::WarehouseMap& map) {
  FL_RETURN_IF_ERROR(CheckOrderIds(order));
  FL_RETURN_IF_ERROR(CheckStations(order, map));
  FL_RETURN_IF_ERROR(CheckPallets(order));
  return CheckDueTime(order);
}

absl::StatusOr<std::string> OrderBook::Submit(const Order& order) {
  FL_RETURN_IF_ERROR(CheckOrderIds(order));
  if (auto it = by_request_id_.find(order.request_id); it != by_request_id_.end()) {
    const Order& existing = records_[it->second].order;
    if (SameContent(existing, order)) return existing.id;
    return absl::AlreadyExistsError(absl::StrCat("order '", order.id, "': request_id '",
                                                 order.request_id,
                                                 "' was already used by order '", existing.id,
                                                 "' with different content"));
  }
  if (by_id_.contains(order.id)) {
    return absl::AlreadyExistsError(absl::StrCat("order '", order.id, "' already exists"));
  }
  OrderRecord record;
  record.order = order;
  record.history.push_back({OrderState::kQueued, order.created});
  by_id_.emplace(order.id, records_.size());
  by_request_id_.emplace(order.request_id, records_.size());
  records_.push_back(std::move(record));
  return order.id;
}

absl::StatusOr<OrderRecord> OrderBook::Get(absl::string_view id) const {
  auto it = by_id_.find(id);
  if (it == by_id_.end()) {
    return absl::NotFoundError(absl::StrCat("order '", id, "' not found"));
  }
  return records_[it->second];
}

absl::Status OrderBook::Transition(absl::string_view id, OrderState to, Ticks time,
                                   std::optional<std::string> forklift) {
  auto it = by_id_.find(id);
  if (it == by_id_.end()) {
    return absl::NotFoundError(absl::StrCat("order '", id, "' not found"));
  }
  OrderRecord& record = records_[it->second];
  if (absl::Status s = CheckTransition(record.state, to); !s.ok()) {
    return absl::FailedPreconditionError(absl::StrCat("order '", id, "': ", s.message()));
  }
  if (to == OrderState::kAssigned && (!forklift.has_value() || forklift->empty())) {
    return absl::InvalidArgumentError(
        absl::StrCat("order '", id, "': assigning needs a forklift id"));
  }
  if (to != OrderState::kAssigned && forklift.has_value()) {
    return absl::InvalidArgumentError(absl::StrCat("order '", id, "': forklift '", *forklift,
                                                   "' given for a move to ",
                                                   OrderStateName(to),
                                                   "; only assigning takes one"));
  }
  if (time < record.history.back().time) {
    return absl::InvalidArgumentError(absl::StrCat(
        "order '", id, "': time ", time, " ms is before its last event at ",
        record.history.back().time, " ms"));
  }
  record.state = to;
  if (to == OrderState::kAssigned) record.forklift = std::move(forklift);
  if (to == OrderState::kQueued) record.forklift.reset();
  record.history.push_back({to, time});
  return absl::OkStatus();
}

}  // namespace forklane::allocation
