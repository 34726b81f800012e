// -----------------------------------------------------------------------------
// File: executed_plan.h
// -----------------------------------------------------------------------------
//
// The run as it happened: the executed trajectories that the fleet monitor
// collected from the forklifts' node events (FleetMonitor.GetTrajectories,
// proto/forklane/fleet/v1) turned into a plan (core/plan/plan.h), so that the
// independent conflict checker (core/check) can verify the real run the same
// way it verifies a planned one, and the plan writers can save and draw it.
//
// Conversion rules:
//   * one ForkliftPlan per trajectory, in the response's order, with the
//     initial heading the scenario gave the forklift;
//   * one waypoint per visit, holding its node during [arrive_s, depart_s];
//     consecutive visits of one node (a route that starts where the
//     forklift stands) merge into one waypoint;
//   * the last visit of a forklift still in service has no depart: it is the
//     node where the forklift is parked (depart = arrive; the plan format
//     holds a last waypoint for good anyway);
//   * a forklift out of service ends with the visit during which it was taken
//     out (its depart is that instant), and it left the floor then
//     (ForkliftPlan::removed_at): its last node is held until then only;
//   * so is one in service whose last visit has a depart: the record stopped
//     while it drove its next arc (forklane-load takes every trajectory up to
//     one instant), and it holds its last node until it left it, not for good.
//     The arc it was on is not checked.
// Times are rounded to the plan format's 1 ms. Visits carry no actions, so a
// load or unload is an ordinary (long) stay.
#ifndef FORKLANE_TOOLS_WAREHOUSE_EXECUTED_PLAN_H_
#define FORKLANE_TOOLS_WAREHOUSE_EXECUTED_PLAN_H_

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

#include "core/check/conflict_checker.h"
#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/plan/plan.h"
#include "forklane/fleet/v1/fleet_monitor_service.pb.h"
#include "sim/vehicle/trace.h"

namespace forklane::warehouse {

struct ExecutedPlan {
  // Metrics: sum_of_costs, makespan and turns of the execution. A forklift out
  // of service at the end has removed_at: the instant it was taken out; one
  // recorded up to a departure has it too, that departure.
  plan::Plan plan;
};

// `initial_headings`: forklift id -> its start heading (absent or missing:
// free, as in the plan format). Nodes unknown to `map` keep x = y = 0 (the
// checker reports them).
ExecutedPlan PlanFromTrajectories(const fleet::v1::GetTrajectoriesResponse& response,
                                  const map::WarehouseMap& map,
                                  const std::map<std::string, std::optional<double>>& initial_headings);

// Maneuvers (paper Step 3): heading changes of more than 1 degree between
// consecutive arcs driven, the first arc also against the initial heading
// when one is given; the count the planner and the checker make, less the
// turns to station headings, which executed visits do not record.
int CountManeuvers(const map::WarehouseMap& map, const plan::Plan& plan);

// The motion model to check executed trajectories against. Ideal forklifts
// keep the plan exactly: the plan's own model and safety margin. Physical
// ones (sim/vehicle) may drive up to their physical limits (25 % above the
// plan's, docs/vehicle.md) and arrive a fraction of a second off the plan,
// so they are held to those limits and to half the plan's margin: the other
// half is the slack the margin exists for.
map::MotionModel ExecutedCheckMotion(const map::MotionModel& plan_motion, bool physical);

// The least distance between two forklift bodies (2.0 x 1.2 m) over the
// true-pose traces at `paths` (sim/vehicle/trace.h), sampled every 50 ms up
// to `until`; a trace that ends holds its last pose (a dead forklift stays
// where it stopped). Errors name the file that could not be read.
absl::StatusOr<sim::BodyDistance> MinGapOfTraces(const std::vector<std::string>& paths, Ticks until);

// core/check's CheckPlan of the executed plan (removed forklifts hold their
// last node until removed_at, see above).
check::CheckReport CheckExecutedPlan(const map::WarehouseMap& map,
                                     const map::MotionModel& motion,
                                     const ExecutedPlan& executed);

}  // namespace forklane::warehouse

#endif  // FORKLANE_TOOLS_WAREHOUSE_EXECUTED_PLAN_H_
