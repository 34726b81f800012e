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

}  // namespace forklane::services::allocation

#endif  // FORKLANE_SERVICES_ALLOCATION_CONVERT_H_
