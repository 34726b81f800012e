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

absl::StatusOr<std::string> OrderBook::CheckSubmit(const Order& order) const {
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
  return order.id;
}

absl::StatusOr<std::string> OrderBook::Submit(const Order& order) {
  FL_ASSIGN_OR_RETURN(std::string id, CheckSubmit(order));
  if (id != order.id) return id;  // an idempotent retry
  OrderRecord record;
  record.order = order;
  record.history.push_back({OrderState::kQueued, order.created});
  const size_t pos = records_.size();
  by_id_.emplace(order.id, pos);
  by_request_id_.emplace(order.request_id, pos);
  records_.push_back(std::move(record));
  Index(pos, true);
  return id;
}

void OrderBook::Index(size_t pos, bool add) {
  const OrderRecord& r = records_[pos];
  const size_t s = static_cast<size_t>(r.state);
  const bool held = r.state == OrderState::kAssigned || r.state == OrderState::kInProgress;
  auto erase = [pos](absl::flat_hash_map<std::string, absl::btree_set<size_t>>& index, const std::string& key) {
    auto it = index.find(key);
    if (it == index.end()) return;
    it->second.erase(pos);
    if (it->second.empty()) index.erase(it);
  };
  if (add) {
    ++counts_[s];
    by_state_[s].insert(pos);
    if (r.forklift) by_forklift_[*r.forklift].insert(pos);
    if (r.forklift && held) held_[*r.forklift].insert(pos);
    return;
  }
  --counts_[s];
  by_state_[s].erase(pos);
  if (r.forklift) erase(by_forklift_, *r.forklift);
  if (r.forklift && held) erase(held_, *r.forklift);
}

const absl::btree_set<size_t>* OrderBook::HeldBy(absl::string_view forklift) const {
  auto it = held_.find(forklift);
  return it == held_.end() ? nullptr : &it->second;
}

const OrderRecord* OrderBook::Find(absl::string_view id) const {
  auto it = by_id_.find(id);
  return it == by_id_.end() ? nullptr : &records_[it->second];
}

absl::StatusOr<OrderRecord> OrderBook::Get(absl::string_view id) const {
  const OrderRecord* r = Find(id);
  if (r == nullptr) return absl::NotFoundError(absl::StrCat("order '", id, "' not found"));
  return *r;
}

const absl::btree_set<size_t>* OrderBook::OfForklift(absl::string_view forklift) const {
  auto it = by_forklift_.find(forklift);
  return it == by_forklift_.end() ? nullptr : &it->second;
}

OrderBook::Page OrderBook::Scan(size_t from, size_t limit, std::optional<OrderState> state,
                                const std::optional<std::string>& forklift) const {
  Page page;
  if (limit == 0) limit = 1;
  // Visits the candidate positions >= from in order; true to go on.
  auto take = [&](size_t pos) {
    if (state && records_[pos].state != *state) return true;
    if (page.records.size() == limit) {
      page.next = pos;
      return false;
    }
    page.records.push_back(&records_[pos]);
    return true;
  };
  if (forklift) {
    const absl::btree_set<size_t>* of = OfForklift(*forklift);
    if (of == nullptr) return page;
    for (auto it = of->lower_bound(from); it != of->end() && take(*it); ++it) {
    }
  } else if (state) {
    const absl::btree_set<size_t>& in = InState(*state);
    for (auto it = in.lower_bound(from); it != in.end() && take(*it); ++it) {
    }
  } else {
    for (size_t pos = from; pos < records_.size() && take(pos); ++pos) {
    }
  }
  return page;
}

absl::Status OrderBook::CheckMove(absl::string_view id, OrderState to, Ticks time,
                                  const std::optional<std::string>& forklift) const {
  const OrderRecord* found = Find(id);
  if (found == nullptr) return absl::NotFoundError(absl::StrCat("order '", id, "' not found"));
  const OrderRecord& record = *found;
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
  return absl::OkStatus();
}

absl::Status OrderBook::Transition(absl::string_view id, OrderState to, Ticks time,
                                   std::optional<std::string> forklift) {
  FL_RETURN_IF_ERROR(CheckMove(id, to, time, forklift));
  const size_t pos = by_id_.find(id)->second;
  Index(pos, false);
  OrderRecord& record = records_[pos];
  record.state = to;
  if (to == OrderState::kAssigned) record.forklift = std::move(forklift);
  if (to == OrderState::kQueued) record.forklift.reset();
  record.history.push_back({to, time});
  Index(pos, true);
  return absl::OkStatus();
}

}  // namespace forklane::allocation
