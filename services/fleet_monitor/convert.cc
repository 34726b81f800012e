#include "services/fleet_monitor/convert.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "core/common/time.h"
#include "services/common/route_proto.h"

namespace forklane::services::fleet_monitor {
namespace {

std::string NodeId(const map::WarehouseMap& map, map::NodeIndex node) {
  return map.Contains(node) ? map.node(node).id : std::string();
}

absl::StatusOr<fleet::DispatchedRoute> OptionalRoute(const map::WarehouseMap& map, const common_v1::Route& route) {
  if (route.waypoints().empty()) return fleet::DispatchedRoute();
  return RouteFromWire(map, route);
}

}  // namespace

absl::StatusOr<fleet::Hello> HelloFromProto(const map::WarehouseMap& map, const fleet_v1::Hello& hello) {
  fleet::Hello out;
  out.forklift = hello.forklift_id();
  const std::optional<map::NodeIndex> node = map.FindNode(hello.node());
  if (!node) {
    return absl::NotFoundError(
        absl::StrCat("hello.node: node '", hello.node(), "' is not in map '", map.name(), "'"));
  }
  out.node = *node;
  out.heading_deg = hello.pose().heading_deg();
  if (hello.has_battery()) out.battery = hello.battery();
  return out;
}

absl::StatusOr<fleet::ForkliftReport> ReportFromProto(const map::WarehouseMap& map,
                                                      const fleet_v1::Progress& progress) {
  fleet::ForkliftReport out;
  if (progress.time_s() > 0) out.time = SecondsToTicks(progress.time_s());
  if (progress.has_pose()) out.pose = fleet::Pose{progress.pose().x(), progress.pose().y(), progress.pose().heading_deg()};
  if (!progress.reached_node().empty()) {
    const std::optional<map::NodeIndex> node = map.FindNode(progress.reached_node());
    if (!node) return absl::NotFoundError(absl::StrCat("reached_node '", progress.reached_node(), "' is not in the map"));
    out.reached_node = *node;
  }
  switch (progress.problem()) {
    case fleet_v1::PROBLEM_EXCEEDED_TIME: out.problem = fleet::Problem::kExceededTime; break;
    case fleet_v1::PROBLEM_BLOCKED_ARC: {
      out.problem = fleet::Problem::kBlockedArc;
      const std::optional<map::NodeIndex> a = map.FindNode(progress.blocked_arc().from());
      const std::optional<map::NodeIndex> b = map.FindNode(progress.blocked_arc().to());
      if (!a || !b) return absl::NotFoundError("blocked_arc: unknown node");
      out.arc_from = *a;
      out.arc_to = *b;
      break;
    }
    case fleet_v1::PROBLEM_OBSTACLE: out.problem = fleet::Problem::kObstacle; break;
    case fleet_v1::PROBLEM_FAULT: out.problem = fleet::Problem::kFault; break;
    default: break;
  }
  out.route_done = progress.route_done();
  if (progress.has_battery()) out.battery = progress.battery();
  for (const fleet_v1::NodeEvent& e : progress.node_events()) {
    const std::optional<map::NodeIndex> node = map.FindNode(e.node());
    if (!node) return absl::NotFoundError(absl::StrCat("node_events: node '", e.node(), "' is not in the map"));
    out.node_events.push_back({*node, e.departed(), SecondsToTicks(e.time_s())});
  }
  if (progress.has_speed_factor()) out.speed_factor = progress.speed_factor();
  if (progress.has_stalled_until_s()) out.stalled_until_s = progress.stalled_until_s();
  if (progress.has_speed_mps()) out.speed_mps = progress.speed_mps();
  return out;
}

absl::StatusOr<fleet::DispatchedRoute> RouteFromWire(const map::WarehouseMap& map, const common_v1::Route& route) {
  absl::StatusOr<routing::Route> core = RouteFromProto(map, route);
  if (!core.ok()) return core.status();
  fleet::DispatchedRoute out;
  out.route = *std::move(core);
  for (int k = 0; k < route.waypoints_size(); ++k) {
    const common_v1::Waypoint& w = route.waypoints(k);
    const plan::Action action = ActionFromProto(w.action());
    if (action != plan::Action::kNone) out.served.push_back({static_cast<size_t>(k), action, w.station()});
  }
  return out;
}

void RouteToWire(const map::WarehouseMap& map, const fleet::DispatchedRoute& route, const std::string& forklift_id,
                 common_v1::Route* out) {
  RouteToProto(map, route.route, forklift_id, [&](size_t k) {
    const fleet::StepAction* served = route.ServedAt(k);
    if (served == nullptr) return StepService();
    return StepService{served->action, served->station};
  }, out);
}

fleet_v1::FaultKind FaultKindToProto(fleet::FaultKind kind) {
  switch (kind) {
    case fleet::FaultKind::kUnspecified: return fleet_v1::FAULT_KIND_UNSPECIFIED;
    case fleet::FaultKind::kBlockArc: return fleet_v1::FAULT_KIND_BLOCK_ARC;
    case fleet::FaultKind::kObstacle: return fleet_v1::FAULT_KIND_OBSTACLE;
    case fleet::FaultKind::kStallForklift: return fleet_v1::FAULT_KIND_STALL_FORKLIFT;
    case fleet::FaultKind::kKillForklift: return fleet_v1::FAULT_KIND_KILL_FORKLIFT;
    case fleet::FaultKind::kSlowForklift: return fleet_v1::FAULT_KIND_SLOW_FORKLIFT;
    case fleet::FaultKind::kDrainBattery: return fleet_v1::FAULT_KIND_DRAIN_BATTERY;
  }
  return fleet_v1::FAULT_KIND_UNSPECIFIED;
}

absl::StatusOr<fleet::Fault> FaultFromProto(const fleet_v1::Fault& fault) {
  fleet::Fault out;
  switch (fault.kind()) {
    case fleet_v1::FAULT_KIND_BLOCK_ARC: out.kind = fleet::FaultKind::kBlockArc; break;
    case fleet_v1::FAULT_KIND_OBSTACLE: out.kind = fleet::FaultKind::kObstacle; break;
    case fleet_v1::FAULT_KIND_STALL_FORKLIFT: out.kind = fleet::FaultKind::kStallForklift; break;
    case fleet_v1::FAULT_KIND_KILL_FORKLIFT: out.kind = fleet::FaultKind::kKillForklift; break;
    case fleet_v1::FAULT_KIND_SLOW_FORKLIFT: out.kind = fleet::FaultKind::kSlowForklift; break;
    case fleet_v1::FAULT_KIND_DRAIN_BATTERY: out.kind = fleet::FaultKind::kDrainBattery; break;
    default:
      return absl::InvalidArgumentError(absl::StrCat("fault: kind must be one of FAULT_KIND_BLOCK_ARC, ",
                                                     "FAULT_KIND_OBSTACLE, FAULT_KIND_STALL_FORKLIFT, ",
                                                     "FAULT_KIND_KILL_FORKLIFT, FAULT_KIND_SLOW_FORKLIFT, ",
                                                     "FAULT_KIND_DRAIN_BATTERY; got ", static_cast<int>(fault.kind())));
  }
  out.id = fault.id();
  out.arc_from = fault.arc().from();
  out.arc_to = fault.arc().to();
  if (fault.has_position()) out.position = fleet::FaultPosition{fault.position().x(), fault.position().y()};
  out.radius_m = fault.radius_m();
  out.forklift_id = fault.forklift_id();
  out.duration_s = fault.duration_s();
  out.speed_factor = fault.speed_factor();
  out.battery_level = fault.battery_level();
  out.drain_s = fault.drain_s();
  return out;
}

fleet_v1::Fault FaultToProto(const fleet::Fault& fault) {
  fleet_v1::Fault out;
  out.set_id(fault.id);
  out.set_kind(FaultKindToProto(fault.kind));
  if (!fault.arc_from.empty() || !fault.arc_to.empty()) {
    out.mutable_arc()->set_from(fault.arc_from);
    out.mutable_arc()->set_to(fault.arc_to);
  }
  if (fault.position) {
    out.mutable_position()->set_x(fault.position->x);
    out.mutable_position()->set_y(fault.position->y);
  }
  out.set_radius_m(fault.radius_m);
  out.set_forklift_id(fault.forklift_id);
  out.set_duration_s(fault.duration_s);
  out.set_speed_factor(fault.speed_factor);
  out.set_battery_level(fault.battery_level);
  out.set_drain_s(fault.drain_s);
  out.set_injected_s(TicksToSeconds(fault.injected));
  return out;
}

fleet_v1::ForkliftState StateToProto(fleet::ForkliftState state) {
  switch (state) {
    case fleet::ForkliftState::kIdle: return fleet_v1::FORKLIFT_STATE_IDLE;
    case fleet::ForkliftState::kMoving: return fleet_v1::FORKLIFT_STATE_MOVING;
    case fleet::ForkliftState::kRerouting: return fleet_v1::FORKLIFT_STATE_REROUTING;
    case fleet::ForkliftState::kOutOfService: return fleet_v1::FORKLIFT_STATE_OUT_OF_SERVICE;
  }
  return fleet_v1::FORKLIFT_STATE_UNSPECIFIED;
}

fleet_v1::ForkliftStatus ViewToProto(const map::WarehouseMap& map, const fleet::ForkliftView& view) {
  fleet_v1::ForkliftStatus status;
  status.set_forklift_id(view.id);
  status.set_state(StateToProto(view.state));
  if (view.position) {
    status.mutable_pose()->set_x(view.position->x);
    status.mutable_pose()->set_y(view.position->y);
  }
  status.set_last_report_s(TicksToSeconds(view.last_report));
  status.set_lateness_s(view.lateness_s);
  if (view.route) RouteToWire(map, *view.route, view.id, status.mutable_route());
  if (view.destination_node != map::kNoNode) status.set_destination_node(NodeId(map, view.destination_node));
  status.set_last_node(NodeId(map, view.last_node));
  status.set_home_node(NodeId(map, view.home_node));
  status.set_order_id(view.order_id);
  status.set_last_done_order_id(view.last_done_order_id);
  status.set_battery(view.battery);
  return status;
}

fleet_v1::FleetEvent EventToProto(const map::WarehouseMap& map, const fleet::FleetEvent& event) {
  fleet_v1::FleetEvent out;
  out.set_time_s(TicksToSeconds(event.time));
  out.set_forklift_id(event.forklift);
  if (event.status) *out.mutable_status() = ViewToProto(map, *event.status);
  if (!event.alert.empty()) out.set_alert(event.alert);
  out.set_note(event.note);
  return out;
}

fleet_v1::Trajectory TrajectoryToProto(const map::WarehouseMap& map, const fleet::Trajectory& trajectory) {
  fleet_v1::Trajectory out;
  out.set_forklift_id(trajectory.forklift);
  out.set_out_of_service(trajectory.out_of_service);
  for (const fleet::Visit& v : trajectory.visits) {
    fleet_v1::Visit* visit = out.add_visits();
    visit->set_node(NodeId(map, v.node));
    visit->set_arrive_s(TicksToSeconds(v.arrive));
    visit->set_has_depart(v.depart.has_value());
    if (v.depart) visit->set_depart_s(TicksToSeconds(*v.depart));
  }
  return out;
}

fleet_v1::BodySeen BodyToProto(const fleet::BodySeen& body) {
  fleet_v1::BodySeen out;
  out.set_forklift_id(body.forklift);
  out.mutable_pose()->set_x(body.pose.x);
  out.mutable_pose()->set_y(body.pose.y);
  out.mutable_pose()->set_heading_deg(body.pose.heading_deg);
  out.set_speed_mps(body.speed_mps);
  out.set_time_s(TicksToSeconds(body.time));
  return out;
}

common_v1::ArcRef ArcToProto(const map::WarehouseMap& map, map::ArcIndex arc) {
  common_v1::ArcRef ref;
  ref.set_from(map.node(map.arc(arc).from).id);
  ref.set_to(map.node(map.arc(arc).to).id);
  return ref;
}

routing_v1::ReplanRequest ReplanToProto(const map::WarehouseMap& map, const fleet::ReplanQuery& query) {
  routing_v1::ReplanRequest request;
  request.set_forklift_id(query.forklift);
  request.set_node(map.node(query.node).id);
  request.set_time_s(TicksToSeconds(query.time));
  request.set_has_heading(query.heading_deg.has_value());
  request.set_heading_deg(query.heading_deg.value_or(0.0));
  request.set_next_stop(query.next_stop);
  if (query.arriving_on) {
    request.mutable_arriving_on()->set_from(map.node(query.arriving_on->first).id);
    request.mutable_arriving_on()->set_to(map.node(query.arriving_on->second).id);
    request.set_remaining_m(query.remaining_m);
  }
  if (query.ready) request.set_ready_s(TicksToSeconds(*query.ready));
  if (query.faulty_arc) *request.mutable_faulty_arc() = ArcToProto(map, *query.faulty_arc);
  return request;
}

routing::PlanOutcome OutcomeFromProto(routing_v1::PlanOutcome outcome) {
  switch (outcome) {
    case routing_v1::PLAN_OUTCOME_FEASIBLE: return routing::PlanOutcome::kFeasible;
    case routing_v1::PLAN_OUTCOME_UNREACHABLE: return routing::PlanOutcome::kUnreachable;
    case routing_v1::PLAN_OUTCOME_NO_ROUTE_IN_WINDOW: return routing::PlanOutcome::kNoRouteInWindow;
    default: return routing::PlanOutcome::kGaveUp;
  }
}

absl::StatusOr<fleet::ReplanResult> ReplanFromProto(const map::WarehouseMap& map,
                                                    const routing_v1::ReplanResponse& response) {
  fleet::ReplanResult out;
  out.outcome = OutcomeFromProto(response.outcome());
  out.reason = response.reason();
  absl::StatusOr<fleet::DispatchedRoute> route = OptionalRoute(map, response.route());
  if (!route.ok()) return route.status();
  out.route = *std::move(route);
  out.legs_shifted = response.legs_shifted();
  out.legs_replanned = response.legs_replanned();
  out.delay_s = response.delay_s();
  out.crossing_forklifts.assign(response.crossing_forklifts().begin(), response.crossing_forklifts().end());
  out.start = SecondsToTicks(response.start_s());
  out.wait_s = response.wait_s();
  out.detour_s = response.detour_s();
  return out;
}

routing_v1::PlanMissionRequest MissionToProto(const map::WarehouseMap& map, const fleet::MissionQuery& query) {
  routing_v1::PlanMissionRequest request;
  request.set_forklift_id(query.forklift);
  request.set_mode(routing_v1::PLANNER_MODE_TIME_WINDOWS_MANEUVERS);
  request.set_start_time_s(TicksToSeconds(query.start));
  for (const fleet::MissionStop& s : query.stops) {
    routing_v1::Stop* stop = request.add_stops();
    if (!s.station.empty()) {
      stop->set_station(s.station);
    } else {
      stop->set_node(map.node(s.node).id);
    }
  }
  return request;
}

absl::StatusOr<fleet::MissionResult> MissionFromProto(const map::WarehouseMap& map,
                                                      const routing_v1::PlanMissionResponse& response) {
  fleet::MissionResult out;
  out.outcome = OutcomeFromProto(response.outcome());
  out.reason = response.reason();
  absl::StatusOr<fleet::DispatchedRoute> route = OptionalRoute(map, response.route());
  if (!route.ok()) return route.status();
  out.route = *std::move(route);
  return out;
}

}  // namespace forklane::services::fleet_monitor
