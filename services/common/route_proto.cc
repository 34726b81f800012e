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

}  // namespace forklane::services
