// -----------------------------------------------------------------------------
// File: progress_monitor.h
// -----------------------------------------------------------------------------
//
// The fleet monitor's core: it follows each forklift's progress reports
// against the timed route the routing system planned for it and decides the
// task status of Vivaldini et al. 2010, Steps 4-5 (Table II, Fig. 11):
//
//   0 - task finished (kDone), or all well (kOk);
//   1 - rerouting of the task: unexpected collision, blocked arc or exceeded
//       time (kReroute, with what FleetPlanner::Replan needs);
//   2 - call the operator and assign the forklift's tasks to others
//       (kOperator: an unrecoverable fault, or a forklift gone silent).
//
// "If the local navigation subsystems verify that the route has exceeded the
// limit runtime determined by the routing, it communicates it to the routing
// system" (section III): here the monitor checks the limit itself as well,
// from the planned arrival times (RouteStep::arrive) and a tolerance.
//
// Rules, in the order Report applies them (docs/fleet-monitor.md):
//   * a report with kFault -> kOperator; the forklift is out of service;
//   * progress: step 0 of an assigned route counts as reached (a route
//     starts where the forklift stands). A report naming a reached node
//     advances to the first later step at that node (skipping ahead is
//     accepted); a node that is behind or not on the rest of the route is
//     ignored. A report without a node, standing within the position
//     tolerance of the next step's node, reaches that step;
//   * mission_done, or the last step reached and the report at or after its
//     planned departure (its service, e.g. the unload, is over) -> kDone;
//     the forklift is idle;
//   * kBlockedArc / kObstacle / kExceededTime -> kReroute; lateness: a report
//     later than steps[k].arrive + tolerance, k the next unreached step,
//     -> kReroute ("late by N s at node X");
//   * a kReroute is given once per incident: until AssignRoute gives the
//     forklift its new route, further reasons to reroute yield kOk;
//   * CheckSilence: a forklift whose link has said nothing (registration,
//     reports, Heard) for longer than the silence timeout -> kOperator, once;
//     it is out of service.
//
// An out-of-service forklift stays in the Snapshot for the fleet listing;
// Register brings it back, Remove forgets it. Not thread-safe: the service
// serializes calls. Times are warehouse ticks (ms, core/common/time.h).
#ifndef FORKLANE_CORE_FLEET_PROGRESS_MONITOR_H_
#define FORKLANE_CORE_FLEET_PROGRESS_MONITOR_H_

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/common/time.h"
#include "core/map/warehouse_map.h"
#include "core/routing/route.h"

namespace forklane::fleet {

struct MonitorConfig {
  // How late a forklift may reach a step of its route before it is rerouted.
  Ticks lateness_tolerance = 5 * kTicksPerSecond;
  // How long a forklift may stay silent before the operator is called.
  Ticks silence_timeout = 10 * kTicksPerSecond;
  // A forklift this close (metres) to a node stands at it.
  double position_tolerance_m = 0.5;
  // How long the supervisor keeps a visit of a forklift's executed
  // trajectory after it ended (warehouse time): older ones are dropped as new
  // ones come, so that what it holds does not grow with the warehouse's
  // time. 0 keeps every visit (a run checked whole at its end).
  Ticks trajectory_retention = 0;
  // A route the supervisor has planned again (a reroute, a way home) leaves
  // no sooner than this after it asked routing (more once routing is seen to
  // take longer): the route must reach the forklift first, or it drives the
  // route late by the delivery and holds each node past its reservation.
  Ticks min_routing_lead = 0;
  // The forklifts through a newly blocked arc are rerouted on this many
  // threads at once, each taking the next one due at the arc soonest: routing
  // plans one at a time, but the round trips (a few ms each on a busy
  // machine, more than the search) overlap. 1: one after the other.
  int fan_out_parallel = 1;
};

// What the forklift's local navigation found (Table II, "Problems in route
// execution").
enum class Problem {
  kNone,
  kBlockedArc,    // the arc arc_from -> arc_to cannot be driven
  kObstacle,      // an unexpected obstacle on the arc being driven
  kExceededTime,  // the forklift itself saw that it exceeded its time
  kFault,         // unrecoverable: the forklift cannot go on
};

struct ProgressReport {
  Ticks time = 0;  // warehouse time of the observation
  double x = 0.0;  // estimated position, metres
  double y = 0.0;
  std::optional<map::NodeIndex> reached_node;  // a node just reached, if any
  Problem problem = Problem::kNone;
  map::NodeIndex arc_from = map::kNoNode;  // for kBlockedArc
  map::NodeIndex arc_to = map::kNoNode;
  bool mission_done = false;
};

enum class TaskStatus { kOk, kDone, kReroute, kOperator };

// The paper's status number: 0 for kOk and kDone, 1 for kReroute, 2 for
// kOperator.
int PaperStatusCode(TaskStatus status);
// "ok", "done", "reroute", "operator".
absl::string_view TaskStatusName(TaskStatus status);

struct Decision {
  TaskStatus status = TaskStatus::kOk;
  std::string reason;
  // For kReroute, the arguments of FleetPlanner::Replan: the node to replan
  // from (the last node reached), the mission's next stop not yet reached,
  // the heading of the last arc driven (absent if none yet) and the arc to
  // block (kBlockedArc: the one reported; kObstacle: the one being driven).
  map::NodeIndex replan_from = map::kNoNode;
  int next_stop = -1;
  std::optional<double> heading_deg;
  std::optional<map::ArcIndex> faulty_arc;
};

// One forklift's verdict from CheckSilence.
struct ForkliftDecision {
  std::string forklift;
  Decision decision;
};

enum class ForkliftState { kIdle, kMoving, kRerouting, kOutOfService };
// "idle", "moving", "rerouting", "out_of_service" (the Prometheus label).
absl::string_view ForkliftStateName(ForkliftState state);

struct Position {
  double x = 0.0;
  double y = 0.0;
};

struct ForkliftSnapshot {
  std::string id;
  ForkliftState state = ForkliftState::kIdle;
  std::optional<Position> position;  // absent until the first report
  Ticks last_seen = 0;               // last report, or registration
  int next_step = -1;                // next unreached route step, -1 without a route
  // Last report time minus the planned arrival at the next step, in seconds,
  // when positive; 0 otherwise.
  double lateness_s = 0.0;
};

class ProgressMonitor {
 public:
  // `map` must outlive the monitor.
  explicit ProgressMonitor(const map::WarehouseMap& map, MonitorConfig config = {});

  const MonitorConfig& config() const { return config_; }

  // A forklift joins (idle, no route) at `now`. An out-of-service one is put
  // back in service. Errors: kAlreadyExists for an id in service,
  // kInvalidArgument for an empty id.
  absl::Status Register(absl::string_view forklift, Ticks now);

  // Replaces the forklift's route (a new mission, or the result of a
  // reroute, which closes the incident). Step 0 counts as reached.
  // Errors: kNotFound, kFailedPrecondition when out of service,
  // kInvalidArgument for an empty route or a step off the map.
  absl::Status AssignRoute(absl::string_view forklift, routing::Route route);

  // Applies one progress report (rules above). Errors: kNotFound for an
  // unknown or removed forklift, kFailedPrecondition when out of service,
  // kInvalidArgument for a report older than the previous one (or the
  // registration), a non-finite position, a node off the map or a blocked arc that the map
  // does not have.
  absl::StatusOr<Decision> Report(absl::string_view forklift, const ProgressReport& report);

  // The forklifts in service silent for longer than the silence timeout at
  // `now`, each with kOperator; they are out of service from now on. In id
  // order.
  // `busy`: forklifts whose last report the caller is still acting on (its
  // next one waits on the link until then): not silent.
  // Silence is measured from the latest of its registration, its reports'
  // own times and Heard().
  std::vector<ForkliftDecision> CheckSilence(Ticks now, const absl::flat_hash_set<std::string>& busy = {});
  // The forklift's link spoke at `now` (a report arrived, whatever time it
  // carries, or the caller is done with one and reads the link again): it is
  // not silent before now + the silence timeout. No-op for an unknown one.
  void Heard(absl::string_view forklift, Ticks now);

  // A kReroute decision for a forklift on a route, on the fleet's decision
  // (its route crosses a forklift that routing cannot move otherwise); it is
  // rerouting until AssignRoute. Errors: kNotFound; kFailedPrecondition when
  // out of service or without a route.
  absl::StatusOr<Decision> RequestReroute(absl::string_view forklift, std::string reason);

  // Takes a forklift out of service on the fleet's decision (status 2 when
  // it cannot be rerouted): the kOperator decision, with `reason`.
  // Errors: kNotFound; kFailedPrecondition when already out of service.
  absl::StatusOr<Decision> TakeOutOfService(absl::string_view forklift, std::string reason);

  // Errors: kNotFound.
  absl::Status Remove(absl::string_view forklift);

  // Every forklift, in id order.
  std::vector<ForkliftSnapshot> Snapshot() const;
  // One forklift (absent when unknown), without listing the others.
  std::optional<ForkliftSnapshot> SnapshotOf(absl::string_view forklift) const;
  // Its state alone (absent when unknown): O(1), nothing copied.
  std::optional<ForkliftState> StateOf(absl::string_view forklift) const;
  // How many forklifts are in each state (indexed by ForkliftState): one
  // pass, nothing copied or sorted.
  std::array<int, 4> CountByState() const;

 private:
  struct Forklift {
    ForkliftState state = ForkliftState::kIdle;
    std::optional<Position> position;
    Ticks last_seen = 0;
    Ticks heard = 0;       // the link last spoke (Heard), at the caller's clock
    routing::Route route;  // empty when idle
    size_t reached = 0;    // last route step reached
    std::optional<double> heading_deg;
  };

  absl::Status CheckReport(absl::string_view forklift, const Forklift& f,
                           const ProgressReport& report) const;
  // Moves `f` forward along its route as the report tells.
  void Advance(Forklift& f, const ProgressReport& report) const;
  // A kReroute decision from where `f` stands.
  Decision Reroute(const Forklift& f, std::string reason,
                   std::optional<map::ArcIndex> faulty_arc) const;
  int NextStop(const Forklift& f) const;
  ForkliftSnapshot SnapshotFor(const std::string& id, const Forklift& f) const;
  double LatenessSeconds(const Forklift& f) const;

  const map::WarehouseMap& map_;
  MonitorConfig config_;
  absl::flat_hash_map<std::string, Forklift> forklifts_;
};

}  // namespace forklane::fleet

#endif  // FORKLANE_CORE_FLEET_PROGRESS_MONITOR_H_
