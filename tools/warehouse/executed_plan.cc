// Executed trajectories -> plan, maneuvers, and the conflict check of the
// real run (see executed_plan.h).
#include "tools/warehouse/executed_plan.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "core/common/time.h"
#include "sim/vehicle/vehicle.h"

namespace forklane::warehouse {
namespace {

// Headings closer than this are no turn (the planner's and the checker's rule).
constexpr double kTurnThresholdDeg = 1.0;

// Seconds rounded to the plan format's resolution (1 ms).
double ToMillis(double seconds) { return TicksToSeconds(SecondsToTicks(seconds)); }

}  // namespace

ExecutedPlan PlanFromTrajectories(const fleet::v1::GetTrajectoriesResponse& response,
                                  const map::WarehouseMap& map,
                                  const std::map<std::string, std::optional<double>>& initial_headings) {
  ExecutedPlan executed;
  plan::PlanMetrics& metrics = executed.plan.metrics;
  for (const fleet::v1::Trajectory& trajectory : response.trajectories()) {
    plan::ForkliftPlan forklift;
    forklift.id = trajectory.forklift_id();
    if (auto it = initial_headings.find(forklift.id); it != initial_headings.end()) {
      forklift.initial_heading_deg = it->second;
    }
    for (const fleet::v1::Visit& visit : trajectory.visits()) {
      const double arrive = ToMillis(visit.arrive_s());
      const double depart = visit.has_depart() ? ToMillis(visit.depart_s()) : arrive;
      if (!forklift.waypoints.empty() && forklift.waypoints.back().node == visit.node()) {
        plan::Waypoint& same = forklift.waypoints.back();
        same.depart = std::max(same.depart, depart);
        continue;
      }
      plan::Waypoint waypoint;
      waypoint.node = visit.node();
      if (const std::optional<map::NodeIndex> node = map.FindNode(visit.node())) {
        waypoint.x = map.node(*node).x;
        waypoint.y = map.node(*node).y;
      }
      waypoint.arrive = arrive;
      waypoint.depart = depart;
      forklift.waypoints.push_back(std::move(waypoint));
    }
    // Out of service: gone from the floor at its last departure. In service
    // with a last departure: the record stopped while it drove (a load run
    // ends at one instant), and it does not park where it came from.
    const bool ends_driving = trajectory.visits_size() > 0 &&
                              trajectory.visits(trajectory.visits_size() - 1).has_depart();
    if ((trajectory.out_of_service() || ends_driving) && !forklift.waypoints.empty()) {
      forklift.removed_at = forklift.waypoints.back().depart;
    }
    if (!forklift.waypoints.empty()) {
      const double end = forklift.waypoints.back().arrive;
      metrics.sum_of_costs += end - forklift.waypoints.front().arrive;
      metrics.makespan = std::max(metrics.makespan, end);
    }
    executed.plan.forklifts.push_back(std::move(forklift));
  }
  metrics.turns = CountManeuvers(map, executed.plan);
  return executed;
}

int CountManeuvers(const map::WarehouseMap& map, const plan::Plan& plan) {
  int turns = 0;
  for (const plan::ForkliftPlan& forklift : plan.forklifts) {
    if (forklift.failure) continue;
    std::optional<double> heading = forklift.initial_heading_deg;
    for (size_t k = 0; k + 1 < forklift.waypoints.size(); ++k) {
      const std::optional<map::NodeIndex> from = map.FindNode(forklift.waypoints[k].node);
      const std::optional<map::NodeIndex> to = map.FindNode(forklift.waypoints[k + 1].node);
      if (!from || !to || *from == *to) continue;
      const double leg = map::HeadingDeg(map.node(*from), map.node(*to));
      if (heading && map::HeadingDeltaDeg(*heading, leg) > kTurnThresholdDeg) ++turns;
      heading = leg;
    }
  }
  return turns;
}

map::MotionModel ExecutedCheckMotion(const map::MotionModel& plan_motion, bool physical) {
  map::MotionModel motion = plan_motion;
  if (!physical) return motion;
  motion.max_speed_mps = std::max(plan_motion.max_speed_mps, sim::kVehicleMaxSpeedMps);
  motion.turn_rate_dps = std::max(plan_motion.turn_rate_dps, sim::kVehicleMaxTurnRateDps);
  motion.safety_margin_seconds = plan_motion.safety_margin_seconds / 2;
  return motion;
}

absl::StatusOr<sim::BodyDistance> MinGapOfTraces(const std::vector<std::string>& paths, Ticks until) {
  std::vector<std::vector<sim::TraceSample>> traces;
  for (const std::string& path : paths) {
    absl::StatusOr<std::vector<sim::TraceSample>> trace = sim::ReadTraceCsv(path);
    if (!trace.ok()) return trace.status();
    traces.push_back(*std::move(trace));
  }
  return sim::MinBodyDistance(traces, sim::Footprint{}, 50, until);
}

check::CheckReport CheckExecutedPlan(const map::WarehouseMap& map,
                                     const map::MotionModel& motion,
                                     const ExecutedPlan& executed) {
  return check::CheckPlan(map, motion, executed.plan);
}

}  // namespace forklane::warehouse
