// Routes from the wire (forklane.common.v1.Route) into the routing core's
// Route, for every service and the simulator that receive them. kNotFound for a node that is not in the map,
// kInvalidArgument for a route without waypoints or with times going back.
#ifndef FORKLANE_SERVICES_COMMON_ROUTE_PROTO_H_
#define FORKLANE_SERVICES_COMMON_ROUTE_PROTO_H_

#include "absl/status/statusor.h"
#include "core/map/warehouse_map.h"
#include "core/routing/route.h"
#include "forklane/common/v1/warehouse.pb.h"

namespace forklane::services {

absl::StatusOr<routing::Route> RouteFromProto(const map::WarehouseMap& map,
                                              const ::forklane::common::v1::Route& route);

}  // namespace forklane::services

#endif  // FORKLANE_SERVICES_COMMON_ROUTE_PROTO_H_
