// -----------------------------------------------------------------------------
// File: conflict_checker.h
// -----------------------------------------------------------------------------
//
// An independent verifier of plans. It shares no code with the planner's
// reservation table or search: it re-derives every rule from the plan format
// (core/plan/plan.h), the map and the motion model, so that tests can use it
// as the oracle for the planner.
//
// It reports:
//   * kNodeOverlap: two forklifts hold one node at overlapping times (closed
//     intervals [arrive, depart]; the last waypoint held for good; each hold
//     extended by the safety margin after its end);
//   * kArcOverlap: two forklifts on one arc at overlapping times, whatever
//     their directions (open intervals (depart, next arrive), extended by the
//     margin);
//   * kUnknownNode / kNoSuchArc / kWrongWay: a waypoint naming no node of the
//     map, consecutive waypoints not joined by an arc, a one-way arc driven
//     backwards;
//   * kTooFast: an arc driven faster than min(max speed, speed limit) allows;
//   * kTooShortStay: a stay at a node shorter than its turning (from the
//     incoming to the outgoing heading, via the station's heading where the
//     forklift loads or unloads) plus the service time;
//   * kBadTimes: depart < arrive, or time going backwards.
// Times are compared to within 1 ms (the plan file's resolution).
#ifndef FORKLANE_CORE_CHECK_CONFLICT_CHECKER_H_
#define FORKLANE_CORE_CHECK_CONFLICT_CHECKER_H_

#include <string>
#include <vector>

#include "absl/strings/string_view.h"

#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/plan/plan.h"

namespace forklane::check {

enum class ProblemKind {
  kNodeOverlap,
  kArcOverlap,
  kUnknownNode,
  kNoSuchArc,
  kWrongWay,
  kTooFast,
  kTooShortStay,
  kBadTimes,
};

absl::string_view ProblemKindName(ProblemKind kind);

struct Problem {
  ProblemKind kind;
  std::string forklift;        // the forklift at fault (for overlaps: the first)
  std::string other_forklift;  // for overlaps: the second; else empty
  std::string resource;        // node id, or "a--b" for an arc
  double start = 0.0;          // seconds: when the problem begins
  double end = 0.0;            // seconds: when it ends
  double x = 0.0;              // where (the node, or the arc's midpoint)
  double y = 0.0;
  std::string message;         // one human-readable line
};

struct CheckReport {
  std::vector<Problem> problems;
  int turns = 0;  // heading changes counted over all forklifts (> 1 degree)
  int conflicts() const;  // node + arc overlaps
  bool ok() const { return problems.empty(); }
};

// Checks every forklift of `plan` that has no failure set.
CheckReport CheckPlan(const map::WarehouseMap& map, const map::MotionModel& motion,
                      const plan::Plan& plan);

}  // namespace forklane::check

#endif  // FORKLANE_CORE_CHECK_CONFLICT_CHECKER_H_
