#include "services/routing/convert.h"

#include "absl/strings/str_cat.h"
#include "core/common/time.h"
#include "services/common/route_proto.h"

namespace forklane::services::routing {
namespace {

common_v1::NodeKind NodeKindToProto(map::NodeKind kind) {
  switch (kind) {
    case map::NodeKind::kAisle: return common_v1::NODE_KIND_AISLE;
    case map::NodeKind::kIntersection: return common_v1::NODE_KIND_INTERSECTION;
    case map::NodeKind::kShelf: return common_v1::NODE_KIND_SHELF;
    case map::NodeKind::kUnloading: return common_v1::NODE_KIND_UNLOADING;
    case map::NodeKind::kDepot: return common_v1::NODE_KIND_DEPOT;
    case map::NodeKind::kCharger: return common_v1::NODE_KIND_CHARGER;
  }
  return common_v1::NODE_KIND_UNSPECIFIED;
}

common_v1::StationKind StationKindToProto(map::StationKind kind) {
  switch (kind) {
    case map::StationKind::kLoading: return common_v1::STATION_KIND_LOADING;
    case map::StationKind::kUnloading: return common_v1::STATION_KIND_UNLOADING;
    case map::StationKind::kDepot: return common_v1::STATION_KIND_DEPOT;
    case map::StationKind::kCharger: return common_v1::STATION_KIND_CHARGER;
  }
  return common_v1::STATION_KIND_UNSPECIFIED;
}

}  // namespace

void MapToProto(const map::WarehouseMap& map, common_v1::WarehouseMap* out) {
  out->set_name(map.name());
  for (const map::Node& n : map.nodes()) {
    common_v1::Node* node = out->add_nodes();
    node->set_id(n.id);
    node->set_x(n.x);
    node->set_y(n.y);
    node->set_kind(NodeKindToProto(n.kind));
  }
  for (const map::Arc& a : map.arcs()) {
    common_v1::Arc* arc = out->add_arcs();
    arc->set_from(map.node(a.from).id);
    arc->set_to(map.node(a.to).id);
    arc->set_length(a.length);
    arc->set_two_way(a.two_way);
    arc->set_speed_limit(a.speed_limit.value_or(0.0));
  }
  for (const map::Station& s : map.stations()) {
    common_v1::Station* station = out->add_stations();
    station->set_id(s.id);
    station->set_node(map.node(s.node).id);
    station->set_kind(StationKindToProto(s.kind));
    station->set_has_heading(s.heading_deg.has_value());
    station->set_heading_deg(s.heading_deg.value_or(0.0));
  }
}

absl::StatusOr<map::NodeIndex> NodeFromProto(const map::WarehouseMap& map, const std::string& id,
                                             absl::string_view field) {
  if (id.empty()) return absl::InvalidArgumentError(absl::StrCat(field, ": a node id is required"));
  const std::optional<map::NodeIndex> node = map.FindNode(id);
  if (!node) {
    return absl::NotFoundError(
        absl::StrCat(field, ": node '", id, "' is not in map '", map.name(), "'"));
  }
  return *node;
}

absl::StatusOr<map::ArcIndex> ArcFromProto(const map::WarehouseMap& map, const common_v1::ArcRef& arc) {
  absl::StatusOr<map::NodeIndex> from = NodeFromProto(map, arc.from(), "arc.from");
  if (!from.ok()) return from.status();
  absl::StatusOr<map::NodeIndex> to = NodeFromProto(map, arc.to(), "arc.to");
  if (!to.ok()) return to.status();
  const std::optional<map::ArcIndex> found = map.FindArc(*from, *to);
  if (!found) {
    return absl::NotFoundError(
        absl::StrCat("no arc joins '", arc.from(), "' and '", arc.to(), "' in map '", map.name(), "'"));
  }
  return *found;
}

absl::StatusOr<std::vector<::forklane::routing::Stop>> StopsFromProto(
    const map::WarehouseMap& map, const map::MotionModel& motion,
    const google::protobuf::RepeatedPtrField<routing_v1::Stop>& stops) {
  if (stops.empty()) return absl::InvalidArgumentError("stops: a mission needs at least one stop");
  std::vector<::forklane::routing::Stop> out;
  for (int i = 0; i < stops.size(); ++i) {
    const routing_v1::Stop& s = stops[i];
    ::forklane::routing::Stop stop;
    switch (s.target_case()) {
      case routing_v1::Stop::kStation: {
        const map::Station* station = map.FindStation(s.station());
        if (station == nullptr) {
          return absl::NotFoundError(absl::StrCat("stops[", i, "]: station '", s.station(),
                                                  "' is not in map '", map.name(), "'"));
        }
        stop.node = station->node;
        stop.station = station->id;
        if (station->kind == map::StationKind::kLoading) {
          stop.action = plan::Action::kLoad;
          stop.service = DurationToTicksCeil(motion.load_seconds);
        } else if (station->kind == map::StationKind::kUnloading) {
          stop.action = plan::Action::kUnload;
          stop.service = DurationToTicksCeil(motion.unload_seconds);
        }
        if (stop.action != plan::Action::kNone) stop.heading_deg = station->heading_deg;
        break;
      }
      case routing_v1::Stop::kNode: {
        absl::StatusOr<map::NodeIndex> node = NodeFromProto(map, s.node(), absl::StrCat("stops[", i, "].node"));
        if (!node.ok()) return node.status();
        stop.node = *node;
        break;
      }
      default:
        return absl::InvalidArgumentError(absl::StrCat("stops[", i, "]: set a station or a node"));
    }
    out.push_back(std::move(stop));
  }
  return out;
}

absl::StatusOr<::forklane::routing::PlannerMode> ModeFromProto(routing_v1::PlannerMode mode) {
  switch (mode) {
    case routing_v1::PLANNER_MODE_SHORTEST: return ::forklane::routing::PlannerMode::kShortest;
    case routing_v1::PLANNER_MODE_TIME_WINDOWS: return ::forklane::routing::PlannerMode::kTimeWindows;
    case routing_v1::PLANNER_MODE_TIME_WINDOWS_MANEUVERS:
      return ::forklane::routing::PlannerMode::kTimeWindowsManeuvers;
    default: return absl::InvalidArgumentError("mode: PLANNER_MODE_UNSPECIFIED or unknown mode");
  }
}

routing_v1::PlanOutcome OutcomeToProto(::forklane::routing::PlanOutcome outcome) {
  switch (outcome) {
    case ::forklane::routing::PlanOutcome::kFeasible: return routing_v1::PLAN_OUTCOME_FEASIBLE;
    case ::forklane::routing::PlanOutcome::kUnreachable: return routing_v1::PLAN_OUTCOME_UNREACHABLE;
    case ::forklane::routing::PlanOutcome::kNoRouteInWindow:
      return routing_v1::PLAN_OUTCOME_NO_ROUTE_IN_WINDOW;
    case ::forklane::routing::PlanOutcome::kGaveUp: return routing_v1::PLAN_OUTCOME_GAVE_UP;
  }
  return routing_v1::PLAN_OUTCOME_UNSPECIFIED;
}

void RouteToProto(const map::WarehouseMap& map, const ::forklane::routing::Route& route,
                  const std::vector<::forklane::routing::Stop>& stops, const std::string& forklift_id,
                  common_v1::Route* out) {
  services::RouteToProto(map, route, forklift_id, [&](size_t k) {
    const int stop = route.steps[k].stop;
    if (stop < 0 || static_cast<size_t>(stop) >= stops.size()) return StepService();
    return StepService{stops[static_cast<size_t>(stop)].action, stops[static_cast<size_t>(stop)].station};
  }, out);
}

}  // namespace forklane::services::routing
