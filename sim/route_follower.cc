#include "sim/route_follower.h"

#include <algorithm>

namespace forklane::sim {

RouteFollower::RouteFollower(const map::WarehouseMap& map, map::NodeIndex node, double heading_deg)
    : map_(map), standing_{map.node(node).x, map.node(node).y, heading_deg} {}

void RouteFollower::SetRoute(routing::Route route, Ticks now) {
  standing_ = At(now).pose;
  route_ = std::move(route);
  next_event_ = 0;
  set_at_ = now;
  lag_ = route_.steps.empty() ? 0 : std::max<Ticks>(0, now - route_.steps.front().depart);
}

FollowState RouteFollower::At(Ticks now) const {
  const Ticks t = now - lag_;  // the route's own time
  FollowState state;
  state.pose = standing_;
  const std::vector<routing::RouteStep>& steps = route_.steps;
  if (steps.empty() || t < steps.front().arrive) return state;
  // The last step whose arrival is at or before t.
  const auto it = std::upper_bound(steps.begin(), steps.end(), t,
                                   [](Ticks time, const routing::RouteStep& s) { return time < s.arrive; });
  const auto k = static_cast<size_t>(it - steps.begin()) - 1;
  state.reached_step = static_cast<int>(k);
  const map::Node& here = map_.node(steps[k].node);
  state.pose.x = here.x;
  state.pose.y = here.y;
  // Heading: the arc it came in on, the one it leaves on once it departs.
  if (k > 0) state.pose.heading_deg = map::HeadingDeg(map_.node(steps[k - 1].node), here);
  if (k + 1 == steps.size()) {
    state.done = t >= steps[k].depart;  // its service there is over
    return state;
  }
  const map::Node& next = map_.node(steps[k + 1].node);
  if (t >= steps[k].depart) {  // on the arc to the next node
    const Ticks span = steps[k + 1].arrive - steps[k].depart;
    const double f = span > 0 ? static_cast<double>(t - steps[k].depart) / static_cast<double>(span) : 1.0;
    state.pose.x = here.x + f * (next.x - here.x);
    state.pose.y = here.y + f * (next.y - here.y);
    state.pose.heading_deg = map::HeadingDeg(here, next);
  }
  return state;
}

std::vector<NodeEvent> RouteFollower::TakeEvents(Ticks t) {
  std::vector<NodeEvent> events;
  const std::vector<routing::RouteStep>& steps = route_.steps;
  while (next_event_ < 2 * steps.size()) {
    const routing::RouteStep& step = steps[next_event_ / 2];
    const bool departure = next_event_ % 2 == 1;
    if (departure && next_event_ / 2 + 1 == steps.size()) break;  // parked at the last node
    const Ticks when = std::max(set_at_, (departure ? step.depart : step.arrive) + lag_);
    if (when > t) break;
    events.push_back({step.node, departure, when});
    ++next_event_;
  }
  return events;
}

}  // namespace forklane::sim
