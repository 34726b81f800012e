#include "sim/navigation/local_planner.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "core/common/status_macros.h"
#include "sim/navigation/astar.h"

namespace forklane::sim {
namespace {

absl::Status InvalidField(absl::string_view field, absl::string_view requirement, double value) {
  return absl::InvalidArgumentError(
      absl::StrCat("local plan request: ", field, " must be ", requirement, ", got ", value));
}

absl::Status ValidatePoint(absl::string_view field, Point p) {
  if (std::isfinite(p.x) && std::isfinite(p.y)) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat("local plan request: ", field, " must be finite, got (", p.x, ", ", p.y, ")"));
}

absl::Status Validate(const LocalPlanRequest& r) {
  FL_RETURN_IF_ERROR(ValidatePoint("position", r.position));
  FL_RETURN_IF_ERROR(ValidatePoint("arc_start", r.arc_start));
  FL_RETURN_IF_ERROR(ValidatePoint("next.position", r.next.position));
  if (!std::isfinite(r.speed_mps) || r.speed_mps < 0.0) {
    return InvalidField("speed_mps", "a finite number >= 0 m/s", r.speed_mps);
  }
  if (!std::isfinite(r.max_speed_mps) || !(r.max_speed_mps > 0.0)) {
    return InvalidField("max_speed_mps", "a finite number > 0 m/s", r.max_speed_mps);
  }
  if (!std::isfinite(r.max_accel_mps2) || !(r.max_accel_mps2 > 0.0)) {
    return InvalidField("max_accel_mps2", "a finite number > 0 m/s^2", r.max_accel_mps2);
  }
  if (r.next.latest < r.next.arrive) {
    return absl::InvalidArgumentError(absl::StrCat("local plan request: next.latest (",
                                                   r.next.latest, " ms) precedes next.arrive (",
                                                   r.next.arrive, " ms)"));
  }
  return absl::OkStatus();
}

// The cruise speed in [0, max] that covers `distance_m` in `seconds` (never
// sooner): max when even max is not sooner; 0 (brake) when even braking at
// once arrives sooner. TravelSeconds does not grow with the cruise speed, so
// bisection finds it.
double CruiseSpeed(double distance_m, double v0, double max_speed, double accel, double seconds) {
  if (TravelSeconds(distance_m, v0, max_speed, accel) >= seconds) return max_speed;
  double lo = 0.0;        // not sooner than `seconds` (or the braking limit)
  double hi = max_speed;  // sooner
  for (int i = 0; i < 60; ++i) {
    const double mid = (lo + hi) / 2.0;
    (TravelSeconds(distance_m, v0, mid, accel) >= seconds ? lo : hi) = mid;
  }
  return lo;
}

Ticks ArrivalAfter(Ticks now, double seconds) {
  const Ticks duration = DurationToTicksCeil(seconds);
  return duration >= kForever - now ? kForever : now + duration;
}

}  // namespace

Waypoint WaypointOf(const map::WarehouseMap& map, const routing::RouteStep& step,
                    Ticks safety_time) {
  const map::Node& node = map.node(step.node);
  return {{node.x, node.y}, step.arrive, step.arrive + safety_time};
}

double MaxSpeedOn(const map::MotionModel& motion, const map::Arc& arc) {
  return arc.speed_limit ? std::min(motion.max_speed_mps, *arc.speed_limit) : motion.max_speed_mps;
}

double TravelSeconds(double distance_m, double v0_mps, double cruise_mps, double accel_mps2) {
  if (distance_m <= 0.0) return 0.0;
  const double ramp_m = std::abs(cruise_mps * cruise_mps - v0_mps * v0_mps) / (2.0 * accel_mps2);
  if (ramp_m >= distance_m) {  // still changing speed when it gets there
    const double v0_sq = v0_mps * v0_mps;
    if (cruise_mps >= v0_mps)
      return (std::sqrt(v0_sq + 2.0 * accel_mps2 * distance_m) - v0_mps) / accel_mps2;
    return (v0_mps - std::sqrt(std::max(0.0, v0_sq - 2.0 * accel_mps2 * distance_m))) / accel_mps2;
  }
  if (cruise_mps <= 0.0) return std::numeric_limits<double>::infinity();
  return std::abs(cruise_mps - v0_mps) / accel_mps2 + (distance_m - ramp_m) / cruise_mps;
}

absl::StatusOr<LocalPlan> PlanLocal(const OccupancyGrid& grid, const LocalPlanRequest& request) {
  FL_RETURN_IF_ERROR(Validate(request));
  LocalPlan plan;
  plan.position = request.position;

  SearchOptions options;
  options.corridor = grid.CorridorBetween(request.arc_start, request.next.position);
  options.include_obstacles = false;
  options.max_expansions = request.max_expansions;
  const PathResult nominal = FindPath(grid, request.position, request.next.position, options);
  options.include_obstacles = true;
  PathResult path = nominal;
  if (nominal.found() && !PathClear(grid, nominal.points, options)) {
    path = FindPath(grid, request.position, request.next.position, options);
    plan.detoured = path.found();
    if (path.found()) plan.detour_m = std::max(0.0, path.length_m - nominal.length_m);
  }
  if (!path.found()) {
    plan.problem = NavProblem::kBlockedArc;
    return plan;  // stop: speed 0, no path
  }
  plan.path = path.points;
  plan.path_length_m = path.length_m;

  const double v0 = request.speed_mps;
  const double vmax = request.max_speed_mps;
  const double accel = request.max_accel_mps2;
  plan.earliest_arrival = ArrivalAfter(request.now, TravelSeconds(path.length_m, v0, vmax, accel));
  if (plan.earliest_arrival > request.next.latest) {
    const bool obstacle_made_it_late =
        plan.detoured && ArrivalAfter(request.now, TravelSeconds(nominal.length_m, v0, vmax,
                                                                 accel)) <= request.next.latest;
    plan.problem = obstacle_made_it_late ? NavProblem::kObstacle : NavProblem::kExceededTime;
    plan.speed_mps = vmax;
    plan.predicted_arrival = plan.earliest_arrival;
    return plan;
  }
  const double seconds_left = TicksToSeconds(request.next.arrive - request.now);
  plan.speed_mps = CruiseSpeed(path.length_m, v0, vmax, accel, seconds_left);
  plan.predicted_arrival =
      ArrivalAfter(request.now, TravelSeconds(path.length_m, v0, plan.speed_mps, accel));
  return plan;
}

}  // namespace forklane::sim
