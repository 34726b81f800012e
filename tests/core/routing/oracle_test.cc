// The independent conflict checker (core/check) as the oracle of the fleet
// planner: random maps (grids with ~20% blocked cells, sparse graphs with
// random lengths, one-way arcs and speed limits) and random fleets are
// planned with PlanBatch in both time-window modes, with free and with slow
// turns, with and without a safety margin, and every plan must be free of
// problems. Seeds are fixed, so every failure reproduces.
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/check/conflict_checker.h"
#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/routing/fleet_planner.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/map_fixtures.h"
#include "tests/testing/status_matchers.h"

namespace forklane::routing {
namespace {

using ::forklane::testing::DescribeProblems;
using ::forklane::testing::FreeTurnMotion;
using ::forklane::testing::GridMap;
using ::forklane::testing::IsOk;
using ::forklane::testing::MapOrDie;
using ::forklane::testing::NodeOf;

int Uniform(std::mt19937& rng, int lo, int hi) {
  return std::uniform_int_distribution<int>(lo, hi)(rng);
}

map::WarehouseMap RandomGrid(std::mt19937& rng) {
  return ::forklane::testing::RandomGridMap(rng, 8, 16, 20);
}

// Nodes at random points of a 20 m square, a random spanning tree plus a few
// more arcs; lengths 1-3 m regardless of geometry, some arcs one-way, some
// with a speed limit.
map::WarehouseMap RandomGraph(std::mt19937& rng) {
  const int n = Uniform(rng, 20, 60);
  std::vector<map::NodeSpec> nodes;
  for (int i = 0; i < n; ++i) {
    nodes.push_back({absl::StrCat("n", i), Uniform(rng, 0, 2000) / 100.0,
                     Uniform(rng, 0, 2000) / 100.0, map::NodeKind::kAisle});
  }
  std::vector<map::ArcSpec> arcs;
  std::vector<std::pair<int, int>> joined;
  auto join = [&](int a, int b, bool may_be_one_way) {
    if (a == b) return;
    if (std::find(joined.begin(), joined.end(), std::make_pair(std::min(a, b), std::max(a, b))) !=
        joined.end()) {
      return;
    }
    joined.push_back({std::min(a, b), std::max(a, b)});
    const double length = Uniform(rng, 100, 300) / 100.0;
    const bool two_way = !may_be_one_way || Uniform(rng, 0, 9) != 0;
    std::optional<double> limit;
    if (Uniform(rng, 0, 9) == 0) limit = 0.5;
    arcs.push_back({nodes[static_cast<size_t>(a)].id, nodes[static_cast<size_t>(b)].id, length,
                    two_way, limit});
  };
  for (int i = 1; i < n; ++i) join(i, Uniform(rng, 0, i - 1), false);  // connected, two-way
  const int extra = n / 3;
  for (int e = 0; e < extra; ++e) join(Uniform(rng, 0, n - 1), Uniform(rng, 0, n - 1), true);
  return MapOrDie("random-graph", std::move(nodes), std::move(arcs));
}

// The nodes of the largest component (arcs taken as undirected).
std::vector<map::NodeIndex> LargestComponent(const map::WarehouseMap& m) {
  map::NodeVector<map::NodeIndex> component(static_cast<size_t>(m.num_nodes()), map::kNoNode);
  std::vector<map::NodeIndex> best;
  for (map::NodeIndex s : m.node_indices()) {
    if (component[s] != map::kNoNode) continue;
    std::vector<map::NodeIndex> members{s};
    component[s] = s;
    for (size_t head = 0; head < members.size(); ++head) {
      const map::NodeIndex v = members[head];
      for (const auto* moves : {&m.moves_from(v), &m.moves_into(v)}) {
        for (const map::Move& move : *moves) {
          if (component[move.to] != map::kNoNode) continue;
          component[move.to] = s;
          members.push_back(move.to);
        }
      }
    }
    if (members.size() > best.size()) best = std::move(members);
  }
  return best;
}

struct Fleet {
  std::vector<map::NodeIndex> starts;
  std::vector<std::optional<double>> headings;
  std::vector<BatchItem> items;  // forklift i is items[i].forklift == i
};

// 5-30 forklifts with distinct starts and distinct final goals in the largest
// component; some get an intermediate stop with a service time, some start
// later than time 0.
Fleet RandomFleet(std::mt19937& rng, const map::WarehouseMap& m) {
  std::vector<map::NodeIndex> pool = LargestComponent(m);
  const int k = std::min(Uniform(rng, 5, 30), static_cast<int>(pool.size()) / 3);
  Fleet fleet;
  std::shuffle(pool.begin(), pool.end(), rng);
  fleet.starts.assign(pool.begin(), pool.begin() + k);
  std::shuffle(pool.begin(), pool.end(), rng);
  for (int i = 0; i < k; ++i) {
    const std::optional<double> kHeadings[] = {std::nullopt, 0.0, 90.0, 180.0, -90.0, 37.0};
    fleet.headings.push_back(kHeadings[Uniform(rng, 0, 5)]);
    BatchItem item;
    item.forklift = OwnerId(i);
    item.start_time = Uniform(rng, 0, 3) == 0 ? Uniform(rng, 1, 6) * 500 : 0;
    if (Uniform(rng, 0, 3) == 0) {
      Stop via;
      via.node = pool[static_cast<size_t>(Uniform(rng, k, static_cast<int>(pool.size()) - 1))];
      via.service = Uniform(rng, 0, 4) * 750;
      item.stops.push_back(via);
    }
    Stop goal;
    goal.node = pool[static_cast<size_t>(i)];
    item.stops.push_back(goal);
    fleet.items.push_back(std::move(item));
  }
  return fleet;
}

struct Config {
  PlannerMode mode;
  double turn_rate_dps;
  double margin_seconds;
};

std::vector<Config> AllConfigs() {
  std::vector<Config> configs;
  for (PlannerMode mode : {PlannerMode::kTimeWindows, PlannerMode::kTimeWindowsManeuvers}) {
    for (double turn : {std::numeric_limits<double>::infinity(), 5.0}) {
      for (double margin : {0.0, 1.5}) configs.push_back({mode, turn, margin});
    }
  }
  return configs;
}

map::MotionModel MotionFor(const Config& config) {
  map::MotionModel motion = FreeTurnMotion();
  motion.turn_rate_dps = config.turn_rate_dps;
  motion.safety_margin_seconds = config.margin_seconds;
  return motion;
}

struct Outcome {
  BatchResult batch;
  plan::Plan plan;
};

// Registers the fleet, plans the batch and checks what the planner reports
// about itself: the planned count, the outcomes, the routes.
void PlanAndCheckConsistency(const map::WarehouseMap& m, const map::MotionModel& motion,
                             const Config& config, const Fleet& fleet, int seed, Outcome* out) {
  FleetPlanner planner(m, motion);
  for (size_t i = 0; i < fleet.starts.size(); ++i) {
    ASSERT_THAT(planner.AddForklift(absl::StrCat("F", i), fleet.starts[i], 0, fleet.headings[i]),
                IsOk());
  }
  BatchOptions options;
  options.mode = config.mode;
  options.priority = static_cast<PriorityRule>(seed % 3);
  options.max_restarts = 2;
  options.limits.max_expansions = 200'000;
  absl::StatusOr<BatchResult> result = planner.PlanBatch(fleet.items, options);
  ASSERT_THAT(result, IsOk());
  const size_t n = fleet.items.size();
  ASSERT_EQ(result->outcomes.size(), n);
  ASSERT_EQ(result->reasons.size(), n);
  ASSERT_EQ(result->order.size(), n);
  int feasible = 0;
  for (size_t i = 0; i < n; ++i) {
    const Route& route = planner.route(static_cast<OwnerId>(i));
    const bool ok = result->outcomes[i] == PlanOutcome::kFeasible;
    feasible += ok ? 1 : 0;
    EXPECT_EQ(ok, !route.empty()) << "forklift " << i;
    EXPECT_EQ(ok, result->reasons[i].empty()) << "forklift " << i << ": " << result->reasons[i];
    if (!ok || route.empty()) continue;
    const BatchItem& item = fleet.items[i];
    EXPECT_EQ(route.steps.front().node, fleet.starts[i]);
    EXPECT_EQ(route.steps.front().arrive, item.start_time);
    EXPECT_EQ(route.steps.back().node, item.stops.back().node);
    ASSERT_EQ(route.leg_ends.size(), item.stops.size());
    EXPECT_EQ(route.leg_ends.back(), route.steps.size() - 1);
    for (size_t s = 0; s < item.stops.size(); ++s) {
      EXPECT_EQ(route.steps[route.leg_ends[s]].node, item.stops[s].node);
      EXPECT_EQ(route.steps[route.leg_ends[s]].stop, static_cast<int>(s));
    }
  }
  EXPECT_EQ(result->planned, feasible);
  out->batch = *result;
  out->plan = planner.ExportPlan();
  int exported = 0;
  for (const plan::ForkliftPlan& fp : out->plan.forklifts) exported += fp.failure ? 0 : 1;
  EXPECT_EQ(exported, feasible);
}

// Plans `count` random instances from `make_map`, each in every
// configuration; returns the number of (instance, configuration) runs.
template <typename MakeMap>
int RunFamily(absl::string_view family, int count, int base_seed, MakeMap make_map,
              int* planned_forklifts, int* total_forklifts) {
  int runs = 0;
  for (int k = 0; k < count; ++k) {
    const int seed = base_seed + k;
    std::mt19937 rng(static_cast<uint32_t>(seed));
    const map::WarehouseMap m = make_map(rng);
    const Fleet fleet = RandomFleet(rng, m);
    for (const Config& config : AllConfigs()) {
      const map::MotionModel motion = MotionFor(config);
      SCOPED_TRACE(::testing::Message()
                   << family << " seed " << seed << " (" << m.num_nodes() << " nodes, "
                   << fleet.items.size() << " forklifts), " << PlannerModeName(config.mode)
                   << ", turn rate " << config.turn_rate_dps << ", margin "
                   << config.margin_seconds);
      Outcome outcome;
      PlanAndCheckConsistency(m, motion, config, fleet, seed, &outcome);
      const check::CheckReport report = check::CheckPlan(m, motion, outcome.plan);
      EXPECT_TRUE(report.ok()) << DescribeProblems(report);
      ++runs;
      *planned_forklifts += outcome.batch.planned;
      *total_forklifts += static_cast<int>(fleet.items.size());
    }
  }
  return runs;
}

TEST(OracleTest, RandomGridBatchesPassTheChecker) {
  int planned = 0;
  int total = 0;
  const int runs = RunFamily("grid", 64, 1000, RandomGrid, &planned, &total);
  EXPECT_EQ(runs, 64 * 8);
  // The instances are not trivially infeasible: most forklifts get a route.
  EXPECT_GT(planned, total * 3 / 4) << planned << " of " << total;
}

TEST(OracleTest, RandomGraphBatchesPassTheChecker) {
  int planned = 0;
  int total = 0;
  const int runs = RunFamily("graph", 64, 5000, RandomGraph, &planned, &total);
  EXPECT_EQ(runs, 64 * 8);
  EXPECT_GT(planned, total * 3 / 4) << planned << " of " << total;
}

// Steps 5-6 under the oracle: after a batch, a few planned forklifts meet a
// fault on an arc ahead of them, somewhere along their route, and are
// replanned from where they are then. The fleet's plan must stay clean.
TEST(OracleTest, RandomReplansPassTheChecker) {
  int replans = 0;
  int feasible_replans = 0;
  for (int k = 0; k < 24; ++k) {
    const int seed = 3000 + k;
    std::mt19937 rng(static_cast<uint32_t>(seed));
    const map::WarehouseMap m = RandomGrid(rng);
    const Fleet fleet = RandomFleet(rng, m);
    const Config config{PlannerMode::kTimeWindowsManeuvers,
                        k % 2 == 0 ? 5.0 : std::numeric_limits<double>::infinity(),
                        k % 4 < 2 ? 0.0 : 1.5};
    const map::MotionModel motion = MotionFor(config);
    FleetPlanner planner(m, motion);
    for (size_t i = 0; i < fleet.starts.size(); ++i) {
      ASSERT_THAT(planner.AddForklift(absl::StrCat("F", i), fleet.starts[i], 0, fleet.headings[i]),
                  IsOk());
    }
    BatchOptions options;
    options.max_restarts = 2;
    ASSERT_THAT(planner.PlanBatch(fleet.items, options), IsOk());
    std::vector<bool> replanned(fleet.items.size(), false);
    for (int attempt = 0; attempt < 3; ++attempt) {
      const auto f =
          static_cast<OwnerId>(Uniform(rng, 0, static_cast<int>(fleet.items.size()) - 1));
      const Route old = planner.route(f);
      if (old.steps.size() < 2) continue;
      // Where the forklift is when the fault is reported: a step it drives
      // through (not one where it serves a stop), with its arrival heading.
      const auto at = static_cast<size_t>(Uniform(rng, 0, static_cast<int>(old.steps.size()) - 2));
      if (old.steps[at].stop >= 0) continue;
      // One replan per forklift: a route made by Replan is replanned again in
      // ReplanTwiceOnTheSameLeg (replan_test.cc).
      if (replanned[f.index()]) continue;
      replanned[f.index()] = true;
      int next_stop = 0;
      while (old.leg_ends[static_cast<size_t>(next_stop)] <= at) ++next_stop;
      const std::optional<double> heading =
          at == 0 ? fleet.headings[f.index()]
                  : std::optional<double>(map::HeadingDeg(m.node(old.steps[at - 1].node),
                                                          m.node(old.steps[at].node)));
      const auto j = static_cast<size_t>(
          Uniform(rng, static_cast<int>(at), static_cast<int>(old.steps.size()) - 2));
      const std::optional<map::ArcIndex> faulty =
          m.FindArc(old.steps[j].node, old.steps[j + 1].node);
      ASSERT_TRUE(faulty.has_value());
      SCOPED_TRACE(::testing::Message()
                   << "grid seed " << seed << ", turn rate " << config.turn_rate_dps << ", margin "
                   << config.margin_seconds << ": F" << f << " at " << m.node(old.steps[at].node).id
                   << " at " << old.steps[at].arrive << " ms, bound for stop #" << next_stop
                   << ", arc " << m.node(old.steps[j].node).id << " -- "
                   << m.node(old.steps[j + 1].node).id << " fails");
      const size_t num_stops = planner.stops(f).size();
      absl::StatusOr<ReplanReport> report =
          planner.Replan(f, old.steps[at].node, old.steps[at].arrive, heading, next_stop, faulty);
      ASSERT_THAT(report, IsOk());
      ++replans;
      const Route& route = planner.route(f);
      if (report->outcome == PlanOutcome::kFeasible) {
        ++feasible_replans;
        ASSERT_FALSE(route.empty());
        EXPECT_EQ(route.steps.front().node, old.steps[at].node);
        EXPECT_EQ(route.steps.front().arrive, old.steps[at].arrive);
        EXPECT_EQ(report->delay, route.end_time() - old.end_time());
        EXPECT_GE(report->legs_replanned, 1);
        for (size_t s = 0; s + 1 < route.steps.size(); ++s) {
          EXPECT_NE(m.FindArc(route.steps[s].node, route.steps[s + 1].node), faulty)
              << "step " << s << " drives the faulty arc";
        }
      } else if (!route.empty()) {
        // A later sub-route failed: the forklift parks at the stop before it.
        EXPECT_GE(route.steps.back().stop, next_stop);
        EXPECT_LT(route.steps.back().stop, static_cast<int>(num_stops) - 1);
        EXPECT_EQ(planner.stops(f).size(), static_cast<size_t>(route.steps.back().stop) + 1);
      }
      const check::CheckReport check = check::CheckPlan(m, motion, planner.ExportPlan());
      EXPECT_TRUE(check.ok()) << DescribeProblems(check);
    }
  }
  EXPECT_GE(replans, 30);
  EXPECT_GE(feasible_replans, replans / 2);
}

// A forklift the batch could not plan keeps standing at its start for good
// (fleet_planner.h): with that stay added to the plan, the plan must still
// have no conflict.
TEST(OracleTest, UnplannedForkliftsStandingStillCollideWithNobody) {
  int with_failures = 0;
  int colliding = 0;
  std::string first_collision;
  for (int k = 0; k < 40; ++k) {
    const int seed = 9000 + k;
    std::mt19937 rng(static_cast<uint32_t>(seed));
    const map::WarehouseMap m = RandomGrid(rng);
    const Fleet fleet = RandomFleet(rng, m);
    const Config config{PlannerMode::kTimeWindowsManeuvers, std::numeric_limits<double>::infinity(),
                        0.0};
    const map::MotionModel motion = MotionFor(config);
    SCOPED_TRACE(::testing::Message() << "grid seed " << seed);
    Outcome outcome;
    ASSERT_NO_FATAL_FAILURE(PlanAndCheckConsistency(m, motion, config, fleet, seed, &outcome));
    if (outcome.batch.planned == static_cast<int>(fleet.items.size())) continue;
    ++with_failures;
    for (plan::ForkliftPlan& fp : outcome.plan.forklifts) fp.failure.reset();
    const check::CheckReport report = check::CheckPlan(m, motion, outcome.plan);
    if (report.conflicts() > 0) {
      ++colliding;
      if (first_collision.empty()) {
        first_collision = absl::StrCat("seed ", seed, ": ", report.problems.front().message);
      }
    }
  }
  EXPECT_GT(with_failures, 0);  // the scenario occurs at all
  EXPECT_EQ(colliding, 0) << colliding << " of " << with_failures
                          << " batches with unplanned forklifts route others through them; first: "
                          << first_collision;
}

// The oracle is not vacuous: a planned crossing, moved one second so that the
// second forklift reaches the intersection with the first, is flagged.
TEST(OracleTest, CheckerFlagsCrossingShiftedIntoConflict) {
  const map::WarehouseMap m = GridMap(3, 3);
  const map::MotionModel motion = FreeTurnMotion();
  FleetPlanner planner(m, motion);
  absl::StatusOr<OwnerId> f0 = planner.AddForklift("F0", NodeOf(m, "x0y1"), 0, std::nullopt);
  absl::StatusOr<OwnerId> f1 = planner.AddForklift("F1", NodeOf(m, "x1y0"), 0, std::nullopt);
  ASSERT_THAT(f0, IsOk());
  ASSERT_THAT(f1, IsOk());
  Stop east;
  east.node = NodeOf(m, "x2y1");
  Stop north;
  north.node = NodeOf(m, "x1y2");
  absl::StatusOr<BatchResult> result =
      planner.PlanBatch({{*f0, 0, {east}}, {*f1, 0, {north}}}, BatchOptions{});
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->planned, 2);
  plan::Plan plan = planner.ExportPlan();
  const check::CheckReport clean = check::CheckPlan(m, motion, plan);
  ASSERT_TRUE(clean.ok()) << DescribeProblems(clean);
  // Whoever waited now drives at once: both at x1y1 at 1 s.
  for (plan::ForkliftPlan& fp : plan.forklifts) {
    fp.waypoints = {{fp.waypoints.front().node, 0, 0, 0.0, 0.0, plan::Action::kNone, ""},
                    {"x1y1", 1, 1, 1.0, 1.0, plan::Action::kNone, ""},
                    {fp.waypoints.back().node, 0, 0, 2.0, 2.0, plan::Action::kNone, ""}};
  }
  const check::CheckReport report = check::CheckPlan(m, motion, plan);
  ASSERT_EQ(report.conflicts(), 1) << DescribeProblems(report);
  EXPECT_EQ(report.problems.front().kind, check::ProblemKind::kNodeOverlap);
  EXPECT_EQ(report.problems.front().resource, "x1y1");
}

}  // namespace
}  // namespace forklane::routing
