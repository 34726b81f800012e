// -----------------------------------------------------------------------------
// File: local_planner.h
// -----------------------------------------------------------------------------
//
// The forklift's local navigation between two consecutive waypoints of its
// route (Vivaldini et al. 2010, section IV and Fig. 11): "each forklift
// receives a safety time for the minimum path between two nodes, then the
// navigation system can fix both the speed and trajectory to execute the
// path ... In case of disturbances that divert the robot from its planned
// trajectory, the local planner tries to run the route within the stipulated
// time, e.g., increasing the speed. If the time is exceeded, the robot sends
// an error log to the routing system describing the problem found" (Table II:
// "inform position and list of the problems found").
//
// PlanLocal is a pure function of its request and the grid, meant to be
// called again every control cycle from the forklift's current estimate (so
// a disturbance is corrected by the next call). It
//   1. plans the path to the next waypoint with A* inside the corridor of the
//      arc being driven (astar.h): first on the map alone (the nominal path);
//      when an injected obstacle lies on that path, again with the obstacles
//      (the detour);
//   2. chooses the cruise speed that reaches the waypoint exactly at its
//      planned arrival, never earlier (the node's reservation window opens
//      then): it slows down or crawls when early, and after a disturbance
//      speeds up, at most to the maximum speed, to catch up;
//   3. classifies the situation (the rules, in this order):
//        kBlockedArc   - no path to the waypoint inside the corridor with the
//                        obstacles (the forklift stops; speed 0);
//        kObstacle     - an obstacle forces a detour AND the detour makes the
//                        forklift late (its earliest arrival along the detour
//                        is after the latest allowed time) although the
//                        nominal path would not: the obstacle is why it must
//                        be replanned;
//        kExceededTime - even at maximum speed it cannot reach the waypoint by
//                        the latest allowed time (with or without a detour);
//        kNone         - it will be in time; a detour that stays in time is
//                        driven without a report (`detoured` says so).
//      With kObstacle and kExceededTime the forklift keeps driving at maximum
//      speed while the routing system replans.
//
// Speed profile: from the current speed the forklift changes speed at the
// maximum acceleration to the commanded cruise speed, then holds it to the
// waypoint (it passes a waypoint at speed; a stop at a node is the node's
// [arrive, depart] stay, which the router already budgets). Times are
// integer ticks (core/common/time.h); an arrival is rounded up to the tick.
#ifndef FORKLANE_SIM_NAVIGATION_LOCAL_PLANNER_H_
#define FORKLANE_SIM_NAVIGATION_LOCAL_PLANNER_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/time.h"
#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/routing/route.h"
#include "sim/localization/kinematics.h"
#include "sim/navigation/occupancy_grid.h"

namespace forklane::sim {

// A forklift's acceleration limit (and deceleration), m/s^2: the default of
// its kinematics (ForkliftLimits, sim/localization/kinematics.h). The paper
// gives none; 0.5 m/s^2 takes an unloaded forklift from rest to the paper's
// 1 m/s in 2 s over 1 m.
inline constexpr double kDefaultMaxAccelMps2 = ForkliftLimits{}.max_accel_mps2;
// A* effort bound per plan: far above the ~1 500 cells of a 4 m corridor.
inline constexpr int64_t kDefaultMaxExpansions = 100'000;

// The point of the route to reach next, with its time window (Fig. 11).
struct Waypoint {
  Point position;
  Ticks arrive = 0;  // planned arrival: not before
  Ticks latest = 0;  // arrive + the safety time: not after
};

// The waypoint of route step `step`: its node's position, its planned
// arrival, and that arrival plus `safety_time` as the latest allowed.
Waypoint WaypointOf(const map::WarehouseMap& map, const routing::RouteStep& step,
                    Ticks safety_time);

// The forklift's top speed on `arc`: the motion model's, lowered to the arc's
// speed limit if it has one.
double MaxSpeedOn(const map::MotionModel& motion, const map::Arc& arc);

struct LocalPlanRequest {
  Ticks now = 0;
  Point position;          // the forklift's estimated position
  double speed_mps = 0.0;  // its current speed along the path, >= 0
  Point arc_start;         // the waypoint it left: the corridor's other end
  Waypoint next;
  double max_speed_mps = 1.0;                    // MaxSpeedOn(motion, arc), > 0
  double max_accel_mps2 = kDefaultMaxAccelMps2;  // > 0
  int64_t max_expansions = kDefaultMaxExpansions;
};

enum class NavProblem { kNone, kExceededTime, kObstacle, kBlockedArc };

struct LocalPlan {
  NavProblem problem = NavProblem::kNone;
  Point position;           // where the forklift was (Table II: reported with the problem)
  std::vector<Point> path;  // from the position to the waypoint; empty with kBlockedArc
  double path_length_m = 0.0;
  bool detoured = false;   // an obstacle lies on the nominal path: `path` goes around it
  double detour_m = 0.0;   // extra length of the detour over the nominal path
  double speed_mps = 0.0;  // commanded cruise speed
  Ticks predicted_arrival = kForever;  // at the commanded speed
  Ticks earliest_arrival = kForever;   // at the maximum speed
};

// Seconds to drive `distance_m` starting at `v0_mps`, changing speed at
// `accel_mps2` to `cruise_mps` and holding it (infinite when a cruise speed
// of 0 stops the forklift short of the distance).
double TravelSeconds(double distance_m, double v0_mps, double cruise_mps, double accel_mps2);

// Plans the next stretch (see the file comment). kInvalidArgument for a
// request with a non-finite position, a negative speed, a non-positive speed
// or acceleration limit, or a waypoint whose latest time precedes its
// arrival.
absl::StatusOr<LocalPlan> PlanLocal(const OccupancyGrid& grid, const LocalPlanRequest& request);

}  // namespace forklane::sim

#endif  // FORKLANE_SIM_NAVIGATION_LOCAL_PLANNER_H_
