// -----------------------------------------------------------------------------
// File: route_follower.h
// -----------------------------------------------------------------------------
//
// The first, ideal forklift of the simulator: it follows its timed route
// exactly at the planned times (the router's time windows, Vivaldini et al.
// 2010 Fig. 11), standing at each node during [arrive, depart] and driving
// each arc at constant speed between depart and the next arrive. Turning
// happens at the node: the heading changes from the incoming to the outgoing
// direction during the stay. The on-board stack with kinematics, sensors and
// localization replaces it in a later version.
//
// A route that reaches it after its first departure (it was planned from a
// start that is over) is driven late, at the planned pace: every time of it
// shifted by how late it came, for no forklift leaves before it has its
// route, and none is at a node before it has driven there.
//
// Invariants: At(t) is continuous in position over the route, equals node k's
// position during [arrive_k + lag, depart_k + lag], and the route's last node
// after its last arrival (plus the lag).
#ifndef FORKLANE_SIM_ROUTE_FOLLOWER_H_
#define FORKLANE_SIM_ROUTE_FOLLOWER_H_

#include <optional>
#include <vector>

#include "core/common/time.h"
#include "core/map/warehouse_map.h"
#include "core/routing/route.h"

namespace forklane::sim {

struct Pose {
  double x = 0.0;            // metres
  double y = 0.0;            // metres
  double heading_deg = 0.0;  // counter-clockwise from +x
};

struct FollowState {
  Pose pose;
  // Index of the last route step whose node the forklift has reached (-1
  // before the first arrival).
  int reached_step = -1;
  bool done = false;  // at the last node, after its planned departure (service over)
};

// The forklift arrived at or departed from a node of its route.
struct NodeEvent {
  map::NodeIndex node = map::kNoNode;
  bool departed = false;  // false: arrived
  Ticks time = 0;

  friend bool operator==(const NodeEvent&, const NodeEvent&) = default;
};

class RouteFollower {
 public:
  // Stands at `node` with `heading_deg` until it gets a route. `map` must
  // outlive the follower.
  RouteFollower(const map::WarehouseMap& map, map::NodeIndex node, double heading_deg);

  // Follows `route` from now on (replacing any earlier one). An empty route
  // leaves it standing where it is. A route whose first departure is before
  // `now` is driven that much later (lag()).
  void SetRoute(routing::Route route, Ticks now);
  const routing::Route& route() const { return route_; }
  // How much later than planned it drives its route (0: on time).
  Ticks lag() const { return lag_; }
  // The rest of the route happens `ticks` later (a drive that stood still).
  void Delay(Ticks ticks) { lag_ += ticks; }

  // Where the forklift is at time `now` (it must not go backwards between
  // calls for reached_step to be meaningful).
  FollowState At(Ticks now) const;

  // The arrivals and departures of the route at or before `t` that no
  // earlier call returned, in the order they happened, at their exact times
  // (an ideal forklift keeps the planned ones, plus its lag). The last node
  // is never departed. A new route starts over with the arrival at its first
  // node (at `now` of SetRoute when it was there already).
  std::vector<NodeEvent> TakeEvents(Ticks t);

 private:
  const map::WarehouseMap& map_;
  Pose standing_;
  routing::Route route_;
  size_t next_event_ = 0;  // 2k: arrival at step k, 2k + 1: departure from it
  Ticks lag_ = 0;
  Ticks set_at_ = 0;  // `now` of SetRoute: no event of the route is earlier
};

}  // namespace forklane::sim

#endif  // FORKLANE_SIM_ROUTE_FOLLOWER_H_
