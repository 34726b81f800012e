// -----------------------------------------------------------------------------
// File: sipp_planner.h
// -----------------------------------------------------------------------------
//
// Single-forklift planning with time windows: the paper's Steps 2 and 3
// (Vivaldini et al. 2010, sections II.B-II.C) done as ONE search that is
// optimal for both criteria. It is Dijkstra's algorithm (made goal-directed
// with an admissible, consistent A* potential: the turn-free travel time to
// the remaining stops) over states (stage, node, heading, safe interval), the
// state space of Safe Interval Path Planning (Phillips & Likhachev, ICRA
// 2011). A forklift may wait inside a node's safe interval, so conflicts are
// resolved by waiting as well as by detours (the paper's stated limitation).
//
// Costs, from the motion model: an arc takes length / min(max speed, speed
// limit); a turn at a node takes |heading change| / turn rate; serving a stop
// takes its service time after turning to the station's heading, if it fixes
// one. The objective is lexicographic: earliest arrival at the last stop
// first, then fewest maneuvers (heading changes). Labels are Pareto sets over
// (arrival, turns) per state, so the fewest-turn route among the earliest ones
// is found exactly, even where an earlier arrival with more turns must wait
// anyway.
//
// Modes (the baselines, so that the gain is measured):
//   kShortest: plain Dijkstra on travel time, ignoring the other forklifts
//     and turning (Fig. 10-a); the path is then timed with the motion model.
//     Its routes may conflict; nothing is read from the table.
//   kTimeWindows: earliest arrival with time windows; ties between equally
//     early routes are broken without regard to maneuvers.
//   kTimeWindowsManeuvers (default): as above, then fewest maneuvers.
//
// Invariants of a route returned with outcome kFeasible (modes with time
// windows): every hold it implies (node [arrive, depart + margin], arc
// [depart, arrive - 1 + margin], last node [arrive, forever) when parking;
// stretched for a slowed forklift, see SlowedHolds) is free in the table
// passed in, it uses no blocked node or arc, and it is
// physically feasible under the motion model.
#ifndef FORKLANE_CORE_ROUTING_SIPP_PLANNER_H_
#define FORKLANE_CORE_ROUTING_SIPP_PLANNER_H_

#include <algorithm>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/container/flat_hash_set.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "core/common/time.h"
#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/routing/reservation_table.h"
#include "core/routing/route.h"

namespace forklane::routing {

enum class PlannerMode { kShortest, kTimeWindows, kTimeWindowsManeuvers };

// "shortest", "time-windows", "time-windows+maneuvers".
absl::string_view PlannerModeName(PlannerMode mode);
std::optional<PlannerMode> ParsePlannerMode(absl::string_view name);

struct MissionRequest {
  OwnerId forklift = kNoOwner;
  map::NodeIndex start = map::kNoNode;
  Ticks start_time = 0;
  std::optional<double> start_heading_deg;  // absent: the first turn is free
  std::vector<Stop> stops;                  // at least one; the last is where it parks
  // Require that the forklift can stay at the last stop for good (it parks).
  bool park_at_end = true;
  // It cannot leave the start node, nor serve a stop there, before this
  // time (it is stalled); at or before start_time: no constraint. It holds
  // the start node from start_time meanwhile.
  Ticks ready = 0;
  // Its top speed and turn rate as a fraction of the motion model's, in
  // (0, 1] (a forklift slowed down): arcs and turns take 1/speed_factor as
  // long. The A* potential stays the full-speed one, a lower bound.
  double speed_factor = 1.0;
};

// Closed arcs and nodes (operator closures, faults). Planning avoids them.
struct Blockages {
  absl::flat_hash_set<map::ArcIndex> arcs;
  absl::flat_hash_set<map::NodeIndex> nodes;
  bool empty() const { return arcs.empty() && nodes.empty(); }
};

// The largest SearchLimits::heuristic_weight (beyond it the search is
// greedy in all but name).
inline constexpr double kMaxHeuristicWeight = 1000.0;

struct SearchLimits {
  Ticks horizon = 24 * 3600 * kTicksPerSecond;  // no arrival later than this
  int64_t max_expansions = 20'000'000;
  absl::Time deadline = absl::InfiniteFuture();
  // Plan the legs in turn (the paper's sub-routes, Fig. 3): once the search
  // has served a stop, it expands the labels of earlier legs only when those
  // from that stop on lead nowhere. So each stop is served at its earliest
  // (fewest turns among those) rather than when the whole mission ends
  // earliest, and the search does not widen over every safe interval that
  // the later legs' delays would let the earlier ones reach: in a busy
  // warehouse, where the legs wait far beyond the turn-free potential, that
  // is most of the work. Nothing is lost: the search stays complete.
  bool legs_in_turn = false;
  // Weighted A* (Pohl 1970): the queue orders labels by t + w * potential,
  // w >= 1. At 1 (the default) the search is exact as described above; above
  // 1 it dives towards the stops and returns the first route it completes,
  // whose end is at most w times the earliest one (bounded suboptimal); it
  // stays complete, and every route still fits the time windows. In a busy
  // warehouse, where the legs wait far beyond the potential, the exact search
  // expands nearly every safe interval below the mission's end; w = 8 plans a
  // mission against 1,000 moving forklifts about 9 times faster at p50, and
  // the fleet's missions there come out no longer (docs/benchmarks.md,
  // "Planning a mission in a busy warehouse").
  double heuristic_weight = 1.0;
};

enum class PlanOutcome {
  kFeasible,
  kUnreachable,      // no path in the map (with the blockages) to a stop
  kNoRouteInWindow,  // paths exist, but none fits the time windows (before the horizon)
  kGaveUp,           // the expansion budget or the deadline ran out first
};
absl::string_view PlanOutcomeName(PlanOutcome outcome);

struct SearchStats {
  int64_t expansions = 0;
  int64_t labels = 0;
};

struct PlanResult {
  PlanOutcome outcome = PlanOutcome::kUnreachable;
  std::string reason;  // for anything but kFeasible: why, naming nodes
  Route route;
  SearchStats stats;
};

class SippPlanner {
 public:
  // `map` must outlive the planner. The motion model must be valid.
  SippPlanner(const map::WarehouseMap& map, const map::MotionModel& motion);
  ~SippPlanner();
  SippPlanner(const SippPlanner&) = delete;
  SippPlanner& operator=(const SippPlanner&) = delete;

  // Plans `request` against `table` (not modified). Errors:
  // kInvalidArgument for a request naming nodes outside the map, no stops, a
  // negative start time. Not finding a route is not an error: see outcome.
  absl::StatusOr<PlanResult> Plan(const MissionRequest& request, const ReservationTable& table,
                                  PlannerMode mode, const Blockages& blockages = {},
                                  const SearchLimits& limits = {}) const;

  // Turn-free travel time from every node to `goal` (the A* potential and the
  // lower bound of benchmarks), in ticks, indexed by node; kUnreachableTime
  // where no path exists.
  using TimeTable = map::NodeVector<uint32_t>;
  static constexpr uint32_t kUnreachableTime = UINT32_MAX;
  // Tables are cached (bounded) and shared; safe to call from several threads.
  std::shared_ptr<const TimeTable> TimeToGoal(map::NodeIndex goal) const;

  // When turning takes time: the travel time to `goal`, turns included, of
  // a forklift at each node facing the way it came in (the search's
  // potential then; the turn-free table ignores the 18 s of a quarter turn
  // at 5 deg/s), indexed by TurnStateIndex; kUnreachableTime where no path
  // exists. At full speed, avoiding `blockages`. Cached as TimeToGoal when
  // there are no blockages.
  using TurnTable = std::vector<uint32_t>;
  std::shared_ptr<const TurnTable> TurnTimeToGoal(map::NodeIndex goal, const Blockages& blockages = {}) const;
  // Makes the tables of `goals` ahead (the turn-free ones, and the
  // turn-aware ones when turning takes time), in order, as many as the
  // cache holds without evicting, until `stop` says so; returns how many
  // goals it made. A service calls it beside its work, so that a mission's
  // first plan to a station does not wait for them and the cache's memory
  // is taken at the start.
  // `with_turns` false: the turn-free tables only (all a caller of TimeToGoal
  // alone needs).
  int Warm(const std::vector<map::NodeIndex>& goals, const std::function<bool()>& stop,
           bool with_turns = true) const;
  // Warm for the nodes of the map's stations (each once), in their order.
  int WarmStations(const std::function<bool()>& stop, bool with_turns = true) const;

  // The state of arriving at `node` by its `way`-th way in (moves_into).
  size_t TurnStateIndex(map::NodeIndex node, size_t way) const { return in_offset_[node.index()] + way; }

  // Ticks to drive `arc` (at least 1).
  Ticks ArcTicks(map::ArcIndex arc) const { return arc_ticks_[arc]; }
  // Ticks to turn between two headings (0 when turning is free).
  Ticks TurnTicks(double from_deg, double to_deg) const;
  // The same for a forklift at `speed_factor` of the model's speed (see
  // MissionRequest::speed_factor; 1 gives the values above).
  Ticks ArcTicks(map::ArcIndex arc, double speed_factor) const {
    return Slowed(ArcTicks(arc), speed_factor);
  }
  Ticks TurnTicks(double from_deg, double to_deg, double speed_factor) const {
    return Slowed(TurnTicks(from_deg, to_deg), speed_factor);
  }
  // `t` at `speed_factor` of the speed: t / speed_factor, rounded up.
  static Ticks Slowed(Ticks t, double speed_factor);

  const map::WarehouseMap& map() const { return map_; }
  const map::MotionModel& motion() const { return motion_; }
  Ticks margin() const { return margin_; }
  // Departures are planned on a grid of this many ticks from the start time:
  // one arc's time when every arc takes the same time and turning is free
  // (then time is discrete and a grid map gives classic MAPF), else 1 ms.
  Ticks time_step() const { return time_step_; }

 private:
  struct DistanceCache;
  struct ScratchPool;

  absl::StatusOr<PlanResult> PlanShortest(
      const MissionRequest& request, const Blockages& blockages,
      const std::vector<std::shared_ptr<const TimeTable>>& to_stop) const;
  TurnTable ComputeTurnTimeToGoal(map::NodeIndex goal, const Blockages& blockages) const;
  // Entries of one table of each kind (the cache's budget counts them).
  size_t TimeEntries() const { return static_cast<size_t>(map_.num_nodes()); }
  size_t TurnEntries() const { return std::max<size_t>(1, turn_state_node_.size()); }
  // As TimeToGoal, avoiding `blockages` (computed afresh when there are any).
  std::shared_ptr<const TimeTable> TimeToGoal(map::NodeIndex goal, const Blockages& blockages) const;

  const map::WarehouseMap& map_;
  map::MotionModel motion_;
  Ticks margin_;
  map::ArcVector<Ticks> arc_ticks_;
  bool uniform_arcs_ = true;
  bool too_many_ways_in_ = false;
  map::NodeVector<std::vector<uint16_t>> in_index_;
  std::vector<uint32_t> in_offset_;  // by node index, num_nodes + 1 entries: the first turn state of each
  std::vector<map::NodeIndex> turn_state_node_;  // by turn state: its node
  Ticks time_step_ = 1;
  std::unique_ptr<DistanceCache> cache_;
  // The search's buffers, kept between plans (a search of a busy warehouse
  // fills megabytes of them: allocated afresh each time, their growth and
  // first touch were a quarter of planning time).
  std::unique_ptr<ScratchPool> scratch_;
};

// Heading changes of more than 1 degree along `route`, turns to and from
// station headings included (the rule the conflict checker applies);
// `stops` is indexed by RouteStep::stop. Without a start heading the first
// heading is free.
int CountTurns(const map::WarehouseMap& map, const Route& route,
               std::optional<double> start_heading_deg, const std::vector<Stop>& stops);

// The holds of a forklift at `speed_factor` of the model's speed (see
// MissionRequest::speed_factor). The safety margin stands for a clearance
// in metres at full speed, so a slowed forklift keeps it as margin /
// speed_factor after it leaves a node or arc, and holds each node it drives
// to from `lead` = that stretch minus the margin before its arrival (its
// body reaches the node as long before). At full speed: the margin, lead 0.
struct SlowedHolds {
  Ticks margin = 0;
  Ticks lead = 0;
};
SlowedHolds SlowedHoldsFor(Ticks margin, double speed_factor);

// Reserves every hold the route implies for `forklift` (see the invariants
// above and SlowedHolds; the last node for good when `park` is set). All or
// nothing: on kAlreadyExists (a conflicting hold) the table is left as it was.
absl::Status ReserveRoute(const Route& route, OwnerId forklift, const SippPlanner& planner,
                          bool park, ReservationTable& table, double speed_factor = 1.0);

}  // namespace forklane::routing

#endif  // FORKLANE_CORE_ROUTING_SIPP_PLANNER_H_
