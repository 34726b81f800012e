// Optimality of SippPlanner's arrival time against brute force.
//
// Small random grids; one to three other forklifts are planned first and their
// reservations fixed in the table; then one more forklift is planned. Its
// arrival must equal the earliest arrival found by exhaustive search over
// time-expanded states that obey the same rules, read from the reservation
// table's holds: staying at a node needs the node free over the stay (closed
// interval), driving an arc over [depart, arrive - 1] needs the arc free, and
// the goal must be free from the arrival on for good (the forklift parks).
//   * Free turns, 1 s arcs (discrete time): breadth-first search over
//     (node, t) with t in whole seconds.
//   * 5 deg/s (a 90-degree turn is 18 s): Dijkstra over (node, heading, t)
//     with waits of 1 s; every reservation starts and ends on whole seconds,
//     so every event of an optimal route does too.
#include <algorithm>
#include <limits>
#include <optional>
#include <queue>
#include <random>
#include <string>
#include <vector>

#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/routing/reservation_table.h"
#include "core/routing/sipp_planner.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/map_fixtures.h"
#include "tests/testing/status_matchers.h"

namespace forklane::routing {
namespace {

using ::forklane::testing::FreeTurnMotion;
using ::forklane::testing::GridMap;
using ::forklane::testing::IsOk;
using ::forklane::testing::RandomGridMap;
using ::forklane::testing::SlowTurnMotion;
using ::forklane::testing::TimelineOf;

constexpr Ticks kSecond = 1000;
constexpr OwnerId kTested{0};

int Uniform(std::mt19937& rng, int lo, int hi) {
  return std::uniform_int_distribution<int>(lo, hi)(rng);
}

// No hold of anybody on `r` meets [lo, hi]: a plain scan, independent of the
// table's own lookups.
bool Free(const ReservationTable& table, ResourceId r, Ticks lo, Ticks hi) {
  for (const Hold& h : table.holds(r)) {
    if (h.lo <= hi && lo <= h.hi) return false;
  }
  return true;
}

// Earliest arrival at `goal` from `start` at time 0, by breadth-first search
// over (node, t), t = 0, 1 s, 2 s, ... up to `max_seconds`.
std::optional<Ticks> BruteForceFreeTurns(const map::WarehouseMap& m, const ReservationTable& table,
                                         map::NodeIndex start, map::NodeIndex goal,
                                         int max_seconds) {
  const auto n = static_cast<size_t>(m.num_nodes());
  std::vector<char> now(n, 0);
  if (!Free(table, table.NodeResource(start), 0, 0)) return std::nullopt;
  now[start.index()] = 1;
  for (int s = 0; s <= max_seconds; ++s) {
    const Ticks t = s * kSecond;
    if (now[goal.index()] && Free(table, table.NodeResource(goal), t, kForever)) {
      return t;
    }
    std::vector<char> next(n, 0);
    for (map::NodeIndex v : m.node_indices()) {
      if (!now[v.index()]) continue;
      if (Free(table, table.NodeResource(v), t, t + kSecond)) next[v.index()] = 1;
      for (const map::Move& move : m.moves_from(v)) {
        if (Free(table, table.ArcResource(move.arc), t, t + kSecond - 1) &&
            Free(table, table.NodeResource(move.to), t + kSecond, t + kSecond)) {
          next[move.to.index()] = 1;
        }
      }
    }
    now = std::move(next);
  }
  return std::nullopt;
}

// Heading slots of the slow-turn search: the four grid directions, and "none
// yet" (the first turn is free).
constexpr int kNoHeading = 4;
int HeadingSlot(double deg) {
  const int quarter = static_cast<int>(std::lround(deg / 90.0));
  return ((quarter % 4) + 4) % 4;  // 0: +x, 1: +y, 2: -x, 3: -y
}
Ticks TurnTicks(int from_slot, int to_slot) {
  if (from_slot == kNoHeading) return 0;
  const int quarters = std::abs(from_slot - to_slot) == 3 ? 1 : std::abs(from_slot - to_slot);
  return quarters * 18 * kSecond;  // 90 deg at 5 deg/s
}

// Earliest arrival by Dijkstra over (node, heading, t) in whole seconds up to
// `max_seconds`: every step (a 1 s wait, or a turn and a 1 s arc) moves time
// forward, so states are settled in order of t.
std::optional<Ticks> BruteForceSlowTurns(const map::WarehouseMap& m, const ReservationTable& table,
                                         map::NodeIndex start, std::optional<double> heading,
                                         map::NodeIndex goal, int max_seconds) {
  const auto n = static_cast<size_t>(m.num_nodes());
  const auto horizon = static_cast<size_t>(max_seconds) + 1;
  // reached[s][node * 5 + slot]
  std::vector<std::vector<char>> reached(horizon, std::vector<char>(n * 5, 0));
  if (!Free(table, table.NodeResource(start), 0, 0)) return std::nullopt;
  reached[0][start.index() * 5 +
             static_cast<size_t>(heading ? HeadingSlot(*heading) : kNoHeading)] = 1;
  for (size_t s = 0; s < horizon; ++s) {
    const Ticks t = static_cast<Ticks>(s) * kSecond;
    for (map::NodeIndex v : m.node_indices()) {
      for (int slot = 0; slot < 5; ++slot) {
        if (!reached[s][v.index() * 5 + static_cast<size_t>(slot)]) continue;
        if (v == goal && Free(table, table.NodeResource(goal), t, kForever)) return t;
        if (s + 1 < horizon && Free(table, table.NodeResource(v), t, t + kSecond)) {
          reached[s + 1][v.index() * 5 + static_cast<size_t>(slot)] = 1;
        }
        for (const map::Move& move : m.moves_from(v)) {
          const int to_slot = HeadingSlot(move.heading_deg);
          const Ticks depart = t + TurnTicks(slot, to_slot);
          const Ticks arrive = depart + kSecond;
          const auto arrive_s = static_cast<size_t>(arrive / kSecond);
          if (arrive_s >= horizon) continue;
          if (Free(table, table.NodeResource(v), t, depart) &&
              Free(table, table.ArcResource(move.arc), depart, arrive - 1) &&
              Free(table, table.NodeResource(move.to), arrive, arrive)) {
            reached[arrive_s][move.to.index() * 5 + static_cast<size_t>(to_slot)] = 1;
          }
        }
      }
    }
  }
  return std::nullopt;
}

struct Instance {
  map::WarehouseMap map;
  ReservationTable table;
  map::NodeIndex start = map::kNoNode;
  map::NodeIndex goal = map::kNoNode;
  std::optional<double> heading;
};

// A 5x5..7x7 grid with ~15% blocked cells; `others` forklifts (1-3) planned
// one after the other with free turns (discrete time) and reserved, parking
// at their goals; then a start and a goal for the tested forklift, neither
// used by the others' starts or goals. With `whole_seconds`, every node hold
// [arrive, depart] is widened to [arrive, depart + 999 ms] so that a node
// becomes free again on a whole second. Nullopt when the draw is unusable.
std::optional<Instance> RandomInstance(uint32_t seed, bool whole_seconds) {
  std::mt19937 rng(seed);
  map::WarehouseMap m = RandomGridMap(rng, 5, 7, 15);
  if (m.num_nodes() < 10) return std::nullopt;
  std::vector<map::NodeIndex> nodes(static_cast<size_t>(m.num_nodes()));
  for (map::NodeIndex v : m.node_indices()) nodes[v.index()] = v;
  std::shuffle(nodes.begin(), nodes.end(), rng);
  const int others = Uniform(rng, 1, 3);

  const SippPlanner discrete(m, FreeTurnMotion());
  ReservationTable planned(m.num_nodes(), m.num_arcs());
  for (int k = 0; k < others; ++k) {
    MissionRequest request;
    request.forklift = OwnerId(1 + k);
    request.start = nodes[static_cast<size_t>(2 * k)];
    request.stops.push_back(Stop{});
    request.stops.back().node = nodes[static_cast<size_t>(2 * k + 1)];
    absl::StatusOr<PlanResult> result =
        discrete.Plan(request, planned, PlannerMode::kTimeWindowsManeuvers);
    if (!result.ok() || result->outcome != PlanOutcome::kFeasible) continue;
    if (!ReserveRoute(result->route, request.forklift, discrete, true, planned).ok()) {
      return std::nullopt;
    }
  }
  Instance instance{std::move(m), ReservationTable(0, 0), nodes[static_cast<size_t>(2 * others)],
                    nodes[static_cast<size_t>(2 * others + 1)], std::nullopt};
  if (!whole_seconds) {
    instance.table = std::move(planned);
  } else {
    const map::WarehouseMap& im = instance.map;
    instance.table = ReservationTable(im.num_nodes(), im.num_arcs());
    for (ResourceId r : planned.resources()) {
      for (const Hold& hold : planned.holds(r)) {
        const bool node = planned.IsNode(r);
        const Ticks hi = !node || hold.hi == kForever ? hold.hi : hold.hi + kSecond - 1;
        if (!instance.table.Reserve(r, hold.lo, hi, hold.owner).ok()) return std::nullopt;
      }
    }
    const int slot = Uniform(rng, 0, 4);
    if (slot < 4) instance.heading = slot * 90.0;
  }
  return instance;
}

MissionRequest TestedRequest(const Instance& instance) {
  MissionRequest request;
  request.forklift = kTested;
  request.start = instance.start;
  request.start_heading_deg = instance.heading;
  request.stops.push_back(Stop{});
  request.stops.back().node = instance.goal;
  return request;
}

TEST(OptimalityTest, DiscreteTimeArrivalMatchesBreadthFirstSearch) {
  constexpr int kMaxSeconds = 200;
  int compared = 0;
  int feasible = 0;
  int waited = 0;
  for (uint32_t seed = 1; compared < 240 && seed < 2000; ++seed) {
    std::optional<Instance> instance = RandomInstance(seed, /*whole_seconds=*/false);
    if (!instance) continue;
    SCOPED_TRACE(::testing::Message() << "seed " << seed << ", " << instance->map.name() << ", "
                                      << instance->map.node(instance->start).id << " -> "
                                      << instance->map.node(instance->goal).id);
    const SippPlanner planner(instance->map, FreeTurnMotion());
    ASSERT_EQ(planner.time_step(), kSecond);
    const std::optional<Ticks> best = BruteForceFreeTurns(
        instance->map, instance->table, instance->start, instance->goal, kMaxSeconds);
    for (PlannerMode mode : {PlannerMode::kTimeWindows, PlannerMode::kTimeWindowsManeuvers}) {
      absl::StatusOr<PlanResult> result =
          planner.Plan(TestedRequest(*instance), instance->table, mode);
      ASSERT_THAT(result, IsOk());
      if (best) {
        ASSERT_EQ(result->outcome, PlanOutcome::kFeasible)
            << PlannerModeName(mode) << ": " << result->reason << "; brute force arrives at "
            << *best;
        EXPECT_EQ(result->route.end_time(), *best)
            << PlannerModeName(mode) << ": "
            << ::testing::PrintToString(TimelineOf(result->route, instance->map));
      } else {
        EXPECT_NE(result->outcome, PlanOutcome::kFeasible)
            << PlannerModeName(mode) << ": planner arrives at " << result->route.end_time()
            << ", brute force finds nothing within " << kMaxSeconds << " s";
      }
    }
    ++compared;
    if (best) {
      ++feasible;
      // Did the others' reservations matter (later than the free-road time)?
      const Ticks free_road = static_cast<Ticks>(
          (*planner.TimeToGoal(instance->goal))[instance->start]);
      if (*best > free_road) ++waited;
    }
  }
  EXPECT_GE(compared, 200);
  EXPECT_GE(feasible, compared / 2);
  EXPECT_GE(waited, 20);  // enough instances where the others are in the way
}

TEST(OptimalityTest, SlowTurnArrivalMatchesDijkstraOverHeadings) {
  constexpr int kMaxSeconds = 400;
  const map::MotionModel motion = SlowTurnMotion();
  ASSERT_EQ(DurationToTicksCeil(90.0 / motion.turn_rate_dps), 18 * kSecond);
  int compared = 0;
  int feasible = 0;
  int constrained = 0;
  for (uint32_t seed = 5000; compared < 120 && seed < 7000; ++seed) {
    std::optional<Instance> instance = RandomInstance(seed, /*whole_seconds=*/true);
    if (!instance) continue;
    SCOPED_TRACE(::testing::Message()
                 << "seed " << seed << ", " << instance->map.name() << ", "
                 << instance->map.node(instance->start).id << " -> "
                 << instance->map.node(instance->goal).id << ", start heading "
                 << (instance->heading ? std::to_string(*instance->heading) : "none"));
    const SippPlanner planner(instance->map, motion);
    const std::optional<Ticks> best =
        BruteForceSlowTurns(instance->map, instance->table, instance->start, instance->heading,
                            instance->goal, kMaxSeconds);
    for (PlannerMode mode : {PlannerMode::kTimeWindows, PlannerMode::kTimeWindowsManeuvers}) {
      absl::StatusOr<PlanResult> result =
          planner.Plan(TestedRequest(*instance), instance->table, mode);
      ASSERT_THAT(result, IsOk());
      if (best) {
        ASSERT_EQ(result->outcome, PlanOutcome::kFeasible)
            << PlannerModeName(mode) << ": " << result->reason << "; brute force arrives at "
            << *best;
        EXPECT_EQ(result->route.end_time(), *best)
            << PlannerModeName(mode) << ": "
            << ::testing::PrintToString(TimelineOf(result->route, instance->map));
      } else {
        EXPECT_NE(result->outcome, PlanOutcome::kFeasible)
            << PlannerModeName(mode) << ": planner arrives at " << result->route.end_time()
            << ", brute force finds nothing within " << kMaxSeconds << " s";
      }
    }
    ++compared;
    if (best) {
      ++feasible;
      const ReservationTable empty(instance->map.num_nodes(), instance->map.num_arcs());
      const std::optional<Ticks> alone = BruteForceSlowTurns(
          instance->map, empty, instance->start, instance->heading, instance->goal, kMaxSeconds);
      if (alone && *best > *alone) ++constrained;
    }
  }
  EXPECT_GE(compared, 100);
  EXPECT_GE(feasible, compared / 2);
  EXPECT_GE(constrained, 10);  // enough instances where the others are in the way
}

// The turn-aware potential is exact on an empty road: from every node,
// facing the way it came in, the table's time to the goal is the earliest
// arrival alone (so it never overestimates, and the search may rely on it).
TEST(OptimalityTest, TurnTimeToGoalIsTheArrivalAloneFromEveryTurnState) {
  constexpr int kMaxSeconds = 400;
  const map::MotionModel motion = SlowTurnMotion();
  int compared = 0;
  int turned = 0;  // states whose time exceeds the turn-free one
  for (uint32_t seed = 5000; compared < 300 && seed < 5400; ++seed) {
    std::optional<Instance> instance = RandomInstance(seed, /*whole_seconds=*/true);
    if (!instance) continue;
    const SippPlanner planner(instance->map, motion);
    const ReservationTable empty(instance->map.num_nodes(), instance->map.num_arcs());
    const auto turn_table = planner.TurnTimeToGoal(instance->goal);
    const auto free_table = planner.TimeToGoal(instance->goal);
    for (map::NodeIndex v : instance->map.node_indices()) {
      const auto& ways_in = instance->map.moves_into(v);
      for (size_t k = 0; k < ways_in.size() && compared < 300; k += 2) {
        SCOPED_TRACE(::testing::Message() << "seed " << seed << ", from " << instance->map.node(v).id
                                          << " facing " << ways_in[k].heading_deg << " to "
                                          << instance->map.node(instance->goal).id);
        const uint32_t h = (*turn_table)[planner.TurnStateIndex(v, k)];
        const std::optional<Ticks> alone = BruteForceSlowTurns(instance->map, empty, v, ways_in[k].heading_deg,
                                                               instance->goal, kMaxSeconds);
        if (alone) {
          EXPECT_EQ(static_cast<Ticks>(h), *alone);
          if (h > (*free_table)[v]) ++turned;
        } else {
          EXPECT_EQ(h, SippPlanner::kUnreachableTime);
        }
        ++compared;
      }
    }
  }
  EXPECT_GE(compared, 300);
  EXPECT_GE(turned, 50);  // the turns matter in enough of them
}

// Earliest end of a mission through `stops` (served in order; a stop with a
// heading is served facing it, then left facing it) on an empty road with
// slow turns: Dijkstra over (stage, node, heading slot).
Ticks MissionAloneByDijkstra(const map::WarehouseMap& m, map::NodeIndex start, std::optional<double> heading,
                             const std::vector<Stop>& stops) {
  const size_t n = static_cast<size_t>(m.num_nodes());
  auto index = [&](size_t stage, map::NodeIndex v, int slot) {
    return (stage * n + v.index()) * 5 + static_cast<size_t>(slot);
  };
  std::vector<Ticks> best((stops.size() + 1) * n * 5, kForever);
  using Item = std::pair<Ticks, size_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  auto relax = [&](size_t i, Ticks t) {
    if (t < best[i]) {
      best[i] = t;
      open.push({t, i});
    }
  };
  relax(index(0, start, heading ? HeadingSlot(*heading) : kNoHeading), 0);
  while (!open.empty()) {
    const auto [t, i] = open.top();
    open.pop();
    if (t != best[i]) continue;
    const int slot = static_cast<int>(i % 5);
    const map::NodeIndex v(static_cast<int>((i / 5) % n));
    const size_t stage = i / 5 / n;
    if (stage == stops.size()) return t;
    const Stop& stop = stops[stage];
    if (v == stop.node) {
      const int served = stop.heading_deg ? HeadingSlot(*stop.heading_deg) : slot;
      relax(index(stage + 1, v, served), t + (stop.heading_deg ? TurnTicks(slot, served) : 0) + stop.service);
    }
    for (const map::Move& move : m.moves_from(v)) {
      const int to = HeadingSlot(move.heading_deg);
      relax(index(stage, move.to, to), t + TurnTicks(slot, to) + kSecond);
    }
  }
  return kForever;
}

// The potential of a mission of several stops counts the turns of every leg
// from the stop before it (the station's heading): a chain that ignored them
// made A* expand most of the map. It must stay a lower bound: the planner's
// end is the optimum, in both modes.
TEST(OptimalityTest, MultiStopMissionWithSlowTurnsEndsAtTheOptimum) {
  const map::MotionModel motion = SlowTurnMotion();
  int compared = 0;
  for (uint32_t seed = 9000; compared < 150 && seed < 9400; ++seed) {
    std::mt19937 rng(seed);
    const map::WarehouseMap m = RandomGridMap(rng, 4, 7, 12);
    if (m.num_nodes() < 8) continue;
    const SippPlanner planner(m, motion);
    const ReservationTable empty(m.num_nodes(), m.num_arcs());
    MissionRequest request;
    request.forklift = kTested;
    request.start = map::NodeIndex(Uniform(rng, 0, m.num_nodes() - 1));
    if (const int slot = Uniform(rng, 0, 4); slot < 4) request.start_heading_deg = slot * 90.0;
    const int num_stops = Uniform(rng, 2, 4);
    for (int k = 0; k < num_stops; ++k) {
      Stop stop;
      stop.node = map::NodeIndex(Uniform(rng, 0, m.num_nodes() - 1));
      if (const int slot = Uniform(rng, 0, 5); slot < 4) stop.heading_deg = slot * 90.0;
      stop.service = Uniform(rng, 0, 20) * kSecond;
      request.stops.push_back(stop);
    }
    const Ticks optimum = MissionAloneByDijkstra(m, request.start, request.start_heading_deg, request.stops);
    SCOPED_TRACE(::testing::Message() << "seed " << seed << ", " << num_stops << " stops, optimum " << optimum);
    for (PlannerMode mode : {PlannerMode::kTimeWindows, PlannerMode::kTimeWindowsManeuvers}) {
      absl::StatusOr<PlanResult> result = planner.Plan(request, empty, mode);
      ASSERT_THAT(result, IsOk());
      if (optimum == kForever) {
        EXPECT_NE(result->outcome, PlanOutcome::kFeasible) << PlannerModeName(mode);
        continue;
      }
      ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << PlannerModeName(mode) << ": " << result->reason;
      EXPECT_EQ(result->route.steps.back().depart, optimum) << PlannerModeName(mode) << ": the last service ends then";
    }
    ++compared;
  }
  EXPECT_GE(compared, 150);
}

}  // namespace
}  // namespace forklane::routing
