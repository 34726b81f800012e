// Conversions between the routing API's messages and the routing core's
// types. Requests naming unknown things fail here, with the most specific
// code: kNotFound for an unknown node, station or arc, kInvalidArgument for
// an unset or *_UNSPECIFIED field.
#ifndef FORKLANE_SERVICES_ROUTING_CONVERT_H_
#define FORKLANE_SERVICES_ROUTING_CONVERT_H_

#include <vector>

#include "absl/status/statusor.h"
#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/routing/fleet_planner.h"
#include "forklane/common/v1/warehouse.pb.h"
#include "forklane/routing/v1/routing_service.pb.h"

namespace forklane::services::routing {

namespace common_v1 = ::forklane::common::v1;
namespace routing_v1 = ::forklane::routing::v1;

void MapToProto(const map::WarehouseMap& map, common_v1::WarehouseMap* out);

absl::StatusOr<map::NodeIndex> NodeFromProto(const map::WarehouseMap& map, const std::string& id,
                                             absl::string_view field);
absl::StatusOr<map::ArcIndex> ArcFromProto(const map::WarehouseMap& map, const common_v1::ArcRef& arc);

// Stations are served with their kind's action (loading: load, unloading:
// unload) and heading; plain nodes and depot/charger stations are just reached.
absl::StatusOr<std::vector<::forklane::routing::Stop>> StopsFromProto(
    const map::WarehouseMap& map, const map::MotionModel& motion,
    const google::protobuf::RepeatedPtrField<routing_v1::Stop>& stops);

absl::StatusOr<::forklane::routing::PlannerMode> ModeFromProto(routing_v1::PlannerMode mode);
routing_v1::PlanOutcome OutcomeToProto(::forklane::routing::PlanOutcome outcome);

void RouteToProto(const map::WarehouseMap& map, const ::forklane::routing::Route& route,
                  const std::vector<::forklane::routing::Stop>& stops, const std::string& forklift_id,
                  common_v1::Route* out);

}  // namespace forklane::services::routing

#endif  // FORKLANE_SERVICES_ROUTING_CONVERT_H_
