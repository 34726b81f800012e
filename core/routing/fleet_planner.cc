#include "core/routing/fleet_planner.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <numeric>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"

namespace forklane::routing {
namespace {

Ticks SumOfCosts(const std::vector<Route>& routes, const std::vector<BatchItem>& items) {
  Ticks sum = 0;
  for (size_t i = 0; i < routes.size(); ++i) {
    if (!routes[i].empty()) sum += routes[i].end_time() - items[i].start_time;
  }
  return sum;
}

}  // namespace

absl::string_view PriorityRuleName(PriorityRule rule) {
  switch (rule) {
    case PriorityRule::kGivenOrder: return "given";
    case PriorityRule::kLongestFirst: return "longest-first";
    case PriorityRule::kShortestFirst: return "shortest-first";
  }
  return "given";
}

std::optional<PriorityRule> ParsePriorityRule(absl::string_view name) {
  for (PriorityRule r :
       {PriorityRule::kGivenOrder, PriorityRule::kLongestFirst, PriorityRule::kShortestFirst}) {
    if (PriorityRuleName(r) == name) return r;
  }
  return std::nullopt;
}

FleetPlanner::FleetPlanner(const map::WarehouseMap& map, const map::MotionModel& motion)
    : map_(map), motion_(motion), planner_(map, motion), table_(map.num_nodes(), map.num_arcs()) {}

std::optional<OwnerId> FleetPlanner::FindForklift(absl::string_view id) const {
  const auto it = by_id_.find(std::string(id));
  if (it == by_id_.end()) return std::nullopt;
  return it->second;
}

Ticks FleetPlanner::HoldWhileFree(OwnerId f, map::NodeIndex node, Ticks from, Ticks until) {
  const ResourceId r = table_.NodeResource(node);
  Ticks end = until;
  for (const Hold& h : table_.Conflicts(r, from, end, f)) end = std::min(end, h.lo - 1);
  if (end < from || !table_.Reserve(r, from, end, f).ok()) return from - 1;
  return end;
}

std::vector<OwnerId> FleetPlanner::Blockers(OwnerId f, map::NodeIndex start, Ticks t,
                                            const std::vector<Stop>& stops) const {
  std::vector<OwnerId> found = OthersHolding(start, t, f);
  auto add = [&](OwnerId o) {
    if (o != f && std::find(found.begin(), found.end(), o) == found.end()) found.push_back(o);
  };
  // Along the turn-free shortest path: whoever parks on it for good, and
  // whoever ever holds one of the stops.
  map::NodeIndex v = start;
  for (const Stop& stop : stops) {
    for (const Hold& h : table_.Conflicts(table_.NodeResource(stop.node), t, kForever, f)) add(h.owner);
    const std::shared_ptr<const SippPlanner::TimeTable> dist = planner_.TimeToGoal(stop.node);
    while (v != stop.node && (*dist)[v] != SippPlanner::kUnreachableTime) {
      map::NodeIndex next = v;
      for (const map::Move& m : map_.moves_from(v)) {
        const uint32_t du = (*dist)[m.to];
        if (du != SippPlanner::kUnreachableTime &&
            du + static_cast<uint32_t>(planner_.ArcTicks(m.arc)) == (*dist)[v]) {
          next = m.to;
          break;
        }
      }
      if (next == v) break;
      v = next;
      absl::Span<const Hold> holds = table_.holds(table_.NodeResource(v));
      if (!holds.empty() && holds.back().hi >= kForever) add(holds.back().owner);
    }
  }
  return found;
}

std::vector<OwnerId> FleetPlanner::OthersHolding(map::NodeIndex node, Ticks from, OwnerId f) const {
  std::vector<OwnerId> owners;
  for (const Hold& h : table_.Conflicts(table_.NodeResource(node), from, kForever, f)) {
    if (std::find(owners.begin(), owners.end(), h.owner) == owners.end()) owners.push_back(h.owner);
  }
  return owners;
}

void FleetPlanner::RegrowParkedHolds(OwnerId except) {
  for (OwnerId f : forklift_indices()) {
    Forklift& fl = forklifts_[f];
    if (f == except || fl.retired || !fl.route.empty() || fl.held_until >= fl.park_until || fl.held_until < fl.since) continue;
    const Ticks from = fl.held_until + 1;
    const Ticks end = HoldWhileFree(f, fl.node, from, fl.park_until);
    if (end >= from) fl.held_until = end;
  }
}

absl::Status FleetPlanner::Park(OwnerId f, map::NodeIndex node, Ticks t, std::optional<Ticks> until) {
  Forklift& fl = forklifts_[f];
  fl.node = node;
  fl.since = t;
  fl.route = Route{};
  // Hold as long as nobody else needs the node (for good when it is free).
  fl.park_until = until.value_or(kForever);
  fl.held_until = HoldWhileFree(f, node, t, fl.park_until);
  if (fl.held_until < t) {
    return absl::AlreadyExistsError(absl::StrCat("node '", map_.node(node).id,
                                                 "' is held by another forklift at ",
                                                 TicksToSeconds(t), " s"));
  }
  return absl::OkStatus();
}

absl::StatusOr<OwnerId> FleetPlanner::AddForklift(std::string id, map::NodeIndex node, Ticks t,
                                                  std::optional<double> heading_deg,
                                                  std::optional<Ticks> hold_until) {
  if (!map_.Contains(node)) {
    return absl::InvalidArgumentError(absl::StrCat("forklift '", id, "': node index ", node.value(),
                                                   " is not in map '", map_.name(), "'"));
  }
  const auto known = by_id_.find(id);
  if (known != by_id_.end() && !forklifts_[known->second].retired) {
    return absl::AlreadyExistsError(absl::StrCat("forklift '", id, "' is already registered"));
  }
  const ResourceId r = table_.NodeResource(node);
  if (!table_.Conflicts(r, t, t).empty()) {
    return absl::AlreadyExistsError(absl::StrCat("forklift '", id, "': node '", map_.node(node).id,
                                                 "' is held by another forklift at ",
                                                 TicksToSeconds(t), " s"));
  }
  OwnerId f(0);
  if (known != by_id_.end()) {  // back in service
    f = known->second;
    forklifts_[f] = Forklift{std::move(id), node, t, heading_deg, {}, {}, std::nullopt};
  } else {
    f = forklifts_.end_index();
    by_id_.emplace(id, f);
    forklifts_.push_back(Forklift{std::move(id), node, t, heading_deg, {}, {}, std::nullopt});
  }
  FL_RETURN_IF_ERROR(Park(f, node, t, hold_until));
  return f;
}

absl::Status FleetPlanner::SetSpeedFactor(OwnerId forklift, double speed_factor) {
  if (!Contains(forklift)) {
    return absl::NotFoundError(absl::StrCat("unknown forklift #", forklift.value()));
  }
  if (!(speed_factor > 0.0 && speed_factor <= 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("forklift '", forklift_id(forklift), "': speed factor ",
                                                   speed_factor, " is not in (0, 1]"));
  }
  forklifts_[forklift].speed_factor = speed_factor;
  return absl::OkStatus();
}

absl::Status FleetPlanner::Retire(OwnerId forklift) {
  if (!Contains(forklift)) {
    return absl::NotFoundError(absl::StrCat("unknown forklift #", forklift.value()));
  }
  Forklift& fl = forklifts_[forklift];
  table_.ReleaseAll(forklift);
  fl.route = Route{};
  fl.stops.clear();
  fl.retired = true;
  RegrowParkedHolds(forklift);
  return absl::OkStatus();
}

absl::Status FleetPlanner::TakeBackMission(OwnerId forklift, map::NodeIndex node, Ticks t, bool for_good) {
  if (!Contains(forklift)) {
    return absl::NotFoundError(absl::StrCat("unknown forklift #", forklift.value()));
  }
  Forklift& fl = forklifts_[forklift];
  if (fl.retired) {
    return absl::FailedPreconditionError(absl::StrCat("forklift '", fl.id, "' is out of service"));
  }
  if (!map_.Contains(node)) {
    return absl::InvalidArgumentError(absl::StrCat("forklift '", fl.id, "': node index ", node.value(),
                                                   " is not in map '", map_.name(), "'"));
  }
  const std::vector<Hold> held = table_.Conflicts(table_.NodeResource(node), t, for_good ? kForever : t, forklift);
  if (!held.empty()) {
    return absl::AlreadyExistsError(absl::StrCat("forklift '", fl.id, "': node '", map_.node(node).id,
                                                 "' is held by forklift '", forklifts_[held.front().owner].id,
                                                 "' from ", TicksToSeconds(std::max(t, held.front().lo)), " s"));
  }
  table_.ReleaseAll(forklift);
  RegrowParkedHolds(forklift);
  fl.stops.clear();
  fl.failure.reset();
  return Park(forklift, node, t, std::nullopt);
}

std::optional<double> FleetPlanner::ArrivalHeading(const Route& route, size_t step,
                                                   std::optional<double> start_heading) const {
  if (step == 0) return start_heading;
  return map::HeadingDeg(map_.node(route.steps[step - 1].node), map_.node(route.steps[step].node));
}

Ticks FleetPlanner::MissionLowerBound(map::NodeIndex start, const std::vector<Stop>& stops) const {
  Ticks total = 0;
  map::NodeIndex from = start;
  for (const Stop& s : stops) {
    const uint32_t d = (*planner_.TimeToGoal(s.node))[from];
    total += (d == SippPlanner::kUnreachableTime ? kForever / 1024 : d) + s.service;
    from = s.node;
  }
  return total;
}

size_t FleetPlanner::AdvanceClock(Ticks now) {
  if (now <= clock_) return 0;
  clock_ = now;
  if (pruned_at_ != kNoTime && clock_ - pruned_at_ < kPruneEvery) return 0;
  pruned_at_ = clock_;
  return table_.PruneBefore(clock_ - kPruneMargin);
}

absl::StatusOr<PlanResult> FleetPlanner::PlanMission(OwnerId forklift, std::vector<Stop> stops,
                                                     Ticks start_time, PlannerMode mode,
                                                     const SearchLimits& limits) {
  if (!Contains(forklift)) {
    return absl::NotFoundError(absl::StrCat("unknown forklift #", forklift.value()));
  }
  Forklift& fl = forklifts_[forklift];
  if (fl.retired) {
    return absl::FailedPreconditionError(absl::StrCat("forklift '", fl.id, "' is out of service"));
  }
  const Ticks free_from = fl.route.empty() ? fl.since : fl.route.end_time();
  if (start_time < free_from) {
    return absl::InvalidArgumentError(
        absl::StrCat("forklift '", fl.id, "' cannot start a mission at ", TicksToSeconds(start_time),
                     " s: it is busy until ", TicksToSeconds(free_from), " s"));
  }
  const map::NodeIndex start = fl.route.empty() ? fl.node : fl.route.steps.back().node;
  const std::optional<double> heading =
      fl.route.empty() ? fl.heading_deg : ArrivalHeading(fl.route, fl.route.steps.size() - 1, fl.heading_deg);
  if (stops.empty()) {
    return absl::InvalidArgumentError(absl::StrCat("forklift '", fl.id, "': a mission needs a stop"));
  }

  // Release its parked hold from the start time, then plan around the rest.
  table_.ReleaseAfter(forklift, start_time - 1);
  RegrowParkedHolds(forklift);
  MissionRequest request{forklift, start, start_time, heading, stops, true};
  request.speed_factor = fl.speed_factor;
  absl::StatusOr<PlanResult> result = planner_.Plan(request, table_, mode, blockages_, limits);
  if (result.ok() && result->outcome == PlanOutcome::kFeasible) {
    if (mode != PlannerMode::kShortest) {
      FL_RETURN_IF_ERROR(ReserveRoute(result->route, forklift, planner_, true, table_, fl.speed_factor));
    }
    fl.route = result->route;
    fl.route_speed_factor = fl.speed_factor;
    fl.stops = std::move(stops);
    fl.node = result->route.steps.back().node;
    fl.heading_deg = heading;
    fl.since = start_time;
    fl.failure.reset();
    return result;
  }
  // Put the parked hold back: the forklift still stands where it was.
  if (fl.route.empty()) {
    (void)Park(forklift, start, start_time, std::nullopt);
  } else {
    (void)ReserveRoute(fl.route, forklift, planner_, true, table_, fl.route_speed_factor);
  }
  if (result.ok()) fl.failure = result->reason;
  return result;
}

absl::StatusOr<BatchResult> FleetPlanner::PlanBatch(const std::vector<BatchItem>& items,
                                                    const BatchOptions& options) {
  for (const BatchItem& item : items) {
    if (!Contains(item.forklift)) {
      return absl::NotFoundError(absl::StrCat("unknown forklift #", item.forklift.value()));
    }
    const Forklift& fl = forklifts_[item.forklift];
    if (!fl.route.empty() || item.start_time < fl.since) {
      return absl::InvalidArgumentError(absl::StrCat(
          "forklift '", fl.id, "' must be parked and registered before its batch start time"));
    }
  }
  const size_t n = items.size();
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  if (options.priority != PriorityRule::kGivenOrder) {
    std::vector<Ticks> bound(n);
    for (size_t i = 0; i < n; ++i) {
      bound[i] = MissionLowerBound(forklifts_[items[i].forklift].node, items[i].stops);
    }
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      return options.priority == PriorityRule::kLongestFirst ? bound[a] > bound[b] : bound[a] < bound[b];
    });
  }
  // Where each forklift stands: kept so that every pass starts alike.
  std::vector<map::NodeIndex> start_node(n);
  std::vector<Ticks> since(n);
  for (size_t i = 0; i < n; ++i) {
    start_node[i] = forklifts_[items[i].forklift].node;
    since[i] = forklifts_[items[i].forklift].since;
  }
  auto reset = [&]() {
    for (size_t i = 0; i < n; ++i) {
      Forklift& fl = forklifts_[items[i].forklift];
      table_.ReleaseAll(items[i].forklift);
      fl.route = Route{};
      fl.node = start_node[i];
      fl.since = since[i];
      // At the batch start every forklift stands on its start node.
      (void)table_.Reserve(table_.NodeResource(start_node[i]), since[i], items[i].start_time,
                           items[i].forklift);
    }
  };

  BatchResult best;
  std::vector<Route> best_routes;
  Ticks best_cost = kForever;
  SearchLimits limits = options.limits;
  limits.deadline = options.deadline;
  int64_t expansions = 0;
  for (int pass = 0;; ++pass) {
    reset();
    BatchResult current;
    current.outcomes.assign(n, PlanOutcome::kFeasible);
    current.reasons.assign(n, "");
    current.order = order;
    std::vector<Route> routes(n);
    std::vector<size_t> failed;
    // A forklift left standing (no mission, or not planned) holds its node
    // for good; forklifts of this batch already routed through that node are
    // planned again, around it.
    absl::flat_hash_map<OwnerId, size_t> item_of;
    for (size_t i = 0; i < n; ++i) item_of[items[i].forklift] = i;
    std::deque<size_t> queue(order.begin(), order.end());
    int attempts = static_cast<int>(n);
    std::vector<bool> repaired(n, false);
    // Takes a planned forklift's route out; it is planned again later.
    auto evict = [&](size_t j) {
      const OwnerId other = items[j].forklift;
      table_.ReleaseAll(other);
      (void)table_.Reserve(table_.NodeResource(start_node[j]), since[j], items[j].start_time, other);
      routes[j] = Route{};
      --current.planned;
      queue.push_back(j);
      ++attempts;
    };
    auto stand_still = [&](size_t i) {
      const Ticks t = since[i];
      const OwnerId f = items[i].forklift;
      const map::NodeIndex at = forklifts_[f].node;
      if (options.mode != PlannerMode::kShortest) {
        for (OwnerId other : OthersHolding(at, t, f)) {
          const auto it = item_of.find(other);
          if (it != item_of.end() && !routes[it->second].empty()) evict(it->second);
        }
      }
      table_.ReleaseAll(f);
      (void)Park(f, at, t, std::nullopt);
    };
    int done = 0;
    while (!queue.empty()) {
      const size_t i = queue.front();
      queue.pop_front();
      const BatchItem& item = items[i];
      Forklift& fl = forklifts_[item.forklift];
      if (item.stops.empty()) {
        stand_still(i);
        ++current.planned;
      } else {
        table_.ReleaseAll(item.forklift);
        if (item.start_time > since[i]) {
          (void)table_.Reserve(table_.NodeResource(fl.node), since[i], item.start_time - 1, item.forklift);
        }
        MissionRequest request{item.forklift, fl.node, item.start_time, fl.heading_deg, item.stops, true};
        request.speed_factor = fl.speed_factor;
        FL_ASSIGN_OR_RETURN(PlanResult r, planner_.Plan(request, table_, options.mode, blockages_, limits));
        expansions += r.stats.expansions;
        current.outcomes[i] = r.outcome;
        if (r.outcome == PlanOutcome::kFeasible) {
          if (options.mode != PlannerMode::kShortest) {
            FL_RETURN_IF_ERROR(ReserveRoute(r.route, item.forklift, planner_, true, table_, fl.speed_factor));
          }
          routes[i] = std::move(r.route);
          ++current.planned;
        } else if (options.local_repair && options.mode != PlannerMode::kShortest && !repaired[i]) {
          // Local repair, once per forklift and pass: take the forklifts in its
          // way out, plan it next, and plan them again after it.
          repaired[i] = true;
          for (OwnerId other : Blockers(item.forklift, fl.node, item.start_time, item.stops)) {
            const auto it = item_of.find(other);
            if (it != item_of.end() && !routes[it->second].empty()) evict(it->second);
          }
          queue.push_front(i);
          ++attempts;
        } else {
          current.reasons[i] = r.reason;
          failed.push_back(i);
          stand_still(i);
        }
      }
      ++done;
      if (options.progress) options.progress(done, attempts, pass);
    }
    const Ticks cost = SumOfCosts(routes, items);
    if (best_routes.empty() || current.planned > best.planned ||
        (current.planned == best.planned && cost < best_cost)) {
      best = current;
      best.restarts = pass;
      best_routes = routes;
      best_cost = cost;
    }
    if (failed.empty() || pass >= options.max_restarts || absl::Now() > options.deadline) {
      const bool last_is_best = best.order == order && best.restarts == pass;
      if (!last_is_best) {  // re-install the best pass
        reset();
        for (size_t i = 0; i < n; ++i) {
          if (best_routes[i].empty()) continue;
          table_.ReleaseAll(items[i].forklift);
          if (options.mode != PlannerMode::kShortest) {
            const double factor = forklifts_[items[i].forklift].speed_factor;
            FL_RETURN_IF_ERROR(ReserveRoute(best_routes[i], items[i].forklift, planner_, true, table_, factor));
          }
        }
        for (size_t i = 0; i < n; ++i) {
          if (best_routes[i].empty() && !items[i].stops.empty()) {
            table_.ReleaseAll(items[i].forklift);
            (void)Park(items[i].forklift, start_node[i], items[i].start_time, std::nullopt);
          }
        }
      }
      best.restarts = pass;
      break;
    }
    // Promote the forklifts that failed, keep the others' relative order.
    std::vector<size_t> next(failed);
    for (size_t i : order) {
      if (std::find(failed.begin(), failed.end(), i) == failed.end()) next.push_back(i);
    }
    order = std::move(next);
  }
  for (size_t i = 0; i < n; ++i) {
    Forklift& fl = forklifts_[items[i].forklift];
    if (!best_routes[i].empty()) {
      fl.route = std::move(best_routes[i]);
      fl.route_speed_factor = fl.speed_factor;
      fl.stops = items[i].stops;
      fl.node = fl.route.steps.back().node;
      fl.failure.reset();
    } else if (!items[i].stops.empty()) {
      fl.route = Route{};
      fl.node = start_node[i];
      fl.failure = best.reasons[i];
    }
  }
  best.expansions = expansions;
  return best;
}

absl::StatusOr<ReplanReport> FleetPlanner::Replan(OwnerId forklift, map::NodeIndex node, Ticks now,
                                                  std::optional<double> heading_deg, int next_stop,
                                                  std::optional<map::ArcIndex> faulty_arc,
                                                  const ReplanStart& start, const SearchLimits& limits) {
  if (!Contains(forklift)) {
    return absl::NotFoundError(absl::StrCat("unknown forklift #", forklift.value()));
  }
  if (!map_.Contains(node)) {
    return absl::InvalidArgumentError(
        absl::StrCat("node index ", node.value(), " is not in the map"));
  }
  Forklift& fl = forklifts_[forklift];
  if (fl.retired) {
    return absl::FailedPreconditionError(absl::StrCat("forklift '", fl.id, "' is out of service"));
  }
  if (fl.route.empty() || next_stop < fl.route.first_stop ||
      static_cast<size_t>(next_stop) >= fl.stops.size()) {
    return absl::InvalidArgumentError(absl::StrCat("forklift '", fl.id, "' has no stop #", next_stop,
                                                   " left in its mission"));
  }
  if (faulty_arc) {
    if (!map_.Contains(*faulty_arc)) {
      return absl::InvalidArgumentError(
          absl::StrCat("arc index ", faulty_arc->value(), " is not in the map"));
    }
  }
  if (start.arriving_on) {
    if (!map_.Contains(*start.arriving_on)) {
      return absl::InvalidArgumentError(
          absl::StrCat("arc index ", start.arriving_on->value(), " is not in the map"));
    }
    const map::Arc& on = map_.arc(*start.arriving_on);
    if (on.from != node && on.to != node) {
      return absl::InvalidArgumentError(absl::StrCat("forklift '", fl.id, "' cannot be on its way to node '",
                                                     map_.node(node).id, "' along arc '", map_.node(on.from).id,
                                                     "' -> '", map_.node(on.to).id, "'"));
    }
    if (!(start.remaining_m >= 0.0) || !std::isfinite(start.remaining_m)) {
      return absl::InvalidArgumentError(absl::StrCat("forklift '", fl.id, "': remaining distance ",
                                                     start.remaining_m, " m is not a length"));
    }
  }
  if (faulty_arc) BlockArc(*faulty_arc);
  // When the new route starts at `node`: at once, or when the forklift gets
  // there along the arc it is on (after its stall, if stalled).
  const Ticks ready = std::max(now, start.ready);
  Ticks t0 = now;
  if (start.arriving_on) {
    const map::Arc& on = map_.arc(*start.arriving_on);
    const double fraction = on.length > 0.0 ? std::min(1.0, start.remaining_m / on.length) : 0.0;
    t0 = ready + static_cast<Ticks>(std::ceil(
                     fraction * static_cast<double>(planner_.ArcTicks(*start.arriving_on, fl.speed_factor))));
  }
  // Standing at `node`, it may still be stalled there.
  const Ticks leave = start.arriving_on ? t0 : ready;
  const Route old = fl.route;
  const size_t num_stops = fl.stops.size();
  ReplanReport report;
  report.start = t0;
  table_.ReleaseAll(forklift);
  RegrowParkedHolds(forklift);

  // `fresh` is the new route; while later sub-routes are settled, none of it
  // is reserved, so that a sub-route replanned from a stop can start there.
  Route fresh;
  // A sub-route ending at the mission's last stop must be able to park there.
  auto plan_leg = [&](map::NodeIndex from, Ticks t, std::optional<double> h,
                      std::vector<Stop> stops, bool park, Ticks not_before) -> absl::StatusOr<PlanResult> {
    MissionRequest request{forklift, from, t, h, std::move(stops), park};
    request.ready = not_before;
    request.speed_factor = fl.speed_factor;
    return planner_.Plan(request, table_, PlannerMode::kTimeWindowsManeuvers, blockages_, limits);
  };
  // The arc it is still on stays held until it reaches `node`.
  auto hold_approach = [&](ReplanReport& r) {
    if (start.arriving_on) {
      HoldArcWhileFree(forklift, *start.arriving_on, now,
                       t0 - 1 + SlowedHoldsFor(planner_.margin(), fl.speed_factor).margin, r);
    }
  };
  auto stand_still = [&](const PlanResult& failed) {
    ReplanReport r = StandStill(forklift, node, t0, heading_deg, failed, report);
    hold_approach(r);
    return r;
  };
  const bool same_speed = fl.route_speed_factor == fl.speed_factor;
  // 1. The broken sub-route, from where the forklift is now.
  FL_ASSIGN_OR_RETURN(PlanResult first,
                      plan_leg(node, t0, heading_deg, {fl.stops[static_cast<size_t>(next_stop)]},
                               static_cast<size_t>(next_stop) + 1 == num_stops, leave));
  if (first.outcome != PlanOutcome::kFeasible) return stand_still(first);
  ++report.legs_replanned;
  MeasureLeg(first.route, heading_deg, leave, fl.speed_factor, report);
  fresh = first.route;
  for (RouteStep& s : fresh.steps) {
    if (s.stop >= 0) s.stop = next_stop;
  }
  fresh.leg_ends = {fresh.steps.size() - 1};
  fresh.first_stop = next_stop;

  // 2. Later sub-routes: shift, check, and replan only when the shift fails.
  for (size_t j = static_cast<size_t>(next_stop) + 1; j < num_stops; ++j) {
    const size_t old_prev_end = old.leg_ends[j - 1 - static_cast<size_t>(old.first_stop)];
    const size_t old_end = old.leg_ends[j - static_cast<size_t>(old.first_stop)];
    const RouteStep& new_prev = fresh.steps.back();
    const Ticks delta = new_prev.arrive - old.steps[old_prev_end].arrive;
    // Candidate: the stop step keeps its old stay, shifted; the body follows.
    Route candidate = fresh;
    candidate.steps.back().depart = old.steps[old_prev_end].depart + delta;
    for (size_t k = old_prev_end + 1; k <= old_end; ++k) {
      RouteStep s = old.steps[k];
      s.arrive += delta;
      s.depart += delta;
      candidate.steps.push_back(s);
    }
    candidate.leg_ends.push_back(candidate.steps.size() - 1);
    // Is the stay at the stop still long enough for the turns and service?
    const Stop& stop = fl.stops[j - 1];
    const size_t stop_step = fresh.steps.size() - 1;
    Ticks need = stop.service;
    const std::optional<double> in = ArrivalHeading(candidate, stop_step, heading_deg);
    const double out = map::HeadingDeg(map_.node(candidate.steps[stop_step].node),
                                       map_.node(candidate.steps[stop_step + 1].node));
    if (stop.heading_deg) {
      if (in) need += planner_.TurnTicks(*in, *stop.heading_deg, fl.speed_factor);
      need += planner_.TurnTicks(*stop.heading_deg, out, fl.speed_factor);
    } else if (in) {
      need += planner_.TurnTicks(*in, out, fl.speed_factor);
    }
    bool ok = same_speed && candidate.steps[stop_step].depart - candidate.steps[stop_step].arrive >= need;
    for (size_t k = stop_step; ok && k + 1 < candidate.steps.size(); ++k) {
      const std::optional<map::ArcIndex> arc =
          map_.FindArc(candidate.steps[k].node, candidate.steps[k + 1].node);
      ok = arc && !blockages_.arcs.contains(*arc) && !blockages_.nodes.contains(candidate.steps[k + 1].node);
    }
    if (ok) {
      // The whole route so far must fit the table; nothing of this forklift
      // stays reserved while sub-routes are still being settled.
      ok = ReserveRoute(candidate, forklift, planner_, true, table_, fl.speed_factor).ok();
      table_.ReleaseAll(forklift);
    }
    if (ok) {
      fresh = std::move(candidate);
      ++report.legs_shifted;
      continue;
    }
    // Replan this sub-route from the previous stop, serving it again there.
    Route head = fresh;
    head.steps.pop_back();
    if (!head.steps.empty()) {
      FL_RETURN_IF_ERROR(ReserveRoute(head, forklift, planner_, false, table_, fl.speed_factor));
    }
    std::vector<Stop> leg_stops{fl.stops[j - 1], fl.stops[j]};
    const std::optional<double> h_in = ArrivalHeading(fresh, fresh.steps.size() - 1, heading_deg);
    FL_ASSIGN_OR_RETURN(PlanResult again, plan_leg(new_prev.node, new_prev.arrive, h_in, leg_stops,
                                                   j + 1 == num_stops, 0));
    table_.ReleaseAll(forklift);
    if (again.outcome != PlanOutcome::kFeasible) {
      // Sub-route by sub-route failed: plan the rest of the mission as one
      // search from where the forklift is (exact, and it parks at the end);
      // failing that, the broken sub-route alone, parking at its stop.
      std::vector<Stop> rest(fl.stops.begin() + next_stop, fl.stops.end());
      FL_ASSIGN_OR_RETURN(PlanResult whole, plan_leg(node, t0, heading_deg, rest, true, leave));
      if (whole.outcome == PlanOutcome::kFeasible) {
        fresh = std::move(whole.route);
        report.legs_replanned = static_cast<int>(rest.size());
        report.legs_shifted = 0;
      } else {
        FL_ASSIGN_OR_RETURN(PlanResult alone, plan_leg(node, t0, heading_deg,
                                                       {fl.stops[static_cast<size_t>(next_stop)]}, true, leave));
        if (alone.outcome != PlanOutcome::kFeasible) return stand_still(alone);
        fresh = std::move(alone.route);
        report.legs_replanned = 1;
        report.legs_shifted = 0;
        report.outcome = again.outcome;
        report.reason = absl::StrCat("sub-route to stop #", j, ": ", again.reason);
        fl.stops.resize(static_cast<size_t>(next_stop) + 1);
      }
      for (RouteStep& step : fresh.steps) {
        if (step.stop >= 0) step.stop += next_stop;
      }
      fresh.first_stop = next_stop;
      break;
    }
    ++report.legs_replanned;
    fresh.steps.pop_back();
    const size_t base = fresh.steps.size();
    for (RouteStep s : again.route.steps) {
      if (s.stop == 0) s.stop = static_cast<int>(j - 1);
      else if (s.stop == 1) s.stop = static_cast<int>(j);
      fresh.steps.push_back(s);
    }
    fresh.leg_ends.back() = base + again.route.leg_ends[0];
    fresh.leg_ends.push_back(base + again.route.leg_ends[1]);
  }
  if (!ReserveRoute(fresh, forklift, planner_, true, table_, fl.speed_factor).ok()) {
    // The mission was cut short (a later sub-route failed) at a stop that was
    // not planned to be parked at: hold its node as long as it is free.
    FL_RETURN_IF_ERROR(ReserveRoute(fresh, forklift, planner_, false, table_, fl.speed_factor));
    const RouteStep& last = fresh.steps.back();
    const Ticks until = HoldWhileFree(forklift, last.node, last.depart + planner_.margin() + 1, kForever);
    if (until < kForever) {
      report.reason = absl::StrCat(report.reason, "; node '", map_.node(last.node).id,
                                   "' is free for it only until ", TicksToSeconds(until), " s");
    }
  }
  hold_approach(report);
  fresh.turns = CountTurns(map_, fresh, heading_deg, fl.stops);
  report.delay = fresh.end_time() - old.end_time();
  fl.route = std::move(fresh);
  fl.route_speed_factor = fl.speed_factor;
  fl.node = fl.route.steps.back().node;
  fl.heading_deg = heading_deg;
  fl.since = t0;
  if (report.outcome == PlanOutcome::kFeasible) fl.failure.reset();
  return report;
}

void FleetPlanner::MeasureLeg(const Route& leg, std::optional<double> heading_deg, Ticks ready,
                              double speed_factor, ReplanReport& report) const {
  Ticks drive = 0, stood = 0, turning = 0;
  std::optional<double> heading = heading_deg;
  const std::vector<RouteStep>& steps = leg.steps;
  for (size_t k = 0; k + 1 < steps.size(); ++k) {  // the last step serves the stop
    const RouteStep& s = steps[k];
    const RouteStep& next = steps[k + 1];
    const std::optional<map::ArcIndex> arc = map_.FindArc(s.node, next.node);
    if (arc) drive += planner_.ArcTicks(*arc, speed_factor);
    const double out = map::HeadingDeg(map_.node(s.node), map_.node(next.node));
    if (heading) turning += planner_.TurnTicks(*heading, out, speed_factor);
    heading = out;
    stood += s.depart - (k == 0 ? std::max(s.arrive, ready) : s.arrive);
  }
  const uint32_t shortest = (*planner_.TimeToGoal(steps.back().node))[steps.front().node];
  report.waited = std::max<Ticks>(0, stood - turning);
  report.detour = shortest == SippPlanner::kUnreachableTime
                      ? 0
                      : std::max<Ticks>(0, drive - SippPlanner::Slowed(shortest, speed_factor));
}

void FleetPlanner::HoldArcWhileFree(OwnerId f, map::ArcIndex arc, Ticks from, Ticks until,
                                    ReplanReport& report) {
  if (until < from) return;
  const ResourceId r = table_.ArcResource(arc);
  Ticks end = until;
  for (const Hold& h : table_.Conflicts(r, from, until, f)) {
    end = std::min(end, h.lo - 1);
    const std::string& other = forklifts_[h.owner].id;
    if (std::find(report.crossing_forklifts.begin(), report.crossing_forklifts.end(), other) ==
        report.crossing_forklifts.end()) {
      report.crossing_forklifts.push_back(other);
    }
  }
  if (end >= from) (void)table_.Reserve(r, from, end, f);
}

ReplanReport FleetPlanner::StandStill(OwnerId forklift, map::NodeIndex node, Ticks now,
                                      std::optional<double> heading_deg, const PlanResult& failed,
                                      ReplanReport report) {
  for (OwnerId other : OthersHolding(node, now, forklift)) {
    report.crossing_forklifts.push_back(forklifts_[other].id);
  }
  Forklift& fl = forklifts_[forklift];
  table_.ReleaseAll(forklift);
  (void)Park(forklift, node, now, std::nullopt);
  fl.heading_deg = heading_deg;
  fl.failure = failed.reason;
  report.outcome = failed.outcome;
  report.reason = failed.reason;
  return report;
}

plan::Plan FleetPlanner::ExportPlan() const {
  plan::Plan out;
  out.forklifts.reserve(forklifts_.size());
  double makespan = 0.0;
  double soc = 0.0;
  int turns = 0;
  for (const Forklift& fl : forklifts_) {
    if (fl.retired) continue;
    plan::ForkliftPlan fp;
    fp.id = fl.id;
    fp.initial_heading_deg = fl.heading_deg;
    fp.failure = fl.failure;
    if (fl.route.empty()) {
      const map::Node& node = map_.node(fl.node);
      fp.waypoints.push_back({node.id, node.x, node.y, TicksToSeconds(fl.since),
                              TicksToSeconds(fl.since), plan::Action::kNone, ""});
    } else {
      for (const RouteStep& s : fl.route.steps) {
        const map::Node& node = map_.node(s.node);
        plan::Waypoint w{node.id, node.x, node.y, TicksToSeconds(s.arrive), TicksToSeconds(s.depart),
                         plan::Action::kNone, ""};
        if (s.stop >= 0 && static_cast<size_t>(s.stop) < fl.stops.size()) {
          const Stop& stop = fl.stops[static_cast<size_t>(s.stop)];
          w.action = stop.action;
          if (stop.action != plan::Action::kNone) w.station = stop.station;
        }
        fp.waypoints.push_back(std::move(w));
      }
      const double cost = TicksToSeconds(fl.route.end_time() - fl.route.steps.front().arrive);
      soc += cost;
      makespan = std::max(makespan, TicksToSeconds(fl.route.end_time()));
      turns += fl.route.turns;
    }
    out.forklifts.push_back(std::move(fp));
  }
  out.metrics.sum_of_costs = soc;
  out.metrics.makespan = makespan;
  out.metrics.turns = turns;
  return out;
}

}  // namespace forklane::routing
