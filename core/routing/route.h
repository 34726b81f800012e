// -----------------------------------------------------------------------------
// File: route.h
// -----------------------------------------------------------------------------
//
// A timed route of one forklift: the nodes it visits, when it arrives at and
// departs from each, and where it serves a stop (load, unload) on the way.
// A route is a chain of sub-routes ("legs", Vivaldini et al. Fig. 3): leg i
// ends at stop i. Times are ticks (milliseconds).
//
// Invariants of a planned Route:
//   * steps[k].arrive <= steps[k].depart < steps[k+1].arrive, and consecutive
//     steps are joined by an arc that may be driven in that direction;
//   * the last step is where the forklift parks; it holds that node for good;
//   * leg_ends[i] is the index of the step at which stop first_stop + i of
//     the mission is served, in increasing order, and leg_ends.back() ==
//     steps.size() - 1. (A route replanned mid-mission starts where the
//     forklift is: the stops before first_stop are behind it.) RouteStep::stop
//     is the stop's index in the whole mission.
#ifndef FORKLANE_CORE_ROUTING_ROUTE_H_
#define FORKLANE_CORE_ROUTING_ROUTE_H_

#include <optional>
#include <string>
#include <vector>

#include "core/common/time.h"
#include "core/map/warehouse_map.h"
#include "core/plan/plan.h"

namespace forklane::routing {

// A place a mission must reach, with what happens there.
struct Stop {
  map::NodeIndex node = map::kNoNode;
  plan::Action action = plan::Action::kNone;
  std::string station;                // station id, for kLoad/kUnload
  Ticks service = 0;                  // time spent serving, after any turn
  std::optional<double> heading_deg;  // orientation required while serving
};

struct RouteStep {
  map::NodeIndex node = map::kNoNode;
  Ticks arrive = 0;
  Ticks depart = 0;
  int stop = -1;  // index of the stop served here, or -1
};

struct Route {
  std::vector<RouteStep> steps;
  std::vector<size_t> leg_ends;
  int first_stop = 0;
  int turns = 0;  // heading changes (> 1 degree), station turns included

  bool empty() const { return steps.empty(); }
  Ticks end_time() const { return steps.empty() ? 0 : steps.back().arrive; }
};

}  // namespace forklane::routing

#endif  // FORKLANE_CORE_ROUTING_ROUTE_H_
