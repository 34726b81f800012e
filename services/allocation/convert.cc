#include "services/allocation/convert.h"

#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"

namespace forklane::services::allocation {

using ::forklane::allocation::Order;
using ::forklane::allocation::OrderRecord;
using ::forklane::allocation::OrderState;
using ::forklane::allocation::StopKind;

absl::StatusOr<Ticks> TimeFromProto(double seconds, absl::string_view field) {
  if (!(seconds >= 0.0) || !std::isfinite(seconds)) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": expected a time >= 0 s, got ", seconds));
  }
  return SecondsToTicks(seconds);
}

absl::StatusOr<OrderState> StateFromProto(allocation_v1::OrderState state) {
  switch (state) {
    case allocation_v1::ORDER_STATE_QUEUED: return OrderState::kQueued;
    case allocation_v1::ORDER_STATE_ASSIGNED: return OrderState::kAssigned;
    case allocation_v1::ORDER_STATE_IN_PROGRESS: return OrderState::kInProgress;
    case allocation_v1::ORDER_STATE_DONE: return OrderState::kDone;
    case allocation_v1::ORDER_STATE_FAILED: return OrderState::kFailed;
    case allocation_v1::ORDER_STATE_CANCELLED: return OrderState::kCancelled;
    default: break;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("state: expected an order state, got ", allocation_v1::OrderState_Name(state)));
}

allocation_v1::OrderState StateToProto(OrderState state) {
  switch (state) {
    case OrderState::kQueued: return allocation_v1::ORDER_STATE_QUEUED;
    case OrderState::kAssigned: return allocation_v1::ORDER_STATE_ASSIGNED;
    case OrderState::kInProgress: return allocation_v1::ORDER_STATE_IN_PROGRESS;
    case OrderState::kDone: return allocation_v1::ORDER_STATE_DONE;
    case OrderState::kFailed: return allocation_v1::ORDER_STATE_FAILED;
    case OrderState::kCancelled: return allocation_v1::ORDER_STATE_CANCELLED;
  }
  return allocation_v1::ORDER_STATE_UNSPECIFIED;
}

allocation_v1::StopKind StopKindToProto(StopKind kind) {
  switch (kind) {
    case StopKind::kLoad: return allocation_v1::STOP_KIND_LOAD;
    case StopKind::kUnload: return allocation_v1::STOP_KIND_UNLOAD;
    case StopKind::kDepot: return allocation_v1::STOP_KIND_DEPOT;
  }
  return allocation_v1::STOP_KIND_UNSPECIFIED;
}

absl::StatusOr<Order> OrderFromFields(std::string id, std::string request_id, std::string pickup,
                                      std::string dropoff, int pallets, std::optional<double> due_time_s,
                                      Ticks created, absl::string_view field_prefix) {
  Order order;
  order.id = std::move(id);
  order.request_id = std::move(request_id);
  order.pickup_station = std::move(pickup);
  order.dropoff_station = std::move(dropoff);
  order.pallets = pallets == 0 ? 1 : pallets;
  order.created = created;
  if (due_time_s) {
    absl::StatusOr<Ticks> due = TimeFromProto(*due_time_s, absl::StrCat(field_prefix, "due_time_s"));
    if (!due.ok()) return due.status();
    order.due_time = *due;
  }
  return order;
}

void OrderToProto(const OrderRecord& record, allocation_v1::Order* out) {
  const Order& o = record.order;
  out->set_id(o.id);
  out->set_request_id(o.request_id);
  out->set_pickup_station(o.pickup_station);
  out->set_dropoff_station(o.dropoff_station);
  out->set_pallets(o.pallets);
  if (o.due_time) out->set_due_time_s(TicksToSeconds(*o.due_time));
  out->set_state(StateToProto(record.state));
  if (record.forklift) out->set_forklift_id(*record.forklift);
  out->set_created_s(TicksToSeconds(o.created));
  for (const ::forklane::allocation::OrderEvent& e : record.history) {
    allocation_v1::OrderEvent* event = out->add_history();
    event->set_state(StateToProto(e.state));
    event->set_time_s(TicksToSeconds(e.time));
  }
}

}  // namespace forklane::services::allocation
