// Conversions between the fleet monitor's wire messages (forklane.fleet.v1,
// and the routing API it calls) and the fleet core's domain values
// (core/fleet/supervisor.h, ports.h, faults.h). Messages naming unknown
// things fail here, with the most specific code: kNotFound for a node that
// is not in the map, kInvalidArgument for a missing or unknown field. The
// decisions are the core's; nothing here decides.
#ifndef FORKLANE_SERVICES_FLEET_MONITOR_CONVERT_H_
#define FORKLANE_SERVICES_FLEET_MONITOR_CONVERT_H_

#include <string>

#include "absl/status/statusor.h"
#include "core/fleet/faults.h"
#include "core/fleet/ports.h"
#include "core/fleet/progress_monitor.h"
#include "core/fleet/supervisor.h"
#include "core/map/warehouse_map.h"
#include "forklane/common/v1/warehouse.pb.h"
#include "forklane/fleet/v1/fleet_monitor_service.pb.h"
#include "forklane/routing/v1/routing_service.pb.h"

namespace forklane::services::fleet_monitor {

namespace fleet_v1 = ::forklane::fleet::v1;
namespace common_v1 = ::forklane::common::v1;
namespace routing_v1 = ::forklane::routing::v1;

// A stream's first message. kNotFound for a node not in the map.
absl::StatusOr<fleet::Hello> HelloFromProto(const map::WarehouseMap& map, const fleet_v1::Hello& hello);

// A progress report: times in seconds become ticks (a time_s <= 0 is "now"),
// node ids become indices. kNotFound for a reached node, a blocked arc's end
// or a node event's node that is not in the map.
absl::StatusOr<fleet::ForkliftReport> ReportFromProto(const map::WarehouseMap& map, const fleet_v1::Progress& progress);

// A timed route from the wire (RouteFromProto, plus what each waypoint
// serves), and back: the waypoints' positions come from the map.
absl::StatusOr<fleet::DispatchedRoute> RouteFromWire(const map::WarehouseMap& map, const common_v1::Route& route);
void RouteToWire(const map::WarehouseMap& map, const fleet::DispatchedRoute& route, const std::string& forklift_id,
                 common_v1::Route* out);

// kInvalidArgument for an unspecified or unknown kind (naming the kinds).
absl::StatusOr<fleet::Fault> FaultFromProto(const fleet_v1::Fault& fault);
fleet_v1::Fault FaultToProto(const fleet::Fault& fault);
fleet_v1::FaultKind FaultKindToProto(fleet::FaultKind kind);

fleet_v1::ForkliftState StateToProto(fleet::ForkliftState state);
// The route goes along when the view has it (Supervisor::Fleet's with_routes).
fleet_v1::ForkliftStatus ViewToProto(const map::WarehouseMap& map, const fleet::ForkliftView& view);
fleet_v1::FleetEvent EventToProto(const map::WarehouseMap& map, const fleet::FleetEvent& event);
fleet_v1::Trajectory TrajectoryToProto(const map::WarehouseMap& map, const fleet::Trajectory& trajectory);
fleet_v1::BodySeen BodyToProto(const fleet::BodySeen& body);

// The routing calls of the routing port (grpc_ports.h).
routing_v1::ReplanRequest ReplanToProto(const map::WarehouseMap& map, const fleet::ReplanQuery& query);
absl::StatusOr<fleet::ReplanResult> ReplanFromProto(const map::WarehouseMap& map,
                                                    const routing_v1::ReplanResponse& response);
routing_v1::PlanMissionRequest MissionToProto(const map::WarehouseMap& map, const fleet::MissionQuery& query);
absl::StatusOr<fleet::MissionResult> MissionFromProto(const map::WarehouseMap& map,
                                                      const routing_v1::PlanMissionResponse& response);
// UNSPECIFIED (or unknown) is not feasible: kGaveUp.
routing::PlanOutcome OutcomeFromProto(routing_v1::PlanOutcome outcome);
common_v1::ArcRef ArcToProto(const map::WarehouseMap& map, map::ArcIndex arc);

}  // namespace forklane::services::fleet_monitor

#endif  // FORKLANE_SERVICES_FLEET_MONITOR_CONVERT_H_
