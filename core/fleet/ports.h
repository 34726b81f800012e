// -----------------------------------------------------------------------------
// File: ports.h
// -----------------------------------------------------------------------------
//
// What the fleet supervisor (supervisor.h) needs of the rest of Forklane, as
// two small interfaces: the routing port (the reservation table and the
// planner: register, replan, plan, release, close and open arcs) and the
// allocation port (orders: done, and a forklift's orders back to the queue).
// The fleet-monitor service implements them over its gRPC stubs, with the
// retry policy and the logs of each call (services/fleet_monitor/
// grpc_ports.h); tests implement them in memory. This is rmf_traffic's split:
// the decisions know no middleware.
//
// Also here: the route as the monitor dispatched it (DispatchedRoute), the
// one type the supervisor, the ports and the service exchange routes in.
#ifndef FORKLANE_CORE_FLEET_PORTS_H_
#define FORKLANE_CORE_FLEET_PORTS_H_

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/time.h"
#include "core/map/warehouse_map.h"
#include "core/plan/plan.h"
#include "core/routing/route.h"
#include "core/routing/sipp_planner.h"

namespace forklane::fleet {

// What a route's step serves: a load or an unload at a station.
struct StepAction {
  size_t step = 0;  // its index in the route's steps
  plan::Action action = plan::Action::kNone;
  std::string station;  // the station's id
};

// A timed route as routing planned it and the monitor sends it down: the
// routing core's Route and the steps that serve something, the only ones
// with an action (a mission has a few among hundreds of steps; the monitor
// keeps every forklift's route). Invariant: `served` is in increasing step
// order, each step < route.steps.size(), none with kNone.
struct DispatchedRoute {
  routing::Route route;
  std::vector<StepAction> served;

  bool empty() const { return route.empty(); }
  // What step `k` serves, nullptr for nothing.
  const StepAction* ServedAt(size_t k) const;
  // The index of the last step that unloads, -1 if none.
  int LastUnloadStep() const;
};

// Routing's Replan (Steps 5-6 of the paper), as the supervisor asks it.
struct ReplanQuery {
  std::string forklift;
  map::NodeIndex node = map::kNoNode;  // replan from here
  Ticks time = 0;                      // now
  std::optional<double> heading_deg;   // it faces this way at `node`
  int next_stop = -1;                  // the mission's next stop not yet reached
  std::optional<map::ArcIndex> faulty_arc;  // closed first
  // Still on this arc (from, to == node), `remaining_m` short of `node`:
  // routing holds the arc until it can be there.
  std::optional<std::pair<map::NodeIndex, map::NodeIndex>> arriving_on;
  double remaining_m = 0.0;
  std::optional<Ticks> ready;  // stalled: it cannot move before then
};

struct ReplanResult {
  routing::PlanOutcome outcome = routing::PlanOutcome::kFeasible;
  std::string reason;     // why, when not feasible
  DispatchedRoute route;  // when feasible
  int legs_shifted = 0;
  int legs_replanned = 0;
  double delay_s = 0.0;  // the mission ends this much later than before
  // Stuck: forklifts whose routes still cross its node; held on its arc for
  // longer than planned: forklifts whose routes use that arc meanwhile. The
  // supervisor reroutes them.
  std::vector<std::string> crossing_forklifts;
  Ticks start = 0;  // when the new route starts at `node`
  // The node it was replanned from (the query's, set by the supervisor):
  // where it stands from `start` when no route was found.
  map::NodeIndex node = map::kNoNode;
  // How the broken sub-route gets round the trouble: seconds waiting, and
  // seconds of driving beyond the shortest path (a detour).
  double wait_s = 0.0;
  double detour_s = 0.0;
};

// A stop of a mission planned afresh: a station to serve, or a node.
struct MissionStop {
  std::string station;                 // set: the station (served with its kind's action)
  map::NodeIndex node = map::kNoNode;  // otherwise: just reached
};

struct MissionQuery {
  std::string forklift;
  std::vector<MissionStop> stops;
  Ticks start = 0;  // not before
};

struct MissionResult {
  routing::PlanOutcome outcome = routing::PlanOutcome::kFeasible;
  std::string reason;
  DispatchedRoute route;
};

class RoutingPort {
 public:
  virtual ~RoutingPort() = default;
  // The forklift stands at `node` from `time`, facing `heading_deg`; it holds
  // the node until it gets a mission.
  virtual absl::Status RegisterForklift(const std::string& forklift, map::NodeIndex node, Ticks time,
                                        double heading_deg) = 0;
  virtual absl::StatusOr<ReplanResult> Replan(const ReplanQuery& query) = 0;
  // Plans with time windows and maneuvers, as the dispatcher does.
  virtual absl::StatusOr<MissionResult> PlanMission(const MissionQuery& query) = 0;
  // Its top speed as a fraction of the fleet's, in (0, 1].
  virtual absl::Status SetSpeedFactor(const std::string& forklift, double speed_factor) = 0;
  // All its reservations go. kNotFound for a forklift routing does not know.
  virtual absl::Status ReleaseForklift(const std::string& forklift) = 0;
  // Its mission goes, and it stands at `node` from `time` for good, holding
  // the node (a body that stays where it stopped). kAlreadyExists, with
  // nothing changed, when another forklift holds the node at any time from
  // `time` on; kNotFound.
  virtual absl::Status ParkForklift(const std::string& forklift, map::NodeIndex node, Ticks time) = 0;
  // Closes (or reopens) an arc for later plans, for the fault `fault_id`
  // (named in the logs).
  virtual absl::Status SetArcOpen(map::ArcIndex arc, bool open, const std::string& fault_id) = 0;
};

class AllocationPort {
 public:
  virtual ~AllocationPort() = default;
  // The order is done (its last unload is over) at `time`.
  virtual absl::Status ReportOrderDone(const std::string& order_id, const std::string& forklift,
                                       Ticks time) = 0;
  // The forklift is out of service at `time`: its unfinished orders go back
  // to the queue. Returns their ids.
  virtual absl::StatusOr<std::vector<std::string>> ReleaseForklift(const std::string& forklift, Ticks time) = 0;
};

}  // namespace forklane::fleet

#endif  // FORKLANE_CORE_FLEET_PORTS_H_
