// -----------------------------------------------------------------------------
// File: fleet_planner.h
// -----------------------------------------------------------------------------
//
// The routing state of a whole fleet: one reservation table, the blocked arcs
// and nodes, and every forklift's current timed route. It plans missions
// (Vivaldini et al. 2010, Steps 2-3, via SippPlanner), plans batches of
// missions in priority order, and replans a forklift whose sub-route broke
// (Steps 5-6).
//
// Invariants between calls:
//   * the table holds exactly the holds of the stored routes (a forklift with
//     no mission holds its node from its registration time for good: "a
//     forklift's last node stays reserved until its next mission");
//   * in modes with time windows, no two forklifts' holds overlap.
//
// Priority rule of PlanBatch (documented in docs/planner.md): forklifts are
// planned one after the other, each against the holds of those before it. A
// forklift left standing (no mission, or no route found) holds its node for
// good, and forklifts of the batch already routed through that node are
// planned again, around it. Before a forklift is given up in a pass, it gets
// one local repair: the forklifts in its way (holding its start or a stop, or
// parked on its shortest path) are taken out, it is planned next, and they
// are planned again after it.
// The initial order is given by BatchOptions::priority; when a forklift
// cannot be planned, it is promoted to the front and the batch is planned
// again from scratch (at most max_restarts times, within the deadline); the
// pass that plans the most forklifts (then the lowest sum of costs) is kept.
#ifndef FORKLANE_CORE_ROUTING_FLEET_PLANNER_H_
#define FORKLANE_CORE_ROUTING_FLEET_PLANNER_H_

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/plan/plan.h"
#include "core/routing/reservation_table.h"
#include "core/routing/route.h"
#include "core/routing/sipp_planner.h"

namespace forklane::routing {

enum class PriorityRule {
  kGivenOrder,     // as listed
  kLongestFirst,   // longest turn-free mission time first
  kShortestFirst,  // shortest turn-free mission time first
};
absl::string_view PriorityRuleName(PriorityRule rule);  // "given", "longest-first", "shortest-first"
std::optional<PriorityRule> ParsePriorityRule(absl::string_view name);

struct BatchItem {
  OwnerId forklift = kNoOwner;
  Ticks start_time = 0;
  std::vector<Stop> stops;  // empty: the forklift stays where it is
};

struct BatchOptions {
  PlannerMode mode = PlannerMode::kTimeWindowsManeuvers;
  PriorityRule priority = PriorityRule::kGivenOrder;
  int max_restarts = 20;
  // One local repair per forklift and pass before it is given up (see above).
  bool local_repair = true;
  absl::Time deadline = absl::InfiniteFuture();
  SearchLimits limits;  // per forklift; its deadline is replaced by `deadline`
  // Called after each planning attempt: (attempts so far in this pass,
  // attempts known so far in this pass, restarts so far). A pass makes one
  // attempt per forklift, plus one for each forklift planned again because
  // another one was left standing on its way.
  std::function<void(int, int, int)> progress;
};

struct BatchResult {
  std::vector<PlanOutcome> outcomes;  // per BatchItem, in input order
  std::vector<std::string> reasons;   // per BatchItem: why it failed ("" if planned)
  std::vector<size_t> order;          // the priority order of the kept pass
  int planned = 0;
  int restarts = 0;
  int64_t expansions = 0;
};

struct ReplanReport {
  PlanOutcome outcome = PlanOutcome::kFeasible;
  std::string reason;
  int legs_shifted = 0;    // later sub-routes kept, with their windows shifted
  int legs_replanned = 0;  // sub-routes planned anew (the broken one included)
  Ticks delay = 0;         // new end time minus the old one
  // When the forklift is stuck where it stands: the forklifts whose routes
  // still pass through its node later. It holds the node only until the first
  // of them comes; the caller must replan them around it. Also those whose
  // holds on the arc it is still on it now overlaps (see Replan).
  std::vector<std::string> crossing_forklifts;
  // When the new route starts at the node (or it stands there from): later
  // than now when it is still on its way there (ReplanStart::arriving_on).
  Ticks start = 0;
  // How the replanned broken sub-route gets round the trouble (the search
  // weighs both, so the cheaper wins): time standing on the way beyond its
  // turns (waiting for others; a stall not counted), and driving time beyond
  // the turn-free shortest path of the open map (a detour).
  Ticks waited = 0;
  Ticks detour = 0;
};

// Where a forklift being replanned is, beyond the node Replan names.
struct ReplanStart {
  // It is still driving to the node along this arc, `remaining_m` metres
  // short of it: it holds the arc until it arrives (at its speed, once
  // ready), and the new route starts at the node then.
  std::optional<map::ArcIndex> arriving_on;
  double remaining_m = 0.0;
  // It cannot move before this time (stalled); at or before now: at once.
  Ticks ready = 0;
};

class FleetPlanner {
 public:
  FleetPlanner(const map::WarehouseMap& map, const map::MotionModel& motion);

  const map::WarehouseMap& map() const { return map_; }
  const SippPlanner& planner() const { return planner_; }
  const ReservationTable& table() const { return table_; }
  int num_forklifts() const { return static_cast<int>(forklifts_.size()); }
  // Every forklift registered so far (retired ones included), in order of
  // registration; whether `f` is one of them.
  IndexRange<OwnerId> forklift_indices() const { return forklifts_.indices(); }
  bool Contains(OwnerId f) const { return f.index() < forklifts_.size(); }

  // Registers a forklift standing at `node` from time `t`. It holds the node
  // for good until it gets a mission, unless `hold_until` is given (then only
  // [t, hold_until]). A retired forklift's id may be registered again.
  // Errors: kAlreadyExists for an id in service or a node held by another
  // forklift then; kInvalidArgument for a node outside the map.
  absl::StatusOr<OwnerId> AddForklift(std::string id, map::NodeIndex node, Ticks t,
                                      std::optional<double> heading_deg,
                                      std::optional<Ticks> hold_until = std::nullopt);
  std::optional<OwnerId> FindForklift(absl::string_view id) const;

  // The forklift's top speed and turn rate as a fraction of the motion
  // model's, in (0, 1] (a forklift slowed down; 1 again when it recovers).
  // Its plans from now on use it; a route already planned stays as it is
  // (Replan plans it afresh). kNotFound, kInvalidArgument out of range.
  absl::Status SetSpeedFactor(OwnerId forklift, double speed_factor);
  double speed_factor(OwnerId f) const { return forklifts_[f].speed_factor; }

  // Takes a forklift out of service: its reservations are released and it no
  // longer appears in plans. Registering the id again brings it back.
  // kNotFound for an unknown forklift.
  absl::Status Retire(OwnerId forklift);
  bool retired(OwnerId f) const { return forklifts_[f].retired; }
  const std::string& forklift_id(OwnerId f) const { return forklifts_[f].id; }
  const Route& route(OwnerId f) const { return forklifts_[f].route; }
  const std::vector<Stop>& stops(OwnerId f) const { return forklifts_[f].stops; }

  // Plans a mission for `forklift` from where it stands, starting no earlier
  // than `start_time`, and reserves it. A forklift that was parked releases
  // its hold from `start_time`. When no route is found, nothing changes and
  // the outcome says why. Errors: kNotFound for an unknown forklift,
  // kInvalidArgument for bad stops or a start time before its last arrival.
  absl::StatusOr<PlanResult> PlanMission(OwnerId forklift, std::vector<Stop> stops,
                                         Ticks start_time, PlannerMode mode,
                                         const SearchLimits& limits = {});

  // Takes back the mission of `forklift`, which it never got (it came too
  // late to be sent, or could not be sent): its holds are released and it
  // stands at `node` from `t`, holding it as AddForklift does, in one step
  // (no plan slips into the node in between). Errors, with nothing changed:
  // kNotFound; kFailedPrecondition for one out of service; kInvalidArgument
  // for a node outside the map; kAlreadyExists when another forklift holds
  // `node` at `t` (it was planned there after the mission's departure), or,
  // with `for_good` (a body that cannot move aside), at any time from `t` on.
  absl::Status TakeBackMission(OwnerId forklift, map::NodeIndex node, Ticks t, bool for_good = false);

  // Plans many missions (see the priority rule above). Forklifts left
  // unplanned keep standing where they are.
  absl::StatusOr<BatchResult> PlanBatch(const std::vector<BatchItem>& items,
                                        const BatchOptions& options);

  // Steps 5-6 of the paper. `forklift` stands at `node` at time `now` with
  // heading `heading_deg`, on its way to stop `next_stop` of its mission;
  // `faulty_arc` (if any) is blocked first. The broken sub-route is dropped
  // and replanned from (node, now); every later sub-route keeps its path with
  // its windows shifted by the delay, and is checked against the table; a
  // shifted sub-route that conflicts (or no longer fits) is replanned too
  // from the previous stop. If that fails, the rest of the mission is planned
  // as one search from (node, now); failing that, the broken sub-route alone,
  // ending the mission at its stop (the outcome says why). If the broken
  // sub-route cannot be replanned at all, the forklift stands at `node`, the
  // outcome says why, and crossing_forklifts names those that must be
  // rerouted around it. `start` says whether it is still on its way to
  // `node` along an arc, and whether it is stalled: the new route then
  // starts at `node` when it can be there (and leaves when it is ready),
  // and the arc stays held until then; forklifts whose holds on that arc
  // it now overlaps are named in crossing_forklifts, to be rerouted.
  // Later sub-routes are shifted only when the forklift's speed factor is
  // the one they were planned with. Errors: kNotFound, kInvalidArgument.
  absl::StatusOr<ReplanReport> Replan(OwnerId forklift, map::NodeIndex node, Ticks now,
                                      std::optional<double> heading_deg, int next_stop,
                                      std::optional<map::ArcIndex> faulty_arc,
                                      const ReplanStart& start = {},
                                      const SearchLimits& limits = {});

  // Pruning. Warehouse time passes: the table would otherwise keep every
  // hold of every route ever planned. AdvanceClock(now) tells the planner the
  // present (it keeps the latest time it was told); every kPruneEvery of it,
  // the holds that ended more than kPruneMargin before it are forgotten
  // (ReservationTable::PruneBefore). No plan changes: a search from any time
  // at or after `now - kPruneMargin` sees the same table, so requests may be
  // that far behind the present (a call in flight, another service's clock)
  // and the margin stays far above any search's look-back (a turn before a
  // departure, a safety margin). Returns the holds forgotten (0 when it was
  // not time yet). Not called inside PlanBatch, whose passes start in the past
  // of their own later items.
  static constexpr Ticks kPruneMargin = 120 * kTicksPerSecond;
  static constexpr Ticks kPruneEvery = 10 * kTicksPerSecond;
  size_t AdvanceClock(Ticks now);
  // A mission's start time as a sign of the present: the dispatcher plans
  // from now plus a short lead, so a start at most kMissionLeadMax after the
  // present known advances it (AdvanceClock); a later one (a mission planned
  // for the future) does not. Before any AdvanceClock, nothing.
  static constexpr Ticks kMissionLeadMax = 60 * kTicksPerSecond;
  size_t NoteMissionStart(Ticks start) {
    if (clock_ == kNoTime || start - clock_ > kMissionLeadMax) return 0;
    return AdvanceClock(start);
  }
  // The latest present AdvanceClock was told (kNoTime before the first).
  Ticks clock() const { return clock_; }
  static constexpr Ticks kNoTime = -kForever;

  // Operator closures. Planning after BlockArc avoids the arc; routes already
  // made are not touched (Replan handles the forklifts that meet it).
  void BlockArc(map::ArcIndex arc) { blockages_.arcs.insert(arc); }
  void UnblockArc(map::ArcIndex arc) { blockages_.arcs.erase(arc); }
  void BlockNode(map::NodeIndex node) { blockages_.nodes.insert(node); }
  void UnblockNode(map::NodeIndex node) { blockages_.nodes.erase(node); }
  const Blockages& blockages() const { return blockages_; }

  // Turn-free travel time of a mission from `start` through `stops`, service
  // included: the lower bound of its completion time (the priority rules sort
  // by it; benchmarks add it up). An unreachable leg counts as a very long
  // time (kForever / 1024), so such missions sort as the longest.
  Ticks MissionLowerBound(map::NodeIndex start, const std::vector<Stop>& stops) const;

  // The plan of the whole fleet in the exchange format, forklifts in
  // registration order. Forklifts whose last planning failed carry the reason.
  plan::Plan ExportPlan() const;

 private:
  struct Forklift {
    std::string id;
    map::NodeIndex node;  // where it stands when it has no route
    Ticks since;
    std::optional<double> heading_deg;
    std::vector<Stop> stops;
    Route route;  // empty: parked at `node`
    std::optional<std::string> failure;
    bool retired = false;
    double speed_factor = 1.0;
    double route_speed_factor = 1.0;  // the one `route` was planned with
    // Parked (no route) at `node` and wanting it until `park_until`, but held
    // only until `held_until`, because another forklift was planned through
    // it first (a forklift stuck where it stands): RegrowParkedHolds extends
    // the hold again once that one is planned anew.
    Ticks held_until = kForever;
    Ticks park_until = kForever;
  };

  // Parks `f` at `node` from `t` (until `until`, default for good), holding
  // the node as long as nobody else has it reserved.
  absl::Status Park(OwnerId f, map::NodeIndex node, Ticks t, std::optional<Ticks> until);
  // Extends the cut-short holds of parked forklifts (Forklift::held_until)
  // as far as the table now lets them: called after a forklift's holds were
  // released, before it is planned again, so that it is planned around a
  // forklift that stands where it was to pass. `except` is left alone.
  void RegrowParkedHolds(OwnerId except);
  // Reserves [from, until] on `node` for `f`, cut short before the first hold
  // of another forklift; returns the end reserved (from - 1 for none).
  Ticks HoldWhileFree(OwnerId f, map::NodeIndex node, Ticks from, Ticks until);
  // Replan could not move the forklift: it stands at `node` from `now`.
  ReplanReport StandStill(OwnerId forklift, map::NodeIndex node, Ticks now,
                          std::optional<double> heading_deg, const PlanResult& failed,
                          ReplanReport report);
  // Fills report.waited and report.detour for the replanned broken
  // sub-route `leg` (its start step stands until `ready` for a stall).
  void MeasureLeg(const Route& leg, std::optional<double> heading_deg, Ticks ready, double speed_factor,
                  ReplanReport& report) const;
  // Holds `arc` for `f` over [from, until], cut short before the first hold
  // of another forklift; those forklifts are added to `report`'s crossing
  // forklifts.
  void HoldArcWhileFree(OwnerId f, map::ArcIndex arc, Ticks from, Ticks until, ReplanReport& report);
  // Forklifts likely in the way of `f`'s mission: those holding its start
  // node or a stop from `t` on, and those parked for good on its turn-free
  // shortest path.
  std::vector<OwnerId> Blockers(OwnerId f, map::NodeIndex start, Ticks t,
                                const std::vector<Stop>& stops) const;
  // Forklifts other than `f` holding `node` at some time from `from` on.
  std::vector<OwnerId> OthersHolding(map::NodeIndex node, Ticks from, OwnerId f) const;
  std::optional<double> ArrivalHeading(const Route& route, size_t step,
                                       std::optional<double> start_heading) const;

  const map::WarehouseMap& map_;
  map::MotionModel motion_;
  SippPlanner planner_;
  ReservationTable table_;
  Blockages blockages_;
  StrongVector<OwnerId, Forklift> forklifts_;
  absl::flat_hash_map<std::string, OwnerId> by_id_;
  Ticks clock_ = kNoTime;
  Ticks pruned_at_ = kNoTime;  // the present of the last pruning
};

}  // namespace forklane::routing

#endif  // FORKLANE_CORE_ROUTING_FLEET_PLANNER_H_
