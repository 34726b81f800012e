#include "services/common/route_proto.h"

#include "absl/strings/str_cat.h"
#include "core/common/time.h"

namespace forklane::services {

absl::StatusOr<routing::Route> RouteFromProto(const map::WarehouseMap& map,
                                              const ::forklane::common::v1::Route& route) {
  if (route.waypoints().empty()) return absl::InvalidArgumentError("route: no waypoints");
  routing::Route out;
  for (int i = 0; i < route.waypoints_size(); ++i) {
    const ::forklane::common::v1::Waypoint& w = route.waypoints(i);
    const std::optional<map::NodeIndex> node = map.FindNode(w.node());
    if (!node) {
      return absl::NotFoundError(absl::StrCat("route.waypoints[", i, "]: node '", w.node(),
                                              "' is not in map '", map.name(), "'"));
    }
    routing::RouteStep step{*node, SecondsToTicks(w.arrive_s()), SecondsToTicks(w.depart_s()), w.stop()};
    if (step.depart < step.arrive || (!out.steps.empty() && step.arrive < out.steps.back().depart)) {
      return absl::InvalidArgumentError(absl::StrCat("route.waypoints[", i, "]: times go backwards"));
    }
    out.steps.push_back(step);
  }
  for (int end : route.leg_ends()) {
    if (end < 0 || end >= route.waypoints_size()) {
      return absl::InvalidArgumentError(absl::StrCat("route.leg_ends: ", end, " is not a waypoint index"));
    }
    out.leg_ends.push_back(static_cast<size_t>(end));
  }
  if (out.leg_ends.empty()) out.leg_ends.push_back(out.steps.size() - 1);
  out.first_stop = route.first_stop();
  out.turns = route.turns();
  return out;
}

::forklane::common::v1::Action ActionToProto(plan::Action action) {
  switch (action) {
    case plan::Action::kNone: return ::forklane::common::v1::ACTION_NONE;
    case plan::Action::kLoad: return ::forklane::common::v1::ACTION_LOAD;
    case plan::Action::kUnload: return ::forklane::common::v1::ACTION_UNLOAD;
  }
  return ::forklane::common::v1::ACTION_UNSPECIFIED;
}

plan::Action ActionFromProto(::forklane::common::v1::Action action) {
  switch (action) {
    case ::forklane::common::v1::ACTION_LOAD: return plan::Action::kLoad;
    case ::forklane::common::v1::ACTION_UNLOAD: return plan::Action::kUnload;
    default: return plan::Action::kNone;
  }
}

void RouteToProto(const map::WarehouseMap& map, const routing::Route& route, const std::string& forklift_id,
                  const std::function<StepService(size_t)>& action_of, ::forklane::common::v1::Route* out) {
  out->set_forklift_id(forklift_id);
  for (size_t k = 0; k < route.steps.size(); ++k) {
    const routing::RouteStep& step = route.steps[k];
    ::forklane::common::v1::Waypoint* w = out->add_waypoints();
    const map::Node& node = map.node(step.node);
    w->set_node(node.id);
    w->set_x(node.x);
    w->set_y(node.y);
    w->set_arrive_s(TicksToSeconds(step.arrive));
    w->set_depart_s(TicksToSeconds(step.depart));
    w->set_stop(step.stop);
    const StepService served = action_of(k);
    w->set_action(ActionToProto(served.action));
    if (served.action != plan::Action::kNone) w->set_station(served.station);
  }
  for (size_t end : route.leg_ends) out->add_leg_ends(static_cast<int32_t>(end));
  out->set_first_stop(route.first_stop);
  out->set_turns(route.turns);
}

}  // namespace forklane::services
