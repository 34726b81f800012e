// Routes on the wire (forklane.common.v1.Route) and the routing core's Route,
// for every service and the simulated forklift that send or receive them.
#ifndef FORKLANE_SERVICES_COMMON_ROUTE_PROTO_H_
#define FORKLANE_SERVICES_COMMON_ROUTE_PROTO_H_

#include <functional>
#include <string>

#include "absl/status/statusor.h"
#include "core/map/warehouse_map.h"
#include "core/plan/plan.h"
#include "core/routing/route.h"
#include "forklane/common/v1/warehouse.pb.h"

namespace forklane::services {

// kNotFound for a node that is not in the map, kInvalidArgument for a route
// without waypoints or with times going back.
absl::StatusOr<::forklane::routing::Route> RouteFromProto(const map::WarehouseMap& map,
                                              const ::forklane::common::v1::Route& route);

// `route` on the wire, for `forklift_id`: each step's node with its position
// from the map, its times in seconds and its stop; `action_of(k)` says what
// step k serves and at which station (the station is written for a load or
// an unload only).
struct StepService {
  plan::Action action = plan::Action::kNone;
  std::string station;
};
void RouteToProto(const map::WarehouseMap& map, const ::forklane::routing::Route& route, const std::string& forklift_id,
                  const std::function<StepService(size_t)>& action_of, ::forklane::common::v1::Route* out);

::forklane::common::v1::Action ActionToProto(plan::Action action);
plan::Action ActionFromProto(::forklane::common::v1::Action action);  // kNone for none or unspecified

}  // namespace forklane::services

#endif  // FORKLANE_SERVICES_COMMON_ROUTE_PROTO_H_
