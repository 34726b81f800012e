// -----------------------------------------------------------------------------
// File: plan.h
// -----------------------------------------------------------------------------
//
// A plan as exchanged between programs (the plan format of the design brief,
// docs/plan-format.md): for every forklift, the nodes it visits with the
// instants it arrives and departs, in seconds. This is plain data; the
// planner produces it and the conflict checker, which shares no code with the
// planner's reservation logic, verifies it.
//
// Semantics: a forklift holds waypoint k's node during the closed interval
// [arrive, depart] and the arc to waypoint k+1 during the open interval
// (depart, next arrive). It holds its last waypoint's node from its arrival on
// for good (it stays parked there), whatever `depart` says, unless it was
// removed from the floor (`removed_at`).
#ifndef FORKLANE_CORE_PLAN_PLAN_H_
#define FORKLANE_CORE_PLAN_PLAN_H_

#include <optional>
#include <string>
#include <vector>

namespace forklane::plan {

enum class Action { kNone, kLoad, kUnload };

struct Waypoint {
  std::string node;
  double x = 0.0;
  double y = 0.0;
  double arrive = 0.0;  // seconds
  double depart = 0.0;  // seconds, >= arrive
  // What the forklift does here besides turning and waiting.
  Action action = Action::kNone;
  // For kLoad/kUnload: the station served (its heading constraint applies).
  std::string station;
};

struct ForkliftPlan {
  std::string id;
  // Heading at the first waypoint before moving, degrees CCW from +x; absent:
  // the first turn is free (the forklift may start in any orientation).
  std::optional<double> initial_heading_deg;
  std::vector<Waypoint> waypoints;
  // Set when the planner could not plan this forklift: the reason. Such a
  // forklift has at most its start waypoint.
  std::optional<std::string> failure;
  // Set when the forklift left the floor at this time, seconds (an executed
  // trajectory of a forklift taken out of service and removed): its last
  // node is held from its arrival until then instead of for good.
  std::optional<double> removed_at = std::nullopt;
};

struct PlanMetrics {
  double sum_of_costs = 0.0;      // seconds: sum of (final arrival - first waypoint time)
  double makespan = 0.0;          // seconds: latest arrival at a final node
  int turns = 0;                  // heading changes over all forklifts
  double planning_seconds = 0.0;  // wall time spent planning
};

struct Plan {
  std::vector<ForkliftPlan> forklifts;
  PlanMetrics metrics;
};

}  // namespace forklane::plan

#endif  // FORKLANE_CORE_PLAN_PLAN_H_
