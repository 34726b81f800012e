// Routes between the wire (forklane.common.v1.Route) and the routing core's
// Route, for the fleet monitor. kNotFound for a node that is not in the map,
// kInvalidArgument for a route without waypoints or with times going back.
#ifndef FORKLANE_SERVICES_FLEET_MONITOR_CONVERT_H_
#define FORKLANE_SERVICES_FLEET_MONITOR_CONVERT_H_

#include "absl/status/statusor.h"
#include "core/map/warehouse_map.h"
#include "core/routing/route.h"
#include "forklane/common/v1/warehouse.pb.h"

namespace forklane::services::fleet_monitor {

absl::StatusOr<routing::Route> RouteFromProto(const map::WarehouseMap& map,
                                              const ::forklane::common::v1::Route& route);

}  // namespace forklane::services::fleet_monitor

#endif  // FORKLANE_SERVICES_FLEET_MONITOR_CONVERT_H_
