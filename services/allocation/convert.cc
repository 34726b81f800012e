#include "services/allocation/convert.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>
#include <utility>

#include "absl/strings/escaping.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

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

namespace {

// What a token carries besides its position: the filters it was issued for.
std::string FilterKey(const ListQuery& q) {
  return absl::StrCat(q.state ? static_cast<int>(*q.state) : -1, "|", q.forklift.value_or(""));
}

}  // namespace

absl::StatusOr<ListQuery> ListQueryFromProto(const allocation_v1::ListOrdersRequest& request) {
  ListQuery q;
  if (request.has_state()) {
    absl::StatusOr<OrderState> s = StateFromProto(request.state());
    if (!s.ok()) return s.status();
    q.state = *s;
  }
  if (!request.forklift_id().empty()) q.forklift = request.forklift_id();
  if (request.page_size() < 0) {
    return absl::InvalidArgumentError(absl::StrCat("page_size: must be >= 0, got ", request.page_size()));
  }
  q.page_size = static_cast<size_t>(request.page_size() == 0 ? kDefaultPageSize
                                                             : std::min(request.page_size(), kMaxPageSize));
  if (request.page_token().empty()) return q;
  // "v1:<position>|<state>|<forklift>", base64url.
  std::string text;
  const auto bad = absl::InvalidArgumentError(
      "page_token: not a token of this service (pass the next_page_token of the previous page)");
  if (!absl::WebSafeBase64Unescape(request.page_token(), &text)) return bad;
  const std::vector<std::string> parts = absl::StrSplit(text, absl::MaxSplits('|', 2));
  if (parts.size() != 3) return bad;
  std::vector<std::string> head = absl::StrSplit(parts[0], ':');
  uint64_t from = 0;
  if (head.size() != 2 || head[0] != "v1" || !absl::SimpleAtoi(head[1], &from)) return bad;
  if (absl::StrCat(parts[1], "|", parts[2]) != FilterKey(q)) {
    return absl::InvalidArgumentError(
        "page_token: was issued for other filters (state, forklift_id): keep them the same while paging");
  }
  q.from = static_cast<size_t>(from);
  return q;
}

std::string PageToken(const ListQuery& query, size_t next) {
  return absl::WebSafeBase64Escape(absl::StrCat("v1:", next, "|", FilterKey(query)));
}

}  // namespace forklane::services::allocation
