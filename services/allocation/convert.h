// Conversions between the task-allocation API's messages
// (proto/forklane/allocation/v1/allocation_service.proto) and the allocation
// core's types. Malformed fields fail here with kInvalidArgument naming the
// field; the order rules (ids, stations and their kinds, pallets, due time,
// reachability) are the core's (order.h, ValidateOrder; fleet_sizing.h,
// CheckServable).
#ifndef FORKLANE_SERVICES_ALLOCATION_CONVERT_H_
#define FORKLANE_SERVICES_ALLOCATION_CONVERT_H_

#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/allocation/allocator.h"
#include "core/allocation/order.h"
#include "core/common/time.h"
#include "forklane/allocation/v1/allocation_service.pb.h"

namespace forklane::services::allocation {

namespace allocation_v1 = ::forklane::allocation::v1;

// Seconds of the warehouse clock; negative or non-finite is
// kInvalidArgument naming `field`.
absl::StatusOr<Ticks> TimeFromProto(double seconds, absl::string_view field);

// kInvalidArgument for ORDER_STATE_UNSPECIFIED (or an unknown value).
absl::StatusOr<::forklane::allocation::OrderState> StateFromProto(allocation_v1::OrderState state);
allocation_v1::OrderState StateToProto(::forklane::allocation::OrderState state);

allocation_v1::StopKind StopKindToProto(::forklane::allocation::StopKind kind);

// An order from a request's fields: pallets 0 means 1; a given due time must
// be a valid time (`field_prefix` + "due_time_s" names it). The stations are
// not checked here.
absl::StatusOr<::forklane::allocation::Order> OrderFromFields(std::string id, std::string request_id,
                                                               std::string pickup, std::string dropoff,
                                                               int pallets, std::optional<double> due_time_s,
                                                               Ticks created, absl::string_view field_prefix);

void OrderToProto(const ::forklane::allocation::OrderRecord& record, allocation_v1::Order* out);

// ListOrders paging (AIP-158).
inline constexpr int kDefaultPageSize = 500;
inline constexpr int kMaxPageSize = 1000;

// One ListOrders request, checked: its filters, its page size (0 gives
// kDefaultPageSize, more than kMaxPageSize gives kMaxPageSize) and where the
// page starts (a position in the book; 0 without a token).
struct ListQuery {
  std::optional<::forklane::allocation::OrderState> state;
  std::optional<std::string> forklift;
  size_t page_size = kDefaultPageSize;
  size_t from = 0;
};
// kInvalidArgument for an explicit ORDER_STATE_UNSPECIFIED, a negative
// page_size, or a page_token that does not decode or was issued for other
// filters. (A position past the book's end is the caller's to refuse.)
absl::StatusOr<ListQuery> ListQueryFromProto(const allocation_v1::ListOrdersRequest& request);
// The opaque next_page_token that continues `query` at position `next`.
std::string PageToken(const ListQuery& query, size_t next);

}  // namespace forklane::services::allocation

#endif  // FORKLANE_SERVICES_ALLOCATION_CONVERT_H_
