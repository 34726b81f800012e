// Unit tests of FleetPlanner: registering forklifts, planning missions one by
// one against each other's reservations, planning batches in priority order
// with promotion restarts, and exporting a plan the independent checker
// accepts.
#include "core/routing/fleet_planner.h"

#include <algorithm>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/check/conflict_checker.h"
#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/map_fixtures.h"
#include "tests/testing/status_matchers.h"

namespace forklane::routing {
namespace {

using ::forklane::testing::CheckFleet;
using ::forklane::testing::CorridorMap;
using ::forklane::testing::DescribeProblems;
using ::forklane::testing::FreeTurnMotion;
using ::forklane::testing::GridMap;
using ::forklane::testing::IsOk;
using ::forklane::testing::MapOrDie;
using ::forklane::testing::NodeOf;
using ::forklane::testing::StatusIs;
using ::forklane::testing::TimelineOf;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Optional;

Stop StopAt(const map::WarehouseMap& m, absl::string_view id) {
  Stop stop;
  stop.node = NodeOf(m, id);
  return stop;
}

// The plus W2-W1-X-E1-E2 / N2-N1-X-S1-S2 (1 m arcs, discrete time).
map::WarehouseMap PlusMap() {
  return MapOrDie("plus",
                  {{"W2", -2, 0, map::NodeKind::kAisle},
                   {"W1", -1, 0, map::NodeKind::kAisle},
                   {"X", 0, 0, map::NodeKind::kIntersection},
                   {"E1", 1, 0, map::NodeKind::kAisle},
                   {"E2", 2, 0, map::NodeKind::kAisle},
                   {"N2", 0, 2, map::NodeKind::kAisle},
                   {"N1", 0, 1, map::NodeKind::kAisle},
                   {"S1", 0, -1, map::NodeKind::kAisle},
                   {"S2", 0, -2, map::NodeKind::kAisle}},
                  {{"W2", "W1", std::nullopt, true, std::nullopt},
                   {"W1", "X", std::nullopt, true, std::nullopt},
                   {"X", "E1", std::nullopt, true, std::nullopt},
                   {"E1", "E2", std::nullopt, true, std::nullopt},
                   {"N2", "N1", std::nullopt, true, std::nullopt},
                   {"N1", "X", std::nullopt, true, std::nullopt},
                   {"X", "S1", std::nullopt, true, std::nullopt},
                   {"S1", "S2", std::nullopt, true, std::nullopt}});
}

// --- AddForklift. ---

TEST(FleetPlannerTest, AddForkliftRejectsNodeOutsideMap) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  FleetPlanner fleet(m, FreeTurnMotion());
  EXPECT_THAT(fleet.AddForklift("F1", map::NodeIndex(3), 0, std::nullopt),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'F1': node index 3")));
  EXPECT_THAT(fleet.AddForklift("F1", map::NodeIndex(-1), 0, std::nullopt),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("node index -1")));
  EXPECT_EQ(fleet.num_forklifts(), 0);
}

TEST(FleetPlannerTest, AddForkliftRejectsDuplicateId) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  FleetPlanner fleet(m, FreeTurnMotion());
  ASSERT_THAT(fleet.AddForklift("F1", NodeOf(m, "A"), 0, std::nullopt), IsOk());
  EXPECT_THAT(fleet.AddForklift("F1", NodeOf(m, "C"), 0, std::nullopt),
              StatusIs(absl::StatusCode::kAlreadyExists, HasSubstr("'F1' is already registered")));
  EXPECT_EQ(fleet.num_forklifts(), 1);
  EXPECT_TRUE(fleet.table().holds(fleet.table().NodeResource(NodeOf(m, "C"))).empty());
}

TEST(FleetPlannerTest, AddForkliftRejectsNodeHeldByAnother) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  FleetPlanner fleet(m, FreeTurnMotion());
  ASSERT_THAT(fleet.AddForklift("F1", NodeOf(m, "B"), 0, std::nullopt), IsOk());
  EXPECT_THAT(fleet.AddForklift("F2", NodeOf(m, "B"), 5000, std::nullopt),
              StatusIs(absl::StatusCode::kAlreadyExists, HasSubstr("node 'B'")));
  EXPECT_EQ(fleet.num_forklifts(), 1);
  EXPECT_EQ(fleet.FindForklift("F2"), std::nullopt);
}

TEST(FleetPlannerTest, AddForkliftHoldsItsNodeForGoodOrUntilGivenTime) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  FleetPlanner fleet(m, FreeTurnMotion());
  absl::StatusOr<OwnerId> f1 = fleet.AddForklift("F1", NodeOf(m, "A"), 1000, std::nullopt);
  absl::StatusOr<OwnerId> f2 = fleet.AddForklift("F2", NodeOf(m, "C"), 0, 90.0, 4000);
  ASSERT_THAT(f1, IsOk());
  ASSERT_THAT(f2, IsOk());
  EXPECT_THAT(fleet.FindForklift("F2"), Optional(*f2));
  EXPECT_EQ(fleet.forklift_id(*f1), "F1");
  const ReservationTable& table = fleet.table();
  ASSERT_EQ(table.holds(table.NodeResource(NodeOf(m, "A"))).size(), 1u);
  EXPECT_EQ(table.holds(table.NodeResource(NodeOf(m, "A")))[0].lo, 1000);
  EXPECT_EQ(table.holds(table.NodeResource(NodeOf(m, "A")))[0].hi, kForever);
  ASSERT_EQ(table.holds(table.NodeResource(NodeOf(m, "C"))).size(), 1u);
  EXPECT_EQ(table.holds(table.NodeResource(NodeOf(m, "C")))[0].hi, 4000);
  // After 4 s another forklift may come to C.
  EXPECT_THAT(fleet.AddForklift("F3", NodeOf(m, "C"), 4001, std::nullopt), IsOk());
}

TEST(FleetPlannerTest, RetiredForkliftHoldsNothingAndMayComeBack) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  FleetPlanner fleet(m, FreeTurnMotion());
  absl::StatusOr<OwnerId> f1 = fleet.AddForklift("F1", NodeOf(m, "A"), 0, std::nullopt);
  ASSERT_THAT(f1, IsOk());
  ASSERT_THAT(fleet.PlanMission(*f1, {StopAt(m, "C")}, 0, PlannerMode::kTimeWindowsManeuvers), IsOk());
  EXPECT_GT(fleet.table().total_holds(), 0u);
  ASSERT_THAT(fleet.Retire(*f1), IsOk());
  EXPECT_EQ(fleet.table().total_holds(), 0u);
  EXPECT_TRUE(fleet.retired(*f1));
  EXPECT_TRUE(fleet.ExportPlan().forklifts.empty());
  EXPECT_THAT(fleet.PlanMission(*f1, {StopAt(m, "B")}, 0, PlannerMode::kTimeWindowsManeuvers),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("out of service")));
  EXPECT_THAT(fleet.Retire(OwnerId(7)), StatusIs(absl::StatusCode::kNotFound));
  // Registering the id again brings it back, where it now stands.
  absl::StatusOr<OwnerId> again = fleet.AddForklift("F1", NodeOf(m, "B"), 10000, std::nullopt);
  ASSERT_THAT(again, IsOk());
  EXPECT_EQ(*again, *f1);
  EXPECT_FALSE(fleet.retired(*f1));
  EXPECT_EQ(fleet.ExportPlan().forklifts.size(), 1u);
  EXPECT_EQ(fleet.table().holds(fleet.table().NodeResource(NodeOf(m, "B"))).size(), 1u);
}

// --- PlanMission. ---

TEST(FleetPlannerTest, PlanMissionRejectsUnknownForklift) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  FleetPlanner fleet(m, FreeTurnMotion());
  EXPECT_THAT(fleet.PlanMission(OwnerId(0), {StopAt(m, "C")}, 0, PlannerMode::kTimeWindowsManeuvers),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("unknown forklift #0")));
}

TEST(FleetPlannerTest, PlanMissionRejectsStartBeforeRegistration) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  FleetPlanner fleet(m, FreeTurnMotion());
  absl::StatusOr<OwnerId> f = fleet.AddForklift("F1", NodeOf(m, "A"), 5000, std::nullopt);
  ASSERT_THAT(f, IsOk());
  EXPECT_THAT(fleet.PlanMission(*f, {StopAt(m, "C")}, 4000, PlannerMode::kTimeWindowsManeuvers),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'F1' cannot start")));
}

TEST(FleetPlannerTest, PlanMissionRejectsMissionWithoutStops) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  FleetPlanner fleet(m, FreeTurnMotion());
  absl::StatusOr<OwnerId> f = fleet.AddForklift("F1", NodeOf(m, "A"), 0, std::nullopt);
  ASSERT_THAT(f, IsOk());
  EXPECT_THAT(fleet.PlanMission(*f, {}, 0, PlannerMode::kTimeWindowsManeuvers),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'F1'")));
}

TEST(FleetPlannerTest, PlanMissionReservesRouteAndNextForkliftPlansAroundIt) {
  const map::WarehouseMap m = PlusMap();
  const map::MotionModel motion = FreeTurnMotion();
  FleetPlanner fleet(m, motion);
  absl::StatusOr<OwnerId> f1 = fleet.AddForklift("F1", NodeOf(m, "W2"), 0, std::nullopt);
  absl::StatusOr<OwnerId> f2 = fleet.AddForklift("F2", NodeOf(m, "N2"), 0, std::nullopt);
  ASSERT_THAT(f1, IsOk());
  ASSERT_THAT(f2, IsOk());
  absl::StatusOr<PlanResult> first =
      fleet.PlanMission(*f1, {StopAt(m, "E2")}, 0, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(first, IsOk());
  ASSERT_EQ(first->outcome, PlanOutcome::kFeasible) << first->reason;
  // The table now holds the route: X at 2 s and E2 from 4 s for good.
  const ReservationTable& table = fleet.table();
  ASSERT_EQ(table.holds(table.NodeResource(NodeOf(m, "X"))).size(), 1u);
  EXPECT_EQ(table.holds(table.NodeResource(NodeOf(m, "X")))[0].lo, 2000);
  EXPECT_EQ(table.holds(table.NodeResource(NodeOf(m, "X")))[0].owner, *f1);
  ASSERT_EQ(table.holds(table.NodeResource(NodeOf(m, "E2"))).size(), 1u);
  EXPECT_EQ(table.holds(table.NodeResource(NodeOf(m, "E2")))[0].hi, kForever);
  EXPECT_TRUE(table.holds(table.NodeResource(NodeOf(m, "W2"))).size() == 1 &&
              table.holds(table.NodeResource(NodeOf(m, "W2")))[0].hi == 0);

  absl::StatusOr<PlanResult> second =
      fleet.PlanMission(*f2, {StopAt(m, "S2")}, 0, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(second, IsOk());
  ASSERT_EQ(second->outcome, PlanOutcome::kFeasible) << second->reason;
  EXPECT_THAT(
      TimelineOf(fleet.route(*f2), m),
      ElementsAre("N2[0,0]", "N1[1000,2000]", "X[3000,3000]", "S1[4000,4000]", "S2[5000,5000]"));
  const check::CheckReport report = CheckFleet(fleet, motion);
  EXPECT_TRUE(report.ok()) << DescribeProblems(report);
}

TEST(FleetPlannerTest, FailedMissionLeavesForkliftParkedWithReason) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const map::MotionModel motion = FreeTurnMotion();
  FleetPlanner fleet(m, motion);
  absl::StatusOr<OwnerId> f1 = fleet.AddForklift("F1", NodeOf(m, "A"), 0, std::nullopt);
  ASSERT_THAT(fleet.AddForklift("F2", NodeOf(m, "C"), 0, std::nullopt), IsOk());
  ASSERT_THAT(f1, IsOk());
  absl::StatusOr<PlanResult> result =
      fleet.PlanMission(*f1, {StopAt(m, "C")}, 2000, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->outcome, PlanOutcome::kNoRouteInWindow);
  EXPECT_THAT(result->reason, HasSubstr("'C'"));
  EXPECT_TRUE(fleet.route(*f1).empty());
  // F1 still holds A for good, from its registration on.
  const absl::Span<const Hold> a = fleet.table().holds(fleet.table().NodeResource(NodeOf(m, "A")));
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a.front().lo, 0);
  EXPECT_EQ(a.back().hi, kForever);
  for (const Hold& h : a) EXPECT_EQ(h.owner, *f1);
  const plan::Plan plan = fleet.ExportPlan();
  ASSERT_EQ(plan.forklifts.size(), 2u);
  EXPECT_THAT(plan.forklifts[0].failure, Optional(HasSubstr("'C'")));
  ASSERT_EQ(plan.forklifts[0].waypoints.size(), 1u);
  EXPECT_EQ(plan.forklifts[0].waypoints[0].node, "A");
}

TEST(FleetPlannerTest, NextMissionStartsWhereTheLastEnded) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C", "D"});
  const map::MotionModel motion = FreeTurnMotion();
  FleetPlanner fleet(m, motion);
  absl::StatusOr<OwnerId> f = fleet.AddForklift("F1", NodeOf(m, "A"), 0, std::nullopt);
  ASSERT_THAT(f, IsOk());
  ASSERT_THAT(fleet.PlanMission(*f, {StopAt(m, "C")}, 0, PlannerMode::kTimeWindowsManeuvers),
              IsOk());
  EXPECT_THAT(fleet.PlanMission(*f, {StopAt(m, "A")}, 1000, PlannerMode::kTimeWindowsManeuvers),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("busy until 2 s")));
  absl::StatusOr<PlanResult> back =
      fleet.PlanMission(*f, {StopAt(m, "A")}, 3000, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(back, IsOk());
  ASSERT_EQ(back->outcome, PlanOutcome::kFeasible) << back->reason;
  EXPECT_THAT(TimelineOf(fleet.route(*f), m),
              ElementsAre("C[3000,3000]", "B[4000,4000]", "A[5000,5000]"));
  // Nothing of the first mission is left in the table after 3 s but C's stay.
  const ReservationTable& table = fleet.table();
  EXPECT_EQ(table.holds(table.NodeResource(NodeOf(m, "A"))).back().lo, 5000);
  EXPECT_EQ(table.holds(table.NodeResource(NodeOf(m, "C"))).back().hi, 3000);
  const check::CheckReport report = CheckFleet(fleet, motion);
  EXPECT_TRUE(report.ok()) << DescribeProblems(report);
}

// Issue 13: routing never forgot a past reservation, so its memory grew with
// warehouse time. Two planners get the same missions for four forklifts
// crossing a grid for two warehouse hours; the one told the time prunes.
// Every plan is the same, and its table stays bounded while the other grows.
TEST(FleetPlannerTest, PruningKeepsTheTableBoundedAndChangesNoPlan) {
  const map::WarehouseMap m = GridMap(6, 6);
  const map::MotionModel motion = FreeTurnMotion();
  FleetPlanner pruned(m, motion), full(m, motion);
  const std::vector<std::string> corners = {"x0y0", "x5y0", "x5y5", "x0y5"};
  std::vector<OwnerId> ids;
  for (size_t f = 0; f < corners.size(); ++f) {
    ASSERT_THAT(pruned.AddForklift(absl::StrCat("F", f), NodeOf(m, corners[f]), 0, std::nullopt), IsOk());
    absl::StatusOr<OwnerId> id = full.AddForklift(absl::StrCat("F", f), NodeOf(m, corners[f]), 0, std::nullopt);
    ASSERT_THAT(id, IsOk());
    ids.push_back(*id);
  }
  Ticks now = 0;
  size_t peak_early = 0, peak_late = 0;
  const int rounds = 360;  // 20 s each: two hours
  for (int round = 0; round < rounds; ++round) {
    (void)pruned.AdvanceClock(now);
    for (size_t f = 0; f < ids.size(); ++f) {
      const Route& was = full.route(ids[f]);
      const Ticks start = std::max(now, was.empty() ? Ticks{0} : was.end_time());
      (void)pruned.NoteMissionStart(start);
      // Round and round the corners, every other one the diagonal.
      const std::string& goal = corners[(f + static_cast<size_t>(round) + (round % 2 == 0 ? 1 : 2)) % corners.size()];
      absl::StatusOr<PlanResult> a = pruned.PlanMission(ids[f], {StopAt(m, goal)}, start, PlannerMode::kTimeWindowsManeuvers);
      absl::StatusOr<PlanResult> b = full.PlanMission(ids[f], {StopAt(m, goal)}, start, PlannerMode::kTimeWindowsManeuvers);
      ASSERT_THAT(a, IsOk());
      ASSERT_THAT(b, IsOk());
      ASSERT_EQ(a->outcome, b->outcome) << "round " << round << " forklift " << f;
      ASSERT_EQ(TimelineOf(pruned.route(ids[f]), m), TimelineOf(full.route(ids[f]), m))
          << "round " << round << " forklift " << f;
    }
    now += 20 * kTicksPerSecond;
    const size_t holds = pruned.table().total_holds();
    if (round >= rounds / 4 && round < rounds / 2) peak_early = std::max(peak_early, holds);
    if (round >= rounds / 2) peak_late = std::max(peak_late, holds);
  }
  EXPECT_GT(peak_early, 0u);
  EXPECT_LE(peak_late, peak_early + peak_early / 10) << "the pruned table grows with time";
  EXPECT_GT(full.table().total_holds(), 10 * peak_late);
  EXPECT_TRUE(CheckFleet(pruned, motion).ok());
}

// --- PlanBatch. ---

TEST(FleetPlannerTest, PlanBatchRejectsUnknownForklift) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  FleetPlanner fleet(m, FreeTurnMotion());
  EXPECT_THAT(fleet.PlanBatch({BatchItem{OwnerId(3), 0, {StopAt(m, "C")}}}, BatchOptions{}),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("#3")));
}

TEST(FleetPlannerTest, PlanBatchRejectsForkliftWithRoute) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  FleetPlanner fleet(m, FreeTurnMotion());
  absl::StatusOr<OwnerId> f = fleet.AddForklift("F1", NodeOf(m, "A"), 0, std::nullopt);
  ASSERT_THAT(f, IsOk());
  ASSERT_THAT(fleet.PlanMission(*f, {StopAt(m, "B")}, 0, PlannerMode::kTimeWindowsManeuvers),
              IsOk());
  EXPECT_THAT(fleet.PlanBatch({BatchItem{*f, 2000, {StopAt(m, "C")}}}, BatchOptions{}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'F1'")));
}

// Three separate corridors; the missions take 3 s, 1 s and 2 s.
struct ThreeLanes {
  ThreeLanes()
      : m(MapOrDie("lanes",
                   {{"a0", 0, 0, map::NodeKind::kAisle},
                    {"a1", 1, 0, map::NodeKind::kAisle},
                    {"a2", 2, 0, map::NodeKind::kAisle},
                    {"a3", 3, 0, map::NodeKind::kAisle},
                    {"b0", 0, 1, map::NodeKind::kAisle},
                    {"b1", 1, 1, map::NodeKind::kAisle},
                    {"c0", 0, 2, map::NodeKind::kAisle},
                    {"c1", 1, 2, map::NodeKind::kAisle},
                    {"c2", 2, 2, map::NodeKind::kAisle}},
                   {{"a0", "a1", std::nullopt, true, std::nullopt},
                    {"a1", "a2", std::nullopt, true, std::nullopt},
                    {"a2", "a3", std::nullopt, true, std::nullopt},
                    {"b0", "b1", std::nullopt, true, std::nullopt},
                    {"c0", "c1", std::nullopt, true, std::nullopt},
                    {"c1", "c2", std::nullopt, true, std::nullopt}})) {}

  absl::StatusOr<BatchResult> Plan(PriorityRule rule) {
    fleet.emplace(m, FreeTurnMotion());
    std::vector<BatchItem> items;
    for (const auto& [start, goal] : std::vector<std::pair<std::string, std::string>>{
             {"a0", "a3"}, {"b0", "b1"}, {"c0", "c2"}}) {
      absl::StatusOr<OwnerId> f = fleet->AddForklift(start, NodeOf(m, start), 0, std::nullopt);
      if (!f.ok()) return f.status();
      items.push_back({*f, 0, {StopAt(m, goal)}});
    }
    BatchOptions options;
    options.priority = rule;
    return fleet->PlanBatch(items, options);
  }

  const map::WarehouseMap m;
  std::optional<FleetPlanner> fleet;
};

TEST(FleetPlannerTest, PlanBatchGivenOrderKeepsInputOrder) {
  ThreeLanes lanes;
  absl::StatusOr<BatchResult> result = lanes.Plan(PriorityRule::kGivenOrder);
  ASSERT_THAT(result, IsOk());
  EXPECT_THAT(result->order, ElementsAre(0u, 1u, 2u));
  EXPECT_EQ(result->planned, 3);
  EXPECT_EQ(result->restarts, 0);
}

TEST(FleetPlannerTest, PlanBatchLongestFirstOrdersByMissionTime) {
  ThreeLanes lanes;
  absl::StatusOr<BatchResult> result = lanes.Plan(PriorityRule::kLongestFirst);
  ASSERT_THAT(result, IsOk());
  EXPECT_THAT(result->order, ElementsAre(0u, 2u, 1u));
  EXPECT_EQ(result->planned, 3);
}

TEST(FleetPlannerTest, PlanBatchShortestFirstOrdersByMissionTime) {
  ThreeLanes lanes;
  absl::StatusOr<BatchResult> result = lanes.Plan(PriorityRule::kShortestFirst);
  ASSERT_THAT(result, IsOk());
  EXPECT_THAT(result->order, ElementsAre(1u, 2u, 0u));
  EXPECT_EQ(result->planned, 3);
  EXPECT_THAT(result->outcomes,
              ElementsAre(PlanOutcome::kFeasible, PlanOutcome::kFeasible, PlanOutcome::kFeasible));
}

TEST(FleetPlannerTest, PriorityRuleNamesRoundTrip) {
  for (PriorityRule rule :
       {PriorityRule::kGivenOrder, PriorityRule::kLongestFirst, PriorityRule::kShortestFirst}) {
    EXPECT_THAT(ParsePriorityRule(PriorityRuleName(rule)), Optional(rule));
  }
  EXPECT_EQ(PriorityRuleName(PriorityRule::kLongestFirst), "longest-first");
  EXPECT_EQ(ParsePriorityRule("fastest"), std::nullopt);
}

// Corridor A-B-C-D-E with a pocket P off B. F0 (A -> E) comes first, but F1
// stands at C, on F0's only path, and must reach P: behind F0 it is trapped
// (F0 parks at the dead end E). Promoted to the front, F1 slips into P first
// and F0 follows one second later.
struct PocketBatch {
  PocketBatch()
      : m(MapOrDie("pocket",
                   {{"A", 0, 0, map::NodeKind::kAisle},
                    {"B", 1, 0, map::NodeKind::kAisle},
                    {"C", 2, 0, map::NodeKind::kAisle},
                    {"D", 3, 0, map::NodeKind::kAisle},
                    {"E", 4, 0, map::NodeKind::kAisle},
                    {"P", 1, 1, map::NodeKind::kAisle}},
                   {{"A", "B", std::nullopt, true, std::nullopt},
                    {"B", "C", std::nullopt, true, std::nullopt},
                    {"C", "D", std::nullopt, true, std::nullopt},
                    {"D", "E", std::nullopt, true, std::nullopt},
                    {"B", "P", std::nullopt, true, std::nullopt}})),
        fleet(m, FreeTurnMotion()) {}

  absl::StatusOr<BatchResult> Plan(PriorityRule rule, int max_restarts, bool local_repair = false) {
    absl::StatusOr<OwnerId> f0 = fleet.AddForklift("F0", NodeOf(m, "A"), 0, std::nullopt);
    absl::StatusOr<OwnerId> f1 = fleet.AddForklift("F1", NodeOf(m, "C"), 0, std::nullopt);
    if (!f0.ok()) return f0.status();
    if (!f1.ok()) return f1.status();
    BatchOptions options;
    options.priority = rule;
    options.max_restarts = max_restarts;
    options.local_repair = local_repair;
    return fleet.PlanBatch({{*f0, 0, {StopAt(m, "E")}}, {*f1, 0, {StopAt(m, "P")}}}, options);
  }

  const map::WarehouseMap m;
  FleetPlanner fleet;
};

TEST(FleetPlannerTest, PlanBatchPromotesFailedForkliftAndRestarts) {
  PocketBatch batch;
  absl::StatusOr<BatchResult> result = batch.Plan(PriorityRule::kGivenOrder, 20);
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->planned, 2);
  EXPECT_GE(result->restarts, 1);
  EXPECT_THAT(result->order, ElementsAre(1u, 0u));
  EXPECT_THAT(result->outcomes, ElementsAre(PlanOutcome::kFeasible, PlanOutcome::kFeasible));
  EXPECT_THAT(result->reasons, ElementsAre("", ""));
  const map::WarehouseMap& m = batch.m;
  EXPECT_THAT(TimelineOf(batch.fleet.route(OwnerId(1)), m),
              ElementsAre("C[0,0]", "B[1000,1000]", "P[2000,2000]"));
  EXPECT_THAT(
      TimelineOf(batch.fleet.route(OwnerId(0)), m),
      ElementsAre("A[0,1000]", "B[2000,2000]", "C[3000,3000]", "D[4000,4000]", "E[5000,5000]"));
  const check::CheckReport report = CheckFleet(batch.fleet, FreeTurnMotion());
  EXPECT_TRUE(report.ok()) << DescribeProblems(report);
  EXPECT_EQ(report.conflicts(), 0);
}

// F1 fails behind F0 (given order); the local repair takes F0 out (it drives
// through F1's start), plans F1 first, then F0 again: no restart needed.
TEST(FleetPlannerTest, PlanBatchLocalRepairAvoidsARestart) {
  PocketBatch batch;
  absl::StatusOr<BatchResult> result = batch.Plan(PriorityRule::kGivenOrder, 0, true);
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->planned, 2);
  EXPECT_EQ(result->restarts, 0);
  EXPECT_THAT(result->outcomes, ElementsAre(PlanOutcome::kFeasible, PlanOutcome::kFeasible));
  const map::WarehouseMap& m = batch.m;
  EXPECT_THAT(TimelineOf(batch.fleet.route(OwnerId(1)), m),
              ElementsAre("C[0,0]", "B[1000,1000]", "P[2000,2000]"));
  EXPECT_THAT(
      TimelineOf(batch.fleet.route(OwnerId(0)), m),
      ElementsAre("A[0,1000]", "B[2000,2000]", "C[3000,3000]", "D[4000,4000]", "E[5000,5000]"));
  const check::CheckReport report = CheckFleet(batch.fleet, FreeTurnMotion());
  EXPECT_TRUE(report.ok()) << DescribeProblems(report);
}

TEST(FleetPlannerTest, PlanBatchReportsProgressOfEveryPass) {
  PocketBatch batch;
  std::vector<std::string> calls;
  absl::StatusOr<OwnerId> f0 = batch.fleet.AddForklift("F0", NodeOf(batch.m, "A"), 0, std::nullopt);
  absl::StatusOr<OwnerId> f1 = batch.fleet.AddForklift("F1", NodeOf(batch.m, "C"), 0, std::nullopt);
  ASSERT_THAT(f0, IsOk());
  ASSERT_THAT(f1, IsOk());
  BatchOptions options;
  options.local_repair = false;
  options.progress = [&calls](int done, int total, int restarts) {
    calls.push_back(absl::StrCat(done, "/", total, "@", restarts));
  };
  absl::StatusOr<BatchResult> result = batch.fleet.PlanBatch(
      {{*f0, 0, {StopAt(batch.m, "E")}}, {*f1, 0, {StopAt(batch.m, "P")}}}, options);
  ASSERT_THAT(result, IsOk());
  // Pass 0: F1 fails and stands on F0's way, so F0 is planned again (and
  // fails too); pass 1 promotes them and plans both.
  EXPECT_THAT(calls, ElementsAre("1/2@0", "2/3@0", "3/3@0", "1/2@1", "2/2@1"));
}

// Without restarts, F1 fails and stays on its start C, which lies on F0's
// only way: F0 is planned again around it, cannot get past, and fails too.
TEST(FleetPlannerTest, PlanBatchWithoutRestartsKeepsFailure) {
  PocketBatch batch;
  absl::StatusOr<BatchResult> result = batch.Plan(PriorityRule::kGivenOrder, 0);
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->planned, 0);
  EXPECT_EQ(result->restarts, 0);
  EXPECT_THAT(result->outcomes,
              ElementsAre(PlanOutcome::kNoRouteInWindow, PlanOutcome::kNoRouteInWindow));
  EXPECT_THAT(result->reasons[1], HasSubstr("'P'"));
  const plan::Plan plan = batch.fleet.ExportPlan();
  ASSERT_EQ(plan.forklifts.size(), 2u);
  EXPECT_THAT(plan.forklifts[0].failure, Optional(HasSubstr("'E'")));
  EXPECT_THAT(plan.forklifts[1].failure, Optional(HasSubstr("'P'")));
}

TEST(FleetPlannerTest, PlanBatchShortestFirstNeedsNoRestartHere) {
  PocketBatch batch;
  absl::StatusOr<BatchResult> result = batch.Plan(PriorityRule::kShortestFirst, 20);
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->planned, 2);
  EXPECT_EQ(result->restarts, 0);
  EXPECT_THAT(result->order, ElementsAre(1u, 0u));
}

TEST(FleetPlannerTest, PlanBatchItemWithoutStopsStaysParked) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C", "D"});
  const map::MotionModel motion = FreeTurnMotion();
  FleetPlanner fleet(m, motion);
  absl::StatusOr<OwnerId> f0 = fleet.AddForklift("F0", NodeOf(m, "A"), 0, std::nullopt);
  absl::StatusOr<OwnerId> f1 = fleet.AddForklift("F1", NodeOf(m, "D"), 0, std::nullopt);
  ASSERT_THAT(f0, IsOk());
  ASSERT_THAT(f1, IsOk());
  absl::StatusOr<BatchResult> result =
      fleet.PlanBatch({{*f0, 0, {StopAt(m, "C")}}, {*f1, 0, {}}}, BatchOptions{});
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->planned, 2);
  EXPECT_TRUE(fleet.route(*f1).empty());
  const absl::Span<const Hold> d = fleet.table().holds(fleet.table().NodeResource(NodeOf(m, "D")));
  ASSERT_FALSE(d.empty());
  EXPECT_EQ(d.back().hi, kForever);
  EXPECT_EQ(d.back().owner, *f1);
  const check::CheckReport report = CheckFleet(fleet, motion);
  EXPECT_TRUE(report.ok()) << DescribeProblems(report);
}

TEST(FleetPlannerTest, PlanBatchLaterStartTimeHoldsStartNodeUntilThen) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C", "D"});
  const map::MotionModel motion = FreeTurnMotion();
  FleetPlanner fleet(m, motion);
  absl::StatusOr<OwnerId> f0 = fleet.AddForklift("F0", NodeOf(m, "A"), 0, std::nullopt);
  absl::StatusOr<OwnerId> f1 = fleet.AddForklift("F1", NodeOf(m, "C"), 0, std::nullopt);
  ASSERT_THAT(f0, IsOk());
  ASSERT_THAT(f1, IsOk());
  // F1 stays at C until its start at 5 s, then moves on to D; F0, bound for
  // C, waits at B meanwhile.
  absl::StatusOr<BatchResult> result =
      fleet.PlanBatch({{*f0, 0, {StopAt(m, "C")}}, {*f1, 5000, {StopAt(m, "D")}}}, BatchOptions{});
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->planned, 2);
  EXPECT_THAT(TimelineOf(fleet.route(*f1), m), ElementsAre("C[5000,5000]", "D[6000,6000]"));
  // F0 reaches C one step after F1 has left it.
  EXPECT_THAT(TimelineOf(fleet.route(*f0), m),
              ElementsAre("A[0,0]", "B[1000,5000]", "C[6000,6000]"));
  const check::CheckReport report = CheckFleet(fleet, motion);
  EXPECT_TRUE(report.ok()) << DescribeProblems(report);
}

// The exported metrics count the turns the plan really makes, as the checker
// counts them, whatever the planner mode.
TEST(FleetPlannerTest, ExportPlanTurnsMatchTheChecker) {
  const map::WarehouseMap m = GridMap(3, 3);
  const map::MotionModel motion = FreeTurnMotion();
  for (PlannerMode mode : {PlannerMode::kTimeWindows, PlannerMode::kTimeWindowsManeuvers}) {
    SCOPED_TRACE(PlannerModeName(mode));
    FleetPlanner fleet(m, motion);
    absl::StatusOr<OwnerId> f0 = fleet.AddForklift("F0", NodeOf(m, "x0y0"), 0, std::nullopt);
    absl::StatusOr<OwnerId> f1 = fleet.AddForklift("F1", NodeOf(m, "x0y2"), 0, std::nullopt);
    ASSERT_THAT(f0, IsOk());
    ASSERT_THAT(f1, IsOk());
    BatchOptions options;
    options.mode = mode;
    absl::StatusOr<BatchResult> result =
        fleet.PlanBatch({{*f0, 0, {StopAt(m, "x2y2")}}, {*f1, 0, {StopAt(m, "x2y0")}}}, options);
    ASSERT_THAT(result, IsOk());
    ASSERT_EQ(result->planned, 2);
    const plan::Plan plan = fleet.ExportPlan();
    const check::CheckReport report = check::CheckPlan(m, motion, plan);
    EXPECT_TRUE(report.ok()) << DescribeProblems(report);
    EXPECT_GE(report.turns, 2);  // corner to opposite corner: at least one turn each
    EXPECT_EQ(plan.metrics.turns, report.turns);
    EXPECT_DOUBLE_EQ(plan.metrics.makespan, std::max(plan.forklifts[0].waypoints.back().arrive,
                                                     plan.forklifts[1].waypoints.back().arrive));
  }
}

// "Forklifts left unplanned keep standing where they are": F1 stands at B and
// cannot be planned (its goal Z is on an island), so nobody may drive through
// B. F0's only way from A to C is through B.
TEST(FleetPlannerTest, PlanBatchRoutesNobodyThroughUnplannedForklift) {
  const map::WarehouseMap m = MapOrDie("island",
                                       {{"A", 0, 0, map::NodeKind::kAisle},
                                        {"B", 1, 0, map::NodeKind::kAisle},
                                        {"C", 2, 0, map::NodeKind::kAisle},
                                        {"Z", 5, 5, map::NodeKind::kAisle},
                                        {"Z2", 6, 5, map::NodeKind::kAisle}},
                                       {{"A", "B", std::nullopt, true, std::nullopt},
                                        {"B", "C", std::nullopt, true, std::nullopt},
                                        {"Z", "Z2", std::nullopt, true, std::nullopt}});
  const map::MotionModel motion = FreeTurnMotion();
  FleetPlanner fleet(m, motion);
  absl::StatusOr<OwnerId> f0 = fleet.AddForklift("F0", NodeOf(m, "A"), 0, std::nullopt);
  absl::StatusOr<OwnerId> f1 = fleet.AddForklift("F1", NodeOf(m, "B"), 0, std::nullopt);
  ASSERT_THAT(f0, IsOk());
  ASSERT_THAT(f1, IsOk());
  absl::StatusOr<BatchResult> result =
      fleet.PlanBatch({{*f0, 0, {StopAt(m, "C")}}, {*f1, 0, {StopAt(m, "Z")}}}, BatchOptions{});
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->outcomes[1], PlanOutcome::kUnreachable);
  // F1 holds B for good, as the table's invariant promises for a forklift
  // with no route ...
  const absl::Span<const Hold> b = fleet.table().holds(fleet.table().NodeResource(NodeOf(m, "B")));
  ASSERT_FALSE(b.empty());
  EXPECT_EQ(b.back().owner, *f1);
  EXPECT_EQ(b.back().hi, kForever);
  // ... and the plan, with F1 standing at B for good, has no conflict.
  plan::Plan plan = fleet.ExportPlan();
  for (plan::ForkliftPlan& fp : plan.forklifts) fp.failure.reset();
  const check::CheckReport report = check::CheckPlan(m, motion, plan);
  EXPECT_EQ(report.conflicts(), 0) << DescribeProblems(report);
}

}  // namespace
}  // namespace forklane::routing
