#include "core/routing/sipp_planner.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <queue>
#include <utility>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"

namespace forklane::routing {
namespace {

using map::NodeIndex;

// Heading keys of a search state: an index into moves_into(node) for the
// direction the forklift arrived in, or one of these.
constexpr uint16_t kHeadingStation = 0xFFFD;  // the heading of the stop just served
constexpr uint16_t kHeadingStart = 0xFFFE;    // the request's start heading
constexpr uint16_t kHeadingFree = 0xFFFF;     // unconstrained (turning costs nothing)
constexpr double kTurnThresholdDeg = 1.0;  // a smaller heading change is no maneuver
constexpr uint8_t kTerminalStage = 255;
constexpr int kMaxStops = 250;

struct Label {
  Ticks t = 0;  // arrival (or end of service) at `node`
  Ticks f = 0;  // t + admissible estimate of the remaining time
  int32_t parent = -1;
  int32_t next_in_state = -1;  // other labels of the same state
  map::ArcIndex arc = map::kNoArc;  // arc driven to get here; kNoArc for start/service
  NodeIndex node = map::kNoNode;
  uint32_t gap = 0;  // index of the safe interval of `node`
  uint16_t turns = 0;
  uint8_t stage = 0;  // index of the next stop to serve
  uint16_t heading = kHeadingFree;
  bool dead = false;  // dominated after it was queued
};

struct QueueEntry {
  Ticks f;
  uint32_t turns;
  Ticks t;
  int32_t label;
};

using StateKey = std::pair<uint64_t, uint32_t>;
StateKey MakeStateKey(uint8_t stage, uint16_t heading, NodeIndex node, uint32_t gap) {
  return {(static_cast<uint64_t>(static_cast<uint32_t>(node.value())) << 32) | gap,
          (static_cast<uint32_t>(stage) << 16) | heading};
}

// The safe interval (gap between holds) with index `gap` of a sorted,
// disjoint list of holds.
Interval Gap(absl::Span<const Hold> holds, size_t gap) {
  const Ticks lo = gap == 0 ? 0 : holds[gap - 1].hi + 1;
  const Ticks hi = gap == holds.size() ? kForever : holds[gap].lo - 1;
  return {lo, hi};
}

// Index of the gap containing t, or nullopt when t lies inside a hold.
std::optional<size_t> GapAt(const ReservationTable& table, ResourceId r, Ticks t) {
  const size_t i = table.FirstEndingAtOrAfter(r, t);
  absl::Span<const Hold> holds = table.holds(r);
  if (i < holds.size() && holds[i].lo <= t) return std::nullopt;
  return i;
}

bool IsBlocked(const Blockages& b, map::ArcIndex arc, NodeIndex to) {
  return b.arcs.contains(arc) || b.nodes.contains(to);
}

}  // namespace

absl::string_view PlannerModeName(PlannerMode mode) {
  switch (mode) {
    case PlannerMode::kShortest: return "shortest";
    case PlannerMode::kTimeWindows: return "time-windows";
    case PlannerMode::kTimeWindowsManeuvers: return "time-windows+maneuvers";
  }
  return "time-windows+maneuvers";
}

std::optional<PlannerMode> ParsePlannerMode(absl::string_view name) {
  for (PlannerMode m : {PlannerMode::kShortest, PlannerMode::kTimeWindows,
                        PlannerMode::kTimeWindowsManeuvers}) {
    if (PlannerModeName(m) == name) return m;
  }
  return std::nullopt;
}

absl::string_view PlanOutcomeName(PlanOutcome outcome) {
  switch (outcome) {
    case PlanOutcome::kFeasible: return "feasible";
    case PlanOutcome::kUnreachable: return "unreachable";
    case PlanOutcome::kNoRouteInWindow: return "no_route_in_window";
    case PlanOutcome::kGaveUp: return "gave_up";
  }
  return "unreachable";
}

// Search buffers kept from one plan to the next, one set per plan running at
// once (the planner may be used from several threads).
struct SippPlanner::ScratchPool {
  struct Buffers {
    std::vector<Label> labels;
    std::vector<QueueEntry> open;  // a heap
    std::vector<QueueEntry> deferred;  // SearchLimits::legs_in_turn
    size_t states = 0;             // how many states the last search made
  };
  // Buffers beyond this are given back to the allocator after a plan.
  static constexpr size_t kKeepLabels = size_t{1} << 21;

  std::unique_ptr<Buffers> Take() {
    absl::MutexLock lock(&mu);
    if (free.empty()) return std::make_unique<Buffers>();
    std::unique_ptr<Buffers> b = std::move(free.back());
    free.pop_back();
    return b;
  }
  void Give(std::unique_ptr<Buffers> b) {
    b->labels.clear();
    b->open.clear();
    b->deferred.clear();
    if (b->labels.capacity() > kKeepLabels) b->labels.shrink_to_fit();
    if (b->open.capacity() > kKeepLabels) b->open.shrink_to_fit();
    if (b->deferred.capacity() > kKeepLabels) b->deferred.shrink_to_fit();
    absl::MutexLock lock(&mu);
    free.push_back(std::move(b));
  }

  absl::Mutex mu;
  std::vector<std::unique_ptr<Buffers>> free ABSL_GUARDED_BY(mu);
};

// Travel-time tables to recently used goals. Tables are immutable once made
// and handed out as shared pointers, so eviction never pulls one from under a
// caller; the mutex makes one planner usable from several threads.
// Each kind of table has half of the 512 MB budget.
struct SippPlanner::DistanceCache {
  static constexpr size_t kBudgetBytes = size_t{256} << 20;  // at most this much in each kind
  template <typename Table>
  struct Kind {
    absl::flat_hash_map<NodeIndex, std::shared_ptr<const Table>> tables;
    std::deque<NodeIndex> order;  // oldest first

    std::shared_ptr<const Table> Find(NodeIndex goal) const {
      auto it = tables.find(goal);
      return it == tables.end() ? nullptr : it->second;
    }
    // Whether it holds as many tables of `entries` as its budget allows.
    bool Full(size_t entries) const {
      return tables.size() >= std::max<size_t>(16, kBudgetBytes / (sizeof(uint32_t) * entries + 1));
    }
    void Add(NodeIndex goal, std::shared_ptr<const Table> table, size_t entries) {
      if (Full(entries)) {
        tables.erase(order.front());
        order.pop_front();
      }
      if (tables.emplace(goal, std::move(table)).second) order.push_back(goal);
    }
  };
  absl::Mutex mu;
  Kind<TimeTable> time ABSL_GUARDED_BY(mu);
  Kind<TurnTable> turn ABSL_GUARDED_BY(mu);
};

SippPlanner::SippPlanner(const map::WarehouseMap& map, const map::MotionModel& motion)
    : map_(map),
      motion_(motion),
      margin_(DurationToTicksCeil(motion.safety_margin_seconds)),
      cache_(std::make_unique<DistanceCache>()),
      scratch_(std::make_unique<ScratchPool>()) {
  arc_ticks_.reserve(static_cast<size_t>(map.num_arcs()));
  for (const map::Arc& arc : map.arcs()) {
    const double speed = std::min(motion.max_speed_mps, arc.speed_limit.value_or(motion.max_speed_mps));
    arc_ticks_.push_back(std::max<Ticks>(1, DurationToTicksCeil(arc.length / speed)));
    if (arc_ticks_.back() != arc_ticks_.front()) uniform_arcs_ = false;
  }
  // For every way out of a node, its index among the ways into its target:
  // the heading key of the state it leads to.
  in_index_.resize(static_cast<size_t>(map.num_nodes()));
  for (NodeIndex v : map.node_indices()) {
    const auto& out = map.moves_from(v);
    if (map.moves_into(v).size() >= kHeadingStation) too_many_ways_in_ = true;
    for (const map::Move& m : out) {
      const auto& into = map.moves_into(m.to);
      uint16_t index = 0;
      for (size_t k = 0; k < into.size(); ++k) {
        if (into[k].arc == m.arc && into[k].to == v) index = static_cast<uint16_t>(k);
      }
      in_index_[v].push_back(index);
    }
  }
  in_offset_.assign(static_cast<size_t>(map.num_nodes()) + 1, 0);
  for (NodeIndex v : map.node_indices()) {
    in_offset_[v.index() + 1] = in_offset_[v.index()] + static_cast<uint32_t>(map.moves_into(v).size());
  }
  turn_state_node_.resize(in_offset_.back());
  for (NodeIndex v : map.node_indices()) {
    for (uint32_t s = in_offset_[v.index()]; s < in_offset_[v.index() + 1]; ++s) turn_state_node_[s] = v;
  }
  time_step_ = uniform_arcs_ && motion.turns_are_free() && !arc_ticks_.empty() ? arc_ticks_.front() : 1;
}

SippPlanner::~SippPlanner() = default;

Ticks SippPlanner::TurnTicks(double from_deg, double to_deg) const {
  if (motion_.turns_are_free()) return 0;
  return DurationToTicksCeil(map::HeadingDeltaDeg(from_deg, to_deg) / motion_.turn_rate_dps);
}

Ticks SippPlanner::Slowed(Ticks t, double speed_factor) {
  if (speed_factor >= 1.0 || t <= 0) return t;
  return static_cast<Ticks>(std::ceil(static_cast<double>(t) / speed_factor - 1e-9));
}

namespace {

// Backward search from `goal`: BFS when every arc takes the same time, else
// Dijkstra. Blocked arcs and nodes are skipped.
SippPlanner::TimeTable ComputeTimeToGoal(const map::WarehouseMap& map,
                                         const map::ArcVector<Ticks>& arc_ticks, bool uniform,
                                         NodeIndex goal, const Blockages& blockages) {
  SippPlanner::TimeTable dist(static_cast<size_t>(map.num_nodes()), SippPlanner::kUnreachableTime);
  dist[goal] = 0;
  if (uniform && !arc_ticks.empty()) {
    const auto step = static_cast<uint32_t>(arc_ticks.front());
    std::vector<NodeIndex> queue;
    queue.reserve(static_cast<size_t>(map.num_nodes()));
    queue.push_back(goal);
    for (size_t head = 0; head < queue.size(); ++head) {
      const NodeIndex v = queue[head];
      const uint32_t dv = dist[v];
      if (blockages.nodes.contains(v) && v != goal) continue;
      for (const map::Move& m : map.moves_into(v)) {  // m.to: where the move starts
        if (dist[m.to] != SippPlanner::kUnreachableTime) continue;
        if (blockages.arcs.contains(m.arc)) continue;
        dist[m.to] = dv + step;
        queue.push_back(m.to);
      }
    }
    return dist;
  }
  using Item = std::pair<uint32_t, NodeIndex>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  open.push({0, goal});
  while (!open.empty()) {
    const auto [d, v] = open.top();
    open.pop();
    if (d != dist[v]) continue;
    if (blockages.nodes.contains(v) && v != goal) continue;
    for (const map::Move& m : map.moves_into(v)) {
      if (blockages.arcs.contains(m.arc)) continue;
      const uint64_t nd = static_cast<uint64_t>(d) + static_cast<uint64_t>(arc_ticks[m.arc]);
      if (nd < dist[m.to]) {
        dist[m.to] =
            static_cast<uint32_t>(std::min<uint64_t>(nd, SippPlanner::kUnreachableTime - 1));
        open.push({dist[m.to], m.to});
      }
    }
  }
  return dist;
}

}  // namespace

// Dijkstra backwards over the turn states (node, way in): the goal's states
// cost nothing; arriving at u by way k and leaving it along the arc to v
// costs the turn from way k's heading to the arc's, then the arc. Blocked
// arcs and nodes are never driven onto, as in the search.
SippPlanner::TurnTable SippPlanner::ComputeTurnTimeToGoal(NodeIndex goal, const Blockages& blockages) const {
  TurnTable dist(turn_state_node_.size(), kUnreachableTime);
  using Item = std::pair<uint32_t, uint32_t>;  // (time, turn state)
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  for (uint32_t s = in_offset_[goal.index()]; s < in_offset_[goal.index() + 1]; ++s) {
    dist[s] = 0;
    open.push({0, s});
  }
  while (!open.empty()) {
    const auto [d, s] = open.top();
    open.pop();
    if (d != dist[s]) continue;
    const NodeIndex v = turn_state_node_[s];
    const map::Move& in = map_.moves_into(v)[s - in_offset_[v.index()]];  // in.to: where it came from
    if (IsBlocked(blockages, in.arc, v)) continue;
    const NodeIndex u = in.to;
    const uint64_t after_turn = static_cast<uint64_t>(d) + static_cast<uint64_t>(arc_ticks_[in.arc]);
    const auto& ways_in = map_.moves_into(u);
    for (size_t k = 0; k < ways_in.size(); ++k) {
      const uint64_t nd = after_turn + static_cast<uint64_t>(TurnTicks(ways_in[k].heading_deg, in.heading_deg));
      const size_t t = in_offset_[u.index()] + k;
      if (nd < dist[t]) {
        dist[t] = static_cast<uint32_t>(std::min<uint64_t>(nd, kUnreachableTime - 1));
        open.push({dist[t], static_cast<uint32_t>(t)});
      }
    }
  }
  return dist;
}

std::shared_ptr<const SippPlanner::TimeTable> SippPlanner::TimeToGoal(NodeIndex goal) const {
  {
    absl::MutexLock lock(&cache_->mu);
    if (auto table = cache_->time.Find(goal)) return table;
  }
  auto table = std::make_shared<const TimeTable>(
      ComputeTimeToGoal(map_, arc_ticks_, uniform_arcs_, goal, Blockages{}));
  absl::MutexLock lock(&cache_->mu);
  cache_->time.Add(goal, table, TimeEntries());
  return table;
}

int SippPlanner::Warm(const std::vector<NodeIndex>& goals, const std::function<bool()>& stop,
                      bool with_turns) const {
  const bool turns = with_turns && !motion_.turns_are_free();
  int made = 0;
  for (NodeIndex goal : goals) {
    if (stop()) break;
    {
      absl::MutexLock lock(&cache_->mu);
      if (cache_->time.Full(TimeEntries()) || (turns && cache_->turn.Full(TurnEntries()))) break;
    }
    (void)TimeToGoal(goal);
    if (turns) (void)TurnTimeToGoal(goal);
    ++made;
  }
  return made;
}

int SippPlanner::WarmStations(const std::function<bool()>& stop, bool with_turns) const {
  std::vector<NodeIndex> goals;
  absl::flat_hash_set<NodeIndex> seen;
  for (const map::Station& station : map_.stations()) {
    if (seen.insert(station.node).second) goals.push_back(station.node);
  }
  return Warm(goals, stop, with_turns);
}

std::shared_ptr<const SippPlanner::TurnTable> SippPlanner::TurnTimeToGoal(NodeIndex goal,
                                                                         const Blockages& blockages) const {
  if (!blockages.empty()) return std::make_shared<const TurnTable>(ComputeTurnTimeToGoal(goal, blockages));
  {
    absl::MutexLock lock(&cache_->mu);
    if (auto table = cache_->turn.Find(goal)) return table;
  }
  auto table = std::make_shared<const TurnTable>(ComputeTurnTimeToGoal(goal, blockages));
  absl::MutexLock lock(&cache_->mu);
  cache_->turn.Add(goal, table, TurnEntries());
  return table;
}

std::shared_ptr<const SippPlanner::TimeTable> SippPlanner::TimeToGoal(
    NodeIndex goal, const Blockages& blockages) const {
  if (blockages.empty()) return TimeToGoal(goal);
  return std::make_shared<const TimeTable>(
      ComputeTimeToGoal(map_, arc_ticks_, uniform_arcs_, goal, blockages));
}

absl::StatusOr<PlanResult> SippPlanner::Plan(const MissionRequest& request,
                                             const ReservationTable& table, PlannerMode mode,
                                             const Blockages& blockages,
                                             const SearchLimits& limits) const {
  if (!map_.Contains(request.start)) {
    return absl::InvalidArgumentError(absl::StrCat("[SippPlanner] start node index ",
                                                   request.start.value(), " is not in map '",
                                                   map_.name(), "'"));
  }
  if (request.stops.empty()) {
    return absl::InvalidArgumentError("[SippPlanner] a mission needs at least one stop");
  }
  if (request.stops.size() > static_cast<size_t>(kMaxStops)) {
    return absl::InvalidArgumentError(
        absl::StrCat("[SippPlanner] a mission has at most ", kMaxStops, " stops"));
  }
  for (const Stop& stop : request.stops) {
    if (!map_.Contains(stop.node)) {
      return absl::InvalidArgumentError(absl::StrCat("[SippPlanner] stop node index ",
                                                     stop.node.value(), " is not in map '",
                                                     map_.name(), "'"));
    }
    if (stop.service < 0) return absl::InvalidArgumentError("[SippPlanner] negative service time");
  }
  if (request.start_time < 0 || request.start_time >= limits.horizon) {
    return absl::InvalidArgumentError(absl::StrCat("[SippPlanner] start time ", request.start_time,
                                                   " ms is outside [0, horizon)"));
  }
  if (!(limits.heuristic_weight >= 1.0 && limits.heuristic_weight <= kMaxHeuristicWeight)) {
    return absl::InvalidArgumentError(absl::StrCat("[SippPlanner] heuristic weight ", limits.heuristic_weight,
                                                   " is not in [1, ", kMaxHeuristicWeight, "]"));
  }
  if (!(request.speed_factor > 0.0 && request.speed_factor <= 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("[SippPlanner] speed factor ", request.speed_factor,
                                                   " is not in (0, 1]"));
  }
  if (too_many_ways_in_) {
    return absl::InvalidArgumentError(absl::StrCat("[SippPlanner] map '", map_.name(),
                                                   "' has a node with 65533 or more ways in"));
  }
  if (table.num_resources() != map_.num_nodes() + map_.num_arcs()) {
    return absl::InvalidArgumentError("[SippPlanner] reservation table does not match the map");
  }

  PlanResult result;
  for (const Stop& stop : request.stops) {
    if (blockages.nodes.contains(stop.node)) {
      result.outcome = PlanOutcome::kUnreachable;
      result.reason = absl::StrCat("node '", map_.node(stop.node).id, "' is blocked");
      return result;
    }
  }
  // Travel times to every stop (the A* potential), which also tell whether
  // each stop can be reached from the previous one.
  const size_t num_stops = request.stops.size();
  std::vector<std::shared_ptr<const TimeTable>> to_stop;
  for (size_t s = 0; s < num_stops; ++s) to_stop.push_back(TimeToGoal(request.stops[s].node, blockages));
  NodeIndex from = request.start;
  for (size_t s = 0; s < num_stops; ++s) {
    if ((*to_stop[s])[from] == kUnreachableTime) {
      result.outcome = PlanOutcome::kUnreachable;
      result.reason = absl::StrCat("node '", map_.node(request.stops[s].node).id,
                                   "' cannot be reached from node '", map_.node(from).id, "'",
                                   blockages.empty() ? "" : " (with the blocked arcs and nodes)");
      return result;
    }
    from = request.stops[s].node;
  }
  if (mode == PlannerMode::kShortest) return PlanShortest(request, blockages, to_stop);

  const ResourceId start_r = table.NodeResource(request.start);
  const std::optional<size_t> start_gap = GapAt(table, start_r, request.start_time);
  if (!start_gap) {
    result.outcome = PlanOutcome::kNoRouteInWindow;
    result.reason = absl::StrCat("start node '", map_.node(request.start).id,
                                 "' is held by another forklift at the start time");
    return result;
  }
  const NodeIndex last_node = request.stops.back().node;
  if (request.park_at_end) {
    absl::Span<const Hold> last_holds = table.holds(table.NodeResource(last_node));
    if (!last_holds.empty() && last_holds.back().hi >= kForever &&
        last_holds.back().owner != request.forklift) {
      result.outcome = PlanOutcome::kNoRouteInWindow;
      result.reason = absl::StrCat("final node '", map_.node(last_node).id,
                                   "' is held for good by another forklift (parked there)");
      return result;
    }
  }

  const bool count_turns = mode == PlannerMode::kTimeWindowsManeuvers;
  // Departures happen on the time grid (see time_step()).
  const Ticks step = time_step_;
  const Ticks origin = request.start_time;
  auto RoundUp = [step, origin](Ticks t) {
    if (step <= 1) return t;
    const Ticks rel = t - origin;
    return origin + (rel + step - 1) / step * step;
  };
  const bool track_heading = count_turns || !motion_.turns_are_free();
  const double factor = request.speed_factor;
  // A slowed forklift keeps the same clearance in metres: its margin, and a
  // lead before each arrival, stretch with its speed (SlowedHolds).
  const SlowedHolds slowed = SlowedHoldsFor(margin_, factor);
  const Ticks margin_f = slowed.margin;
  const Ticks lead = slowed.lead;

  auto heading_of = [&](const Label& l, double* deg) -> bool {
    switch (l.heading) {
      case kHeadingFree: return false;
      case kHeadingStart: *deg = *request.start_heading_deg; return true;
      case kHeadingStation: *deg = *request.stops[l.stage - 1].heading_deg; return true;
      default: *deg = map_.moves_into(l.node)[l.heading].heading_deg; return true;
    }
  };
  // When turning takes time the potential counts the turns as well (at full
  // speed: a lower bound at any speed factor, and consistent).
  const bool turn_aware = track_heading && !motion_.turns_are_free();
  std::vector<std::shared_ptr<const TurnTable>> turn_to_stop;
  if (turn_aware) {
    for (size_t s = 0; s < num_stops; ++s) turn_to_stop.push_back(TurnTimeToGoal(request.stops[s].node, blockages));
  }
  // The turn-aware time from `v`, facing `deg` (turning free when unset), to
  // the goal of `to` (at most kUnreachableTime): the best way out from here.
  auto leave_time = [&](const TurnTable& to, NodeIndex v, NodeIndex goal, std::optional<double> deg) -> uint64_t {
    if (v == goal) return 0;
    uint64_t best = kUnreachableTime;
    const auto& moves = map_.moves_from(v);
    for (size_t mi = 0; mi < moves.size(); ++mi) {
      if (IsBlocked(blockages, moves[mi].arc, moves[mi].to)) continue;
      const uint32_t rest = to[TurnStateIndex(moves[mi].to, in_index_[v][mi])];
      if (rest == kUnreachableTime) continue;
      const Ticks turn = deg ? TurnTicks(*deg, moves[mi].heading_deg) : 0;
      best = std::min<uint64_t>(best, static_cast<uint64_t>(turn) + static_cast<uint64_t>(ArcTicks(moves[mi].arc)) + rest);
    }
    return best;
  };
  // The turn-aware time to the stop of `l.stage` (at most kUnreachableTime).
  auto turn_estimate = [&](const Label& l) -> uint64_t {
    const TurnTable& to = *turn_to_stop[l.stage];
    if (l.heading < kHeadingStation) return to[TurnStateIndex(l.node, l.heading)];
    double deg = 0.0;
    if (!heading_of(l, &deg)) return 0;
    return leave_time(to, l.node, request.stops[l.stage].node, deg);  // a station's or the start's heading
  };
  // A* potential: travel time to the next stop plus the rest of the chain,
  // each leg from its stop as the forklift leaves it (facing the station's
  // heading, or any way when the stop has none), turns included when they
  // take time.
  std::vector<Ticks> suffix(num_stops + 1, 0);
  for (size_t s = num_stops; s-- > 0;) {
    suffix[s] = request.stops[s].service + suffix[s + 1];
    if (s + 1 < num_stops) {
      uint64_t leg = (*to_stop[s + 1])[request.stops[s].node];
      if (turn_aware) {
        const uint64_t turning = leave_time(*turn_to_stop[s + 1], request.stops[s].node, request.stops[s + 1].node,
                                            request.stops[s].heading_deg);
        if (turning < kUnreachableTime) leg = std::max(leg, turning);
      }
      suffix[s] += static_cast<Ticks>(leg);
    }
  }
  auto estimate = [&](const Label& l) -> Ticks {
    if (l.stage == kTerminalStage) return 0;
    uint64_t d = (*to_stop[l.stage])[l.node];
    if (d == kUnreachableTime) return kForever;
    if (turn_aware) {
      const uint64_t turning = turn_estimate(l);
      if (turning >= kUnreachableTime) return kForever;
      d = std::max(d, turning);
    }
    return static_cast<Ticks>(d) + suffix[l.stage];
  };

  // The buffers of an earlier search (given back however this one ends).
  struct Lease {
    ScratchPool& pool;
    std::unique_ptr<ScratchPool::Buffers> buffers;
    ~Lease() { pool.Give(std::move(buffers)); }
  } lease{*scratch_, scratch_->Take()};
  std::vector<Label>& labels = lease.buffers->labels;
  std::vector<QueueEntry>& open = lease.buffers->open;  // a heap: its top is open.front()
  absl::flat_hash_map<StateKey, int32_t> states;
  states.reserve(lease.buffers->states);
  auto cmp = [count_turns](const QueueEntry& a, const QueueEntry& b) {
    if (a.f != b.f) return a.f > b.f;
    if (count_turns && a.turns != b.turns) return a.turns > b.turns;
    if (a.t != b.t) return a.t < b.t;  // deeper first
    return a.label > b.label;
  };

  const bool weighted = limits.heuristic_weight != 1.0;
  // Adds a label unless a label of the same state dominates it.
  auto push = [&](Label l) {
    const Ticks h = estimate(l);
    if (h >= kForever || l.t > limits.horizon) return;
    l.f = l.t + (weighted ? static_cast<Ticks>(limits.heuristic_weight * static_cast<double>(h)) : h);
    const StateKey key = MakeStateKey(l.stage, l.heading, l.node, l.gap);
    auto [it, inserted] = states.try_emplace(key, -1);
    // Walk the state's labels, unlinking the dead ones as we go.
    int32_t* link = &it->second;
    while (*link >= 0) {
      Label& other = labels[static_cast<size_t>(*link)];
      if (!other.dead) {
        if (other.t <= l.t && (!count_turns || other.turns <= l.turns)) return;  // dominated
        if (l.t <= other.t && (!count_turns || l.turns <= other.turns)) other.dead = true;
      }
      if (other.dead) {
        *link = other.next_in_state;
      } else {
        link = &other.next_in_state;
      }
    }
    l.next_in_state = it->second;
    const auto index = static_cast<int32_t>(labels.size());
    it->second = index;
    labels.push_back(l);
    open.push_back({l.f, l.turns, l.t, index});
    std::push_heap(open.begin(), open.end(), cmp);
  };

  {
    Label start;
    start.t = request.start_time;
    start.node = request.start;
    start.gap = static_cast<uint32_t>(*start_gap);
    start.heading = !track_heading ? kHeadingFree
                    : request.start_heading_deg ? kHeadingStart
                                                : kHeadingFree;
    push(start);
  }

  int32_t goal = -1;
  int64_t expansions = 0;
  // Legs in turn: labels of legs before this one wait in `deferred` and go
  // back to the queue only when it runs dry.
  uint8_t min_stage = 0;
  std::vector<QueueEntry>& deferred = lease.buffers->deferred;
  while (!open.empty() || !deferred.empty()) {
    if (open.empty()) {
      open.swap(deferred);
      std::make_heap(open.begin(), open.end(), cmp);
      min_stage = 0;
    }
    std::pop_heap(open.begin(), open.end(), cmp);
    const QueueEntry top = open.back();
    open.pop_back();
    const Label cur = labels[static_cast<size_t>(top.label)];
    if (cur.dead) continue;
    if (cur.stage < min_stage) {
      deferred.push_back(top);
      continue;
    }
    if (cur.stage == kTerminalStage) {
      goal = top.label;
      break;
    }
    if (limits.legs_in_turn) min_stage = cur.stage;
    if (++expansions > limits.max_expansions ||
        ((expansions & 4095) == 0 && absl::Now() > limits.deadline)) {
      result.outcome = PlanOutcome::kGaveUp;
      result.reason = expansions > limits.max_expansions
                          ? absl::StrCat("expansion budget of ", limits.max_expansions, " spent")
                          : "planning deadline passed";
      result.stats = {expansions, static_cast<int64_t>(labels.size())};
      return result;
    }
    const ResourceId vr = table.NodeResource(cur.node);
    const Interval vgap = Gap(table.holds(vr), cur.gap);
    const Ticks latest_departure = vgap.hi >= kForever ? kForever : vgap.hi - margin_f;
    double cur_heading = 0.0;
    const bool has_heading = heading_of(cur, &cur_heading);
    // Nothing happens before the forklift is ready (a stall).
    const Ticks cur_t = std::max(cur.t, request.ready);

    // Serve the next stop here.
    const Stop& stop = request.stops[cur.stage];
    if (cur.node == stop.node) {
      Label next = cur;
      next.parent = top.label;
      next.arc = map::kNoArc;
      next.next_in_state = -1;
      next.dead = false;
      Ticks turn = 0;
      if (stop.heading_deg && track_heading) {
        if (has_heading) {
          turn = TurnTicks(cur_heading, *stop.heading_deg, factor);
          if (map::HeadingDeltaDeg(cur_heading, *stop.heading_deg) > kTurnThresholdDeg) ++next.turns;
        }
        next.heading = kHeadingStation;
      }
      next.t = cur_t + turn + stop.service;
      const bool last = cur.stage + 1u == num_stops;
      const bool fits = next.t <= latest_departure && (!last || !request.park_at_end || vgap.hi >= kForever);
      if (fits) {
        next.stage = last ? kTerminalStage : static_cast<uint8_t>(cur.stage + 1);
        push(next);
      }
    }

    const auto& moves = map_.moves_from(cur.node);
    for (size_t mi = 0; mi < moves.size(); ++mi) {
      const map::Move& move = moves[mi];
      if (IsBlocked(blockages, move.arc, move.to)) continue;
      Ticks turn = 0;
      bool turned = false;
      if (has_heading) {
        turn = TurnTicks(cur_heading, move.heading_deg, factor);
        turned = map::HeadingDeltaDeg(cur_heading, move.heading_deg) > kTurnThresholdDeg;
      }
      const Ticks dur = ArcTicks(move.arc, factor);
      Ticks depart = RoundUp(cur_t + turn);
      if (depart > latest_departure) continue;
      const ResourceId ur = table.NodeResource(move.to);
      const ResourceId ar = table.ArcResource(move.arc);
      absl::Span<const Hold> uholds = table.holds(ur);
      absl::Span<const Hold> aholds = table.holds(ar);
      Ticks arrive = depart + dur;
      // The node must be free from `lead` before the arrival on.
      size_t j = table.FirstEndingAtOrAfter(ur, arrive - lead);
      if (j < uholds.size() && uholds[j].lo <= arrive) ++j;  // hold j overlaps [arrive - lead, arrive]
      const uint16_t in_key = track_heading ? in_index_[cur.node][mi] : kHeadingFree;
      for (; j <= uholds.size(); ++j) {
        const Interval ugap = Gap(uholds, j);
        if (ugap.lo > latest_departure + dur) break;
        arrive = std::max(arrive, ugap.lo + lead);
        depart = RoundUp(arrive - dur);
        arrive = depart + dur;
        // Push the departure past every arc hold it would overlap.
        for (size_t k = table.FirstEndingAtOrAfter(ar, depart);
             k < aholds.size() && aholds[k].lo <= arrive - 1 + margin_f;) {
          depart = RoundUp(aholds[k].hi + 1);
          arrive = depart + dur;
          k = table.FirstEndingAtOrAfter(ar, depart);
        }
        if (depart > latest_departure) break;
        const Ticks ugap_last = ugap.hi >= kForever ? kForever : ugap.hi - margin_f;
        if (arrive > ugap_last) continue;  // try a later safe interval of `to`
        Label next;
        next.t = arrive;
        next.parent = top.label;
        next.arc = move.arc;
        next.node = move.to;
        next.gap = static_cast<uint32_t>(j);
        next.turns = static_cast<uint16_t>(cur.turns + (turned ? 1 : 0));
        next.stage = cur.stage;
        next.heading = in_key;
        push(next);
      }
    }
  }
  result.stats = {expansions, static_cast<int64_t>(labels.size())};
  lease.buffers->states = states.size();
  if (goal < 0) {
    result.outcome = PlanOutcome::kNoRouteInWindow;
    result.reason = absl::StrCat("no conflict-free route to node '", map_.node(last_node).id,
                                 "' before the horizon of ", TicksToSeconds(limits.horizon),
                                 " s: the time windows of other forklifts close every way");
    return result;
  }

  // Rebuild the route from the parent chain.
  std::vector<int32_t> chain;
  for (int32_t i = goal; i >= 0; i = labels[static_cast<size_t>(i)].parent) chain.push_back(i);
  std::reverse(chain.begin(), chain.end());
  Route& route = result.route;
  for (size_t c = 0; c < chain.size(); ++c) {
    const Label& l = labels[static_cast<size_t>(chain[c])];
    if (c == 0) {
      route.steps.push_back({l.node, l.t, l.t, -1});
    } else if (l.arc != map::kNoArc) {
      route.steps.back().depart = l.t - ArcTicks(l.arc, factor);
      route.steps.push_back({l.node, l.t, l.t, -1});
    } else {  // served a stop: the stage before this label
      const Label& prev = labels[static_cast<size_t>(l.parent)];
      route.steps.back().stop = prev.stage;
      route.steps.back().depart = l.t;
      route.leg_ends.push_back(route.steps.size() - 1);
    }
  }
  route.turns = CountTurns(map_, route, request.start_heading_deg, request.stops);
  result.outcome = PlanOutcome::kFeasible;
  return result;
}

absl::StatusOr<PlanResult> SippPlanner::PlanShortest(
    const MissionRequest& request, const Blockages& blockages,
    const std::vector<std::shared_ptr<const TimeTable>>& to_stop) const {
  PlanResult result;
  // The path: per leg, follow the travel-time table down to the stop.
  struct PathNode {
    NodeIndex node;
    map::ArcIndex arc_in;
    int stop;
  };
  std::vector<PathNode> path{{request.start, map::kNoArc, -1}};
  for (size_t s = 0; s < request.stops.size(); ++s) {
    const NodeIndex goal = request.stops[s].node;
    const TimeTable& dist = *to_stop[s];
    NodeIndex v = path.back().node;
    while (v != goal) {
      const uint32_t dv = dist[v];
      bool moved = false;
      for (const map::Move& m : map_.moves_from(v)) {
        if (IsBlocked(blockages, m.arc, m.to)) continue;
        const uint32_t du = dist[m.to];
        if (du != kUnreachableTime && du + static_cast<uint32_t>(arc_ticks_[m.arc]) == dv) {
          path.push_back({m.to, m.arc, -1});
          v = m.to;
          moved = true;
          break;
        }
      }
      if (!moved) return absl::InternalError("[SippPlanner] broken travel-time table");
    }
    path.back().stop = static_cast<int>(s);
  }
  // Time it with the motion model: turns, service, arcs.
  Route& route = result.route;
  std::optional<double> heading = request.start_heading_deg;
  Ticks t = std::max(request.start_time, request.ready);
  auto turn_to = [&](double h) {
    if (heading) t += TurnTicks(*heading, h, request.speed_factor);
    heading = h;
  };
  for (size_t k = 0; k < path.size(); ++k) {
    RouteStep step{path[k].node, k == 0 ? request.start_time : t, t, path[k].stop};
    if (k > 0) heading = map::HeadingDeg(map_.node(path[k - 1].node), map_.node(path[k].node));
    if (path[k].stop >= 0) {
      const Stop& stop = request.stops[static_cast<size_t>(path[k].stop)];
      if (stop.heading_deg) turn_to(*stop.heading_deg);
      t += stop.service;
      route.leg_ends.push_back(route.steps.size());
    }
    if (k + 1 < path.size()) {
      turn_to(map::HeadingDeg(map_.node(path[k].node), map_.node(path[k + 1].node)));
    }
    step.depart = t;
    route.steps.push_back(step);
    if (k + 1 < path.size()) t += ArcTicks(path[k + 1].arc_in, request.speed_factor);
  }
  route.turns = CountTurns(map_, route, request.start_heading_deg, request.stops);
  result.outcome = PlanOutcome::kFeasible;
  return result;
}

int CountTurns(const map::WarehouseMap& map, const Route& route,
               std::optional<double> start_heading_deg, const std::vector<Stop>& stops) {
  int turns = 0;
  std::optional<double> heading = start_heading_deg;
  auto turn_to = [&](double h) {
    if (heading && map::HeadingDeltaDeg(*heading, h) > kTurnThresholdDeg) ++turns;
    heading = h;
  };
  for (size_t k = 0; k < route.steps.size(); ++k) {
    const RouteStep& step = route.steps[k];
    if (k > 0) heading = map::HeadingDeg(map.node(route.steps[k - 1].node), map.node(step.node));
    if (step.stop >= 0 && static_cast<size_t>(step.stop) < stops.size() &&
        stops[static_cast<size_t>(step.stop)].heading_deg) {
      turn_to(*stops[static_cast<size_t>(step.stop)].heading_deg);
    }
    if (k + 1 < route.steps.size()) {
      turn_to(map::HeadingDeg(map.node(step.node), map.node(route.steps[k + 1].node)));
    }
  }
  return turns;
}

SlowedHolds SlowedHoldsFor(Ticks margin, double speed_factor) {
  const Ticks stretched = SippPlanner::Slowed(margin, speed_factor);
  return {stretched, stretched - margin};
}

absl::Status ReserveRoute(const Route& route, OwnerId forklift, const SippPlanner& planner,
                          bool park, ReservationTable& table, double speed_factor) {
  struct Want {
    ResourceId r;
    Ticks lo;
    Ticks hi;
  };
  std::vector<Want> wants;
  wants.reserve(route.steps.size() * 2);
  const map::WarehouseMap& map = planner.map();
  const SlowedHolds slowed = SlowedHoldsFor(planner.margin(), speed_factor);
  const Ticks m = slowed.margin;
  for (size_t k = 0; k < route.steps.size(); ++k) {
    const RouteStep& s = route.steps[k];
    const bool last = k + 1 == route.steps.size();
    wants.push_back({table.NodeResource(s.node), k == 0 ? s.arrive : s.arrive - slowed.lead,
                     last && park ? kForever : s.depart + m});
    if (!last) {
      const std::optional<map::ArcIndex> arc = map.FindArc(s.node, route.steps[k + 1].node);
      if (!arc) {
        return absl::InvalidArgumentError(absl::StrCat("[ReserveRoute] no arc between '",
                                                       map.node(s.node).id, "' and '",
                                                       map.node(route.steps[k + 1].node).id, "'"));
      }
      const Ticks lo = s.depart;
      const Ticks hi = route.steps[k + 1].arrive - 1 + m;
      if (lo <= hi) wants.push_back({table.ArcResource(*arc), lo, hi});
    }
  }
  for (const Want& w : wants) {
    const std::vector<Hold> clash = table.Conflicts(w.r, w.lo, w.hi, forklift);
    if (!clash.empty()) {
      return absl::AlreadyExistsError(absl::StrCat(
          "[ReserveRoute] resource ", w.r.value(), " is held by forklift #", clash.front().owner.value(),
          " during [", TicksToSeconds(clash.front().lo), ", ", TicksToSeconds(clash.front().hi),
          "] s"));
    }
  }
  for (const Want& w : wants) {
    absl::Status status = table.Reserve(w.r, w.lo, w.hi, forklift);
    if (!status.ok()) return absl::InternalError(status.message());  // checked above
  }
  return absl::OkStatus();
}

}  // namespace forklane::routing
