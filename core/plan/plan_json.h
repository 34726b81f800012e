// -----------------------------------------------------------------------------
// File: plan_json.h
// -----------------------------------------------------------------------------
//
// JSON form of a Plan (docs/plan-format.md), as in the design brief:
//   {"forklifts": [{"id": "F1", "waypoints": [
//      {"node": "n12", "x": 3.0, "y": 4.0, "arrive": 0.0, "depart": 18.0}, ...]}],
//    "metrics": {"sum_of_costs": 0, "makespan": 0, "turns": 0, "planning_seconds": 0}}
// with optional fields "initial_heading_deg" and "failure" on a forklift and
// "action" ("load" / "unload") and "station" on a waypoint.
#ifndef FORKLANE_CORE_PLAN_PLAN_JSON_H_
#define FORKLANE_CORE_PLAN_PLAN_JSON_H_

#include <string>
#include "absl/strings/string_view.h"

#include "absl/status/statusor.h"
#include "core/plan/plan.h"

namespace forklane::plan {

std::string PlanToJson(const Plan& plan);

// kInvalidArgument naming `source_name` and the item: malformed JSON (line
// and column), missing or ill-typed fields, depart < arrive, waypoints whose
// times go backwards.
absl::StatusOr<Plan> ParsePlanJson(absl::string_view json_text, absl::string_view source_name);
absl::StatusOr<Plan> LoadPlanJson(const std::string& path);

}  // namespace forklane::plan

#endif  // FORKLANE_CORE_PLAN_PLAN_JSON_H_
