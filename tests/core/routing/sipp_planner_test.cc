// Hand-made cases for SippPlanner (Vivaldini et al. 2010, Steps 2-3, planned
// as Safe Interval Path Planning): every case has its exact expected route,
// written as "node[arrive,depart]" in ticks (ms). Unless a test says
// otherwise, forklifts drive 1 m/s on 1 m arcs (1 s per arc) and turning is
// free, so departures lie on a 1 s grid (discrete time, as in classic MAPF).
#include "core/routing/sipp_planner.h"

#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/check/conflict_checker.h"
#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/routing/fleet_planner.h"
#include "core/routing/reservation_table.h"
#include "core/routing/route.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/map_fixtures.h"
#include "tests/testing/status_matchers.h"

namespace forklane::routing {
namespace {

using ::forklane::testing::ArcOf;
using ::forklane::testing::CheckFleet;
using ::forklane::testing::CorridorMap;
using ::forklane::testing::CountTurns;
using ::forklane::testing::DescribeProblems;
using ::forklane::testing::FreeTurnMotion;
using ::forklane::testing::GridMap;
using ::forklane::testing::GridNodeId;
using ::forklane::testing::IsOk;
using ::forklane::testing::MapOrDie;
using ::forklane::testing::NodeOf;
using ::forklane::testing::NodesOf;
using ::forklane::testing::SlowTurnMotion;
using ::forklane::testing::StatusIs;
using ::forklane::testing::TimelineOf;
using ::testing::AnyOf;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr OwnerId kMe{0};
constexpr OwnerId kOther{1};

Stop StopAt(const map::WarehouseMap& m, absl::string_view id) {
  Stop stop;
  stop.node = NodeOf(m, id);
  return stop;
}

// A mission for forklift kMe from `from` through `stops`, parking at the last.
MissionRequest Request(const map::WarehouseMap& m, absl::string_view from,
                       const std::vector<std::string>& stops, Ticks start_time = 0) {
  MissionRequest request;
  request.forklift = kMe;
  request.start = NodeOf(m, from);
  request.start_time = start_time;
  for (const std::string& id : stops) request.stops.push_back(StopAt(m, id));
  return request;
}

// Plans `request` against `table` and reserves it for `owner` (parking at
// its end), as a higher-priority forklift.
void PlanAndReserve(const SippPlanner& planner, MissionRequest request, OwnerId owner,
                    ReservationTable& table) {
  request.forklift = owner;
  absl::StatusOr<PlanResult> result =
      planner.Plan(request, table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  ASSERT_THAT(ReserveRoute(result->route, owner, planner, true, table), IsOk());
}

ReservationTable TableFor(const map::WarehouseMap& m) {
  return ReservationTable(m.num_nodes(), m.num_arcs());
}

// --- Invalid requests. ---

TEST(SippPlannerTest, RejectsStartNodeOutsideMap) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, FreeTurnMotion());
  MissionRequest request = Request(m, "A", {"C"});
  request.start = map::NodeIndex(3);
  EXPECT_THAT(planner.Plan(request, TableFor(m), PlannerMode::kTimeWindowsManeuvers),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("start node index 3")));
  request.start = map::NodeIndex(-1);
  EXPECT_THAT(planner.Plan(request, TableFor(m), PlannerMode::kShortest),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("start node index -1")));
}

TEST(SippPlannerTest, RejectsStopNodeOutsideMap) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, FreeTurnMotion());
  MissionRequest request = Request(m, "A", {"B"});
  request.stops.push_back(Stop{});
  request.stops.back().node = map::NodeIndex(17);
  EXPECT_THAT(planner.Plan(request, TableFor(m), PlannerMode::kTimeWindowsManeuvers),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("stop node index 17")));
}

TEST(SippPlannerTest, RejectsMissionWithoutStops) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, FreeTurnMotion());
  EXPECT_THAT(planner.Plan(Request(m, "A", {}), TableFor(m), PlannerMode::kTimeWindowsManeuvers),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("at least one stop")));
}

TEST(SippPlannerTest, RejectsNegativeStartTime) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, FreeTurnMotion());
  EXPECT_THAT(
      planner.Plan(Request(m, "A", {"C"}, -1), TableFor(m), PlannerMode::kTimeWindowsManeuvers),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("start time -1 ms")));
}

TEST(SippPlannerTest, RejectsNegativeServiceTime) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, FreeTurnMotion());
  MissionRequest request = Request(m, "A", {"C"});
  request.stops[0].service = -5;
  EXPECT_THAT(planner.Plan(request, TableFor(m), PlannerMode::kTimeWindows),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("negative service time")));
}

TEST(SippPlannerTest, RejectsTableOfAnotherMap) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, FreeTurnMotion());
  EXPECT_THAT(planner.Plan(Request(m, "A", {"C"}), ReservationTable(2, 1),
                           PlannerMode::kTimeWindowsManeuvers),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("does not match the map")));
}

// --- Outcomes other than a route. ---

TEST(SippPlannerTest, GoalInAnotherComponentIsUnreachable) {
  const map::WarehouseMap m = MapOrDie(
      "two-islands",
      {{"A", 0, 0, map::NodeKind::kAisle},
       {"B", 1, 0, map::NodeKind::kAisle},
       {"C", 5, 0, map::NodeKind::kAisle},
       {"D", 6, 0, map::NodeKind::kAisle}},
      {{"A", "B", std::nullopt, true, std::nullopt}, {"C", "D", std::nullopt, true, std::nullopt}});
  const SippPlanner planner(m, FreeTurnMotion());
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "A", {"B", "D"}), TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->outcome, PlanOutcome::kUnreachable);
  EXPECT_THAT(result->reason, HasSubstr("node 'D' cannot be reached from node 'B'"));
  EXPECT_TRUE(result->route.empty());
}

TEST(SippPlannerTest, GoalParkedByAnotherForkliftIsNoRouteInWindow) {
  const map::WarehouseMap m = GridMap(6, 6);
  const SippPlanner planner(m, FreeTurnMotion());
  ReservationTable table = TableFor(m);
  ASSERT_THAT(table.Reserve(table.NodeResource(NodeOf(m, "x5y5")), 0, kForever, kOther), IsOk());
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "x0y0", {"x5y5"}), table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->outcome, PlanOutcome::kNoRouteInWindow);
  EXPECT_THAT(result->reason, HasSubstr("'x5y5'"));
  EXPECT_LT(result->stats.expansions, 100);  // refused up front, no search to the horizon
}

TEST(SippPlannerTest, GoalParkedLaterByAnotherForkliftIsNoRouteInWindow) {
  const map::WarehouseMap m = GridMap(6, 6);
  const SippPlanner planner(m, FreeTurnMotion());
  ReservationTable table = TableFor(m);
  ASSERT_THAT(table.Reserve(table.NodeResource(NodeOf(m, "x5y5")), 30000, kForever, kOther),
              IsOk());
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "x0y0", {"x5y5"}), table, PlannerMode::kTimeWindows);
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->outcome, PlanOutcome::kNoRouteInWindow);
  EXPECT_THAT(result->reason, HasSubstr("'x5y5'"));
}

TEST(SippPlannerTest, OnlyPathThroughParkedForkliftIsNoRouteInWindow) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C", "D"});
  const SippPlanner planner(m, SlowTurnMotion());
  ReservationTable table = TableFor(m);
  ASSERT_THAT(table.Reserve(table.NodeResource(NodeOf(m, "C")), 0, kForever, kOther), IsOk());
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "A", {"D"}), table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->outcome, PlanOutcome::kNoRouteInWindow);
  EXPECT_THAT(result->reason, HasSubstr("'D'"));
  EXPECT_LT(result->stats.expansions, 100);
}

TEST(SippPlannerTest, StartHeldByAnotherForkliftIsNoRouteInWindow) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, FreeTurnMotion());
  ReservationTable table = TableFor(m);
  ASSERT_THAT(table.Reserve(table.NodeResource(NodeOf(m, "A")), 0, 5000, kOther), IsOk());
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "A", {"C"}), table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->outcome, PlanOutcome::kNoRouteInWindow);
  EXPECT_THAT(result->reason, HasSubstr("start node 'A'"));
}

TEST(SippPlannerTest, TinyExpansionBudgetGivesUp) {
  const map::WarehouseMap m = GridMap(5, 5);
  const SippPlanner planner(m, FreeTurnMotion());
  SearchLimits limits;
  limits.max_expansions = 2;
  absl::StatusOr<PlanResult> result = planner.Plan(Request(m, "x0y0", {"x4y4"}), TableFor(m),
                                                   PlannerMode::kTimeWindowsManeuvers, {}, limits);
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->outcome, PlanOutcome::kGaveUp);
  EXPECT_THAT(result->reason, HasSubstr("expansion budget of 2"));
  EXPECT_TRUE(result->route.empty());
}

TEST(SippPlannerTest, ArrivalAfterHorizonIsNoRouteInWindow) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C", "D"});
  const SippPlanner planner(m, FreeTurnMotion());
  SearchLimits limits;
  limits.horizon = 2500;  // the goal is 3 s away
  absl::StatusOr<PlanResult> result = planner.Plan(Request(m, "A", {"D"}), TableFor(m),
                                                   PlannerMode::kTimeWindowsManeuvers, {}, limits);
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->outcome, PlanOutcome::kNoRouteInWindow);
}

// --- Free roads. ---

TEST(SippPlannerTest, DrivesStraightDownFreeCorridor) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, FreeTurnMotion());
  EXPECT_EQ(planner.time_step(), 1000);
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "A", {"C"}, 5000), TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m),
              ElementsAre("A[5000,5000]", "B[6000,6000]", "C[7000,7000]"));
  EXPECT_THAT(result->route.leg_ends, ElementsAre(2u));
  EXPECT_EQ(result->route.steps.back().stop, 0);
  EXPECT_EQ(result->route.turns, 0);
  EXPECT_EQ(result->route.end_time(), 7000);
}

// --- A forklift slowed down, or stalled at its start. ---

map::MotionModel MarginMotion() {
  map::MotionModel motion = SlowTurnMotion();  // departures on a 1 ms grid
  motion.safety_margin_seconds = 1.0;
  return motion;
}

TEST(SippPlannerTest, RejectsSpeedFactorOutOfRange) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, MarginMotion());
  MissionRequest request = Request(m, "A", {"C"});
  request.speed_factor = 0.0;
  EXPECT_THAT(planner.Plan(request, TableFor(m), PlannerMode::kTimeWindowsManeuvers),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("speed factor 0")));
}

TEST(SippPlannerTest, SlowedForkliftTakesLongerOnEveryArc) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, MarginMotion());
  MissionRequest request = Request(m, "A", {"C"});
  request.speed_factor = 0.5;
  absl::StatusOr<PlanResult> result = planner.Plan(request, TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m), ElementsAre("A[0,0]", "B[2000,2000]", "C[4000,4000]"));
}

// Another forklift holds B until 3 s. At full speed, the forklift from A
// may arrive right after (3.001 s). At half speed its body reaches B as far
// ahead in metres, that is twice as long before its arrival: it holds B
// from the margin's stretch (2 s) minus the margin (1 s) before it arrives,
// and twice the margin after it leaves.
TEST(SippPlannerTest, SlowedForkliftKeepsItsClearanceInMetres) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, MarginMotion());
  ReservationTable table = TableFor(m);
  ASSERT_THAT(table.Reserve(table.NodeResource(NodeOf(m, "B")), 0, 3000, kOther), IsOk());
  absl::StatusOr<PlanResult> full = planner.Plan(Request(m, "A", {"C"}), table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(full, IsOk());
  ASSERT_EQ(full->outcome, PlanOutcome::kFeasible) << full->reason;
  EXPECT_EQ(full->route.steps[1].arrive, 3001);

  MissionRequest request = Request(m, "A", {"C"});
  request.speed_factor = 0.5;
  absl::StatusOr<PlanResult> slow = planner.Plan(request, table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(slow, IsOk());
  ASSERT_EQ(slow->outcome, PlanOutcome::kFeasible) << slow->reason;
  const RouteStep b = slow->route.steps[1];
  EXPECT_EQ(b.arrive, 4001);
  ASSERT_THAT(ReserveRoute(slow->route, kMe, planner, true, table, 0.5), IsOk());
  const absl::Span<const Hold> held = table.holds(table.NodeResource(NodeOf(m, "B")));
  ASSERT_EQ(held.size(), 2u);
  EXPECT_EQ(held[1].owner, kMe);
  EXPECT_EQ(held[1].lo, b.arrive - 1000);
  EXPECT_EQ(held[1].hi, b.depart + 2000);
}

// Stalled at A until 2.5 s: it holds A from its start time and leaves then.
TEST(SippPlannerTest, StalledForkliftLeavesWhenReady) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, MarginMotion());
  MissionRequest request = Request(m, "A", {"C"}, 1000);
  request.ready = 2500;
  absl::StatusOr<PlanResult> result = planner.Plan(request, TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m), ElementsAre("A[1000,2500]", "B[3500,3500]", "C[4500,4500]"));
}

// When another forklift needs its start node before it is ready, there is
// no route: it cannot get out of the way.
TEST(SippPlannerTest, StalledForkliftCannotLeaveBeforeAnotherComes) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, MarginMotion());
  ReservationTable table = TableFor(m);
  ASSERT_THAT(table.Reserve(table.NodeResource(NodeOf(m, "A")), 3000, 4000, kOther), IsOk());
  MissionRequest request = Request(m, "A", {"C"}, 0);
  request.ready = 2500;  // it would have to leave by 2 s (the margin)
  absl::StatusOr<PlanResult> result = planner.Plan(request, table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->outcome, PlanOutcome::kNoRouteInWindow) << TimelineOf(result->route, m).size();
}

TEST(SippPlannerTest, ArcTimeFollowsLengthAndSpeedLimit) {
  const map::WarehouseMap m =
      MapOrDie("limits",
               {{"A", 0, 0, map::NodeKind::kAisle},
                {"B", 3, 0, map::NodeKind::kAisle},
                {"C", 3, 2, map::NodeKind::kAisle}},
               {{"A", "B", std::nullopt, true, std::nullopt}, {"B", "C", std::nullopt, true, 0.5}});
  const SippPlanner planner(m, FreeTurnMotion());
  EXPECT_EQ(planner.ArcTicks(ArcOf(m, "A", "B")), 3000);
  EXPECT_EQ(planner.ArcTicks(ArcOf(m, "B", "C")), 4000);  // 2 m at 0.5 m/s
  EXPECT_EQ(planner.time_step(), 1);                      // unequal arcs: continuous time
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "A", {"C"}), TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m), ElementsAre("A[0,0]", "B[3000,3000]", "C[7000,7000]"));
}

// --- Head-on in a corridor A-B-C-D-E with a pocket P off D and a bypass from
// E back to A. The first forklift drives A -> E and parks there; the second
// starts at E for A. It may slip into the pocket, let the first pass and
// follow the corridor (arrival 7 s), or take the bypass.

map::WarehouseMap HeadOnMap(int bypass_arcs) {
  std::vector<map::NodeSpec> nodes = {
      {"A", 0, 0, map::NodeKind::kAisle}, {"B", 1, 0, map::NodeKind::kAisle},
      {"C", 2, 0, map::NodeKind::kAisle}, {"D", 3, 0, map::NodeKind::kAisle},
      {"E", 4, 0, map::NodeKind::kAisle}, {"P", 3, 1, map::NodeKind::kAisle}};
  std::vector<map::ArcSpec> arcs = {{"A", "B", 1.0, true, std::nullopt},
                                    {"B", "C", 1.0, true, std::nullopt},
                                    {"C", "D", 1.0, true, std::nullopt},
                                    {"D", "E", 1.0, true, std::nullopt},
                                    {"D", "P", 1.0, true, std::nullopt}};
  std::string prev = "E";
  for (int i = 1; i < bypass_arcs; ++i) {
    const std::string id = absl::StrCat("Q", i);
    nodes.push_back({id, 4.0 - 4.0 * i / bypass_arcs, -1.0, map::NodeKind::kAisle});
    arcs.push_back({prev, id, 1.0, true, std::nullopt});  // every arc 1 m: discrete time
    prev = id;
  }
  arcs.push_back({prev, "A", 1.0, true, std::nullopt});
  return MapOrDie("head-on", std::move(nodes), std::move(arcs));
}

TEST(SippPlannerTest, HeadOnWaitsInPocketWhenBypassIsLonger) {
  const map::WarehouseMap m = HeadOnMap(9);  // bypass: 9 s
  const SippPlanner planner(m, FreeTurnMotion());
  ASSERT_EQ(planner.time_step(), 1000);
  ReservationTable table = TableFor(m);
  PlanAndReserve(planner, Request(m, "A", {"E"}), kOther, table);
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "E", {"A"}), table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m),
              ElementsAre("E[0,0]", "D[1000,1000]", "P[2000,3000]", "D[4000,4000]", "C[5000,5000]",
                          "B[6000,6000]", "A[7000,7000]"));
  EXPECT_THAT(ReserveRoute(result->route, kMe, planner, true, table), IsOk());
}

// The planner keeps its search buffers from one plan to the next: a search
// after a larger one (and one that gave up) plans as a fresh planner does.
TEST(SippPlannerTest, ASearchAfterOthersPlansAsAFreshPlannerDoes) {
  const map::WarehouseMap m = HeadOnMap(9);
  ReservationTable table = TableFor(m);
  {
    const SippPlanner reserving(m, FreeTurnMotion());
    PlanAndReserve(reserving, Request(m, "A", {"E"}), kOther, table);
  }
  const MissionRequest request = Request(m, "E", {"A"});
  const SippPlanner fresh(m, FreeTurnMotion());
  absl::StatusOr<PlanResult> alone = fresh.Plan(request, table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(alone, IsOk());
  ASSERT_EQ(alone->outcome, PlanOutcome::kFeasible) << alone->reason;

  const SippPlanner used(m, FreeTurnMotion());
  SearchLimits tight;
  tight.max_expansions = 2;
  absl::StatusOr<PlanResult> gave_up = used.Plan(request, table, PlannerMode::kTimeWindowsManeuvers, {}, tight);
  ASSERT_THAT(gave_up, IsOk());
  EXPECT_EQ(gave_up->outcome, PlanOutcome::kGaveUp);
  ASSERT_THAT(used.Plan(Request(m, "A", {"E", "A", "E"}), table, PlannerMode::kTimeWindowsManeuvers), IsOk());
  absl::StatusOr<PlanResult> after = used.Plan(request, table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(after, IsOk());
  ASSERT_EQ(after->outcome, PlanOutcome::kFeasible) << after->reason;
  EXPECT_EQ(TimelineOf(after->route, m), TimelineOf(alone->route, m));
  EXPECT_EQ(after->stats.expansions, alone->stats.expansions);
  EXPECT_EQ(after->stats.labels, alone->stats.labels);
}

TEST(SippPlannerTest, HeadOnTakesBypassWhenShorterThanWaiting) {
  const map::WarehouseMap m = HeadOnMap(5);  // bypass: 5 s
  const SippPlanner planner(m, FreeTurnMotion());
  ReservationTable table = TableFor(m);
  PlanAndReserve(planner, Request(m, "A", {"E"}), kOther, table);
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "E", {"A"}), table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m),
              ElementsAre("E[0,0]", "Q1[1000,1000]", "Q2[2000,2000]", "Q3[3000,3000]",
                          "Q4[4000,4000]", "A[5000,5000]"));
}

TEST(SippPlannerTest, HeadOnWithoutPocketOrBypassHasNoRoute) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C", "D", "E"});
  const SippPlanner planner(m, FreeTurnMotion());
  ReservationTable table = TableFor(m);
  PlanAndReserve(planner, Request(m, "A", {"E"}), kOther, table);
  // The arc is one resource for both directions: nobody squeezes past.
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "E", {"A"}), table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->outcome, PlanOutcome::kNoRouteInWindow);
}

// --- Crossing at the intersection X of a plus: W2-W1-X-E1-E2 and N2-N1-X-S1-S2.
// The first forklift crosses west to east, at X at 2 s; the second, north to
// south, would reach X at the same instant.

map::WarehouseMap PlusMap(bool with_long_spur) {
  std::vector<map::NodeSpec> nodes = {
      {"W2", -2, 0, map::NodeKind::kAisle},      {"W1", -1, 0, map::NodeKind::kAisle},
      {"X", 0, 0, map::NodeKind::kIntersection}, {"E1", 1, 0, map::NodeKind::kAisle},
      {"E2", 2, 0, map::NodeKind::kAisle},       {"N2", 0, 2, map::NodeKind::kAisle},
      {"N1", 0, 1, map::NodeKind::kAisle},       {"S1", 0, -1, map::NodeKind::kAisle},
      {"S2", 0, -2, map::NodeKind::kAisle}};
  std::vector<map::ArcSpec> arcs = {{"W2", "W1", std::nullopt, true, std::nullopt},
                                    {"W1", "X", std::nullopt, true, std::nullopt},
                                    {"X", "E1", std::nullopt, true, std::nullopt},
                                    {"E1", "E2", std::nullopt, true, std::nullopt},
                                    {"N2", "N1", std::nullopt, true, std::nullopt},
                                    {"N1", "X", std::nullopt, true, std::nullopt},
                                    {"X", "S1", std::nullopt, true, std::nullopt},
                                    {"S1", "S2", std::nullopt, true, std::nullopt}};
  if (with_long_spur) {  // one arc of 1.5 m: time is no longer discrete
    nodes.push_back({"Z", -2, 1.5, map::NodeKind::kAisle});
    arcs.push_back({"W2", "Z", std::nullopt, true, std::nullopt});
  }
  return MapOrDie("plus", std::move(nodes), std::move(arcs));
}

TEST(SippPlannerTest, CrossingWaitsOneStepInDiscreteTime) {
  const map::WarehouseMap m = PlusMap(false);
  const SippPlanner planner(m, FreeTurnMotion());
  ASSERT_EQ(planner.time_step(), 1000);
  ReservationTable table = TableFor(m);
  PlanAndReserve(planner, Request(m, "W2", {"E2"}), kOther, table);
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "N2", {"S2"}), table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  // X is held [2000, 2000]: the next free grid instant is 3000.
  EXPECT_THAT(TimelineOf(result->route, m), ElementsAre("N2[0,0]", "N1[1000,2000]", "X[3000,3000]",
                                                        "S1[4000,4000]", "S2[5000,5000]"));
}

TEST(SippPlannerTest, CrossingEntersOneTickAfterInContinuousTime) {
  const map::WarehouseMap m = PlusMap(true);
  const SippPlanner planner(m, FreeTurnMotion());
  ASSERT_EQ(planner.time_step(), 1);
  ReservationTable table = TableFor(m);
  PlanAndReserve(planner, Request(m, "W2", {"E2"}), kOther, table);
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "N2", {"S2"}), table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  // Closed intervals: X is held at 2000 itself, so the second enters at 2001.
  EXPECT_THAT(TimelineOf(result->route, m), ElementsAre("N2[0,0]", "N1[1000,1001]", "X[2001,2001]",
                                                        "S1[3001,3001]", "S2[4001,4001]"));
}

TEST(SippPlannerTest, SafetyMarginDelaysEntryByMargin) {
  const map::WarehouseMap m = PlusMap(true);
  map::MotionModel motion = FreeTurnMotion();
  motion.safety_margin_seconds = 1.5;
  const SippPlanner planner(m, motion);
  ASSERT_EQ(planner.margin(), 1500);
  ReservationTable table = TableFor(m);
  PlanAndReserve(planner, Request(m, "W2", {"E2"}), kOther, table);
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "N2", {"S2"}), table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  // X is held [2000, 3500] by the first forklift.
  EXPECT_THAT(TimelineOf(result->route, m), ElementsAre("N2[0,0]", "N1[1000,2501]", "X[3501,3501]",
                                                        "S1[4501,4501]", "S2[5501,5501]"));
}

// --- Waiting versus detours. ---

TEST(SippPlannerTest, DetoursAroundParkedForklift) {
  const map::WarehouseMap m = GridMap(3, 2);
  const SippPlanner planner(m, FreeTurnMotion());
  ReservationTable table = TableFor(m);
  ASSERT_THAT(table.Reserve(table.NodeResource(NodeOf(m, "x1y0")), 0, kForever, kOther), IsOk());
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "x0y0", {"x2y0"}), table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m),
              ElementsAre("x0y0[0,0]", "x0y1[1000,1000]", "x1y1[2000,2000]", "x2y1[3000,3000]",
                          "x2y0[4000,4000]"));
}

// A(0,0) - X(1,0) - B(2,0) directly (2 s), or A - Y1 - Y2 - Y3 - B around (4 s).
map::WarehouseMap ShortcutMap() {
  return MapOrDie("shortcut",
                  {{"A", 0, 0, map::NodeKind::kAisle},
                   {"X", 1, 0, map::NodeKind::kAisle},
                   {"B", 2, 0, map::NodeKind::kAisle},
                   {"Y1", 0, 1, map::NodeKind::kAisle},
                   {"Y2", 1, 1, map::NodeKind::kAisle},
                   {"Y3", 2, 1, map::NodeKind::kAisle}},
                  {{"A", "X", std::nullopt, true, std::nullopt},
                   {"X", "B", std::nullopt, true, std::nullopt},
                   {"A", "Y1", std::nullopt, true, std::nullopt},
                   {"Y1", "Y2", std::nullopt, true, std::nullopt},
                   {"Y2", "Y3", std::nullopt, true, std::nullopt},
                   {"Y3", "B", std::nullopt, true, std::nullopt}});
}

TEST(SippPlannerTest, WaitsWhenWaitingBeatsDetour) {
  const map::WarehouseMap m = ShortcutMap();
  const SippPlanner planner(m, FreeTurnMotion());
  ReservationTable table = TableFor(m);
  ASSERT_THAT(table.Reserve(table.NodeResource(NodeOf(m, "X")), 0, 1500, kOther), IsOk());
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "A", {"B"}), table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m),
              ElementsAre("A[0,1000]", "X[2000,2000]", "B[3000,3000]"));
}

TEST(SippPlannerTest, DetoursWhenDetourBeatsWaiting) {
  const map::WarehouseMap m = ShortcutMap();
  const SippPlanner planner(m, FreeTurnMotion());
  ReservationTable table = TableFor(m);
  ASSERT_THAT(table.Reserve(table.NodeResource(NodeOf(m, "X")), 0, 5000, kOther), IsOk());
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "A", {"B"}), table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m), ElementsAre("A[0,0]", "Y1[1000,1000]", "Y2[2000,2000]",
                                                        "Y3[3000,3000]", "B[4000,4000]"));
}

TEST(SippPlannerTest, WaitsForArcHeldInOppositeDirection) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, FreeTurnMotion());
  ReservationTable table = TableFor(m);
  // Another forklift is on the arc B-C (either direction) until 3 s.
  ASSERT_THAT(table.Reserve(table.ArcResource(ArcOf(m, "B", "C")), 0, 2999, kOther), IsOk());
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "A", {"C"}), table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m), ElementsAre("A[0,0]", "B[1000,3000]", "C[4000,4000]"));
}

// --- Maneuvers. ---

TEST(SippPlannerTest, PrefersLShapeOverStaircaseOfEqualLength) {
  const map::WarehouseMap m = GridMap(3, 3);
  const SippPlanner planner(m, FreeTurnMotion());
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "x0y0", {"x2y2"}), TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_EQ(result->route.end_time(), 4000);
  EXPECT_EQ(result->route.turns, 1);
  EXPECT_EQ(CountTurns(result->route, m, std::nullopt, {StopAt(m, "x2y2")}), 1);
  EXPECT_THAT(NodesOf(result->route, m),
              AnyOf(ElementsAre("x0y0", "x1y0", "x2y0", "x2y1", "x2y2"),
                    ElementsAre("x0y0", "x0y1", "x0y2", "x1y2", "x2y2")));
}

TEST(SippPlannerTest, StartHeadingPicksTheLShapeWithoutInitialTurn) {
  const map::WarehouseMap m = GridMap(3, 3);
  const SippPlanner planner(m, FreeTurnMotion());
  MissionRequest request = Request(m, "x0y0", {"x2y2"});
  request.start_heading_deg = 90.0;  // facing +y
  absl::StatusOr<PlanResult> result =
      planner.Plan(request, TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m),
              ElementsAre("x0y0[0,0]", "x0y1[1000,1000]", "x0y2[2000,2000]", "x1y2[3000,3000]",
                          "x2y2[4000,4000]"));
  EXPECT_EQ(result->route.turns, 1);
}

// The route's turn count is documented as its heading changes, whatever the
// mode; with free turns kTimeWindows does not track headings at all.
TEST(SippPlannerTest, RouteTurnsCountHeadingChangesInEveryMode) {
  const map::WarehouseMap m = GridMap(3, 3);
  for (const map::MotionModel& motion : {FreeTurnMotion(), SlowTurnMotion()}) {
    const SippPlanner planner(m, motion);
    for (PlannerMode mode :
         {PlannerMode::kShortest, PlannerMode::kTimeWindows, PlannerMode::kTimeWindowsManeuvers}) {
      SCOPED_TRACE(::testing::Message()
                   << PlannerModeName(mode) << ", turn rate " << motion.turn_rate_dps);
      absl::StatusOr<PlanResult> result =
          planner.Plan(Request(m, "x0y0", {"x2y2"}), TableFor(m), mode);
      ASSERT_THAT(result, IsOk());
      ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
      EXPECT_EQ(result->route.turns,
                CountTurns(result->route, m, std::nullopt, {StopAt(m, "x2y2")}))
          << ::testing::PrintToString(NodesOf(result->route, m));
    }
  }
}

// A 3x3 grid, from corner x0y0 to corner x2y2 (4 s). Another forklift holds
// x1y0 over [1, 3.5] s and x0y1 over [1, 2.5] s, so every route waits 2 s at
// the start and arrives at 6 s. The maneuver mode takes the only L that fits
// (1 turn); the plain time-window mode breaks the tie without regard to turns
// and, with the current tie-break, takes a route with 2 turns.
TEST(SippPlannerTest, ManeuverModeTurnsLessThanTimeWindowsModeAfterWaiting) {
  const map::WarehouseMap m = GridMap(3, 3);
  const SippPlanner planner(m, FreeTurnMotion());
  ReservationTable table = TableFor(m);
  ASSERT_THAT(table.Reserve(table.NodeResource(NodeOf(m, "x1y0")), 1000, 3500, kOther), IsOk());
  ASSERT_THAT(table.Reserve(table.NodeResource(NodeOf(m, "x0y1")), 1000, 2500, kOther), IsOk());
  const std::vector<Stop> stops = {StopAt(m, "x2y2")};
  absl::StatusOr<PlanResult> plain =
      planner.Plan(Request(m, "x0y0", {"x2y2"}), table, PlannerMode::kTimeWindows);
  absl::StatusOr<PlanResult> maneuvers =
      planner.Plan(Request(m, "x0y0", {"x2y2"}), table, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(plain, IsOk());
  ASSERT_THAT(maneuvers, IsOk());
  ASSERT_EQ(plain->outcome, PlanOutcome::kFeasible) << plain->reason;
  ASSERT_EQ(maneuvers->outcome, PlanOutcome::kFeasible) << maneuvers->reason;
  EXPECT_THAT(TimelineOf(maneuvers->route, m),
              ElementsAre("x0y0[0,2000]", "x0y1[3000,3000]", "x0y2[4000,4000]", "x1y2[5000,5000]",
                          "x2y2[6000,6000]"));
  EXPECT_EQ(maneuvers->route.turns, 1);
  EXPECT_EQ(plain->route.end_time(), 6000);
  const int plain_turns = CountTurns(plain->route, m, std::nullopt, stops);
  EXPECT_GT(plain_turns, 1) << ::testing::PrintToString(TimelineOf(plain->route, m));
}

// L-shaped A(0,0) - B(1,0) - C(1,1) at 5 deg/s: the left turn at B is 18 s.
map::WarehouseMap ElbowMap() {
  return MapOrDie(
      "elbow",
      {{"A", 0, 0, map::NodeKind::kAisle},
       {"B", 1, 0, map::NodeKind::kAisle},
       {"C", 1, 1, map::NodeKind::kAisle}},
      {{"A", "B", std::nullopt, true, std::nullopt}, {"B", "C", std::nullopt, true, std::nullopt}});
}

TEST(SippPlannerTest, NinetyDegreeTurnTakesEighteenSeconds) {
  const map::WarehouseMap m = ElbowMap();
  const SippPlanner planner(m, SlowTurnMotion());
  EXPECT_EQ(planner.TurnTicks(0.0, 90.0), 18000);
  EXPECT_EQ(planner.TurnTicks(180.0, -90.0), 18000);
  EXPECT_EQ(planner.time_step(), 1);
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "A", {"C"}), TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m),
              ElementsAre("A[0,0]", "B[1000,19000]", "C[20000,20000]"));
  EXPECT_EQ(result->route.turns, 1);
}

TEST(SippPlannerTest, StartHeadingTurnCountsToo) {
  const map::WarehouseMap m = ElbowMap();
  const SippPlanner planner(m, SlowTurnMotion());
  MissionRequest request = Request(m, "A", {"C"});
  request.start_heading_deg = 90.0;  // must first turn right to face B
  absl::StatusOr<PlanResult> result =
      planner.Plan(request, TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m),
              ElementsAre("A[0,18000]", "B[19000,37000]", "C[38000,38000]"));
  EXPECT_EQ(result->route.turns, 2);
}

TEST(SippPlannerTest, StationHeadingForcesTurnsAroundService) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, SlowTurnMotion());
  MissionRequest request = Request(m, "A", {"B", "C"});
  request.stops[0].action = plan::Action::kLoad;
  request.stops[0].heading_deg = 90.0;  // the rack faces +y
  request.stops[0].service = 20000;
  absl::StatusOr<PlanResult> result =
      planner.Plan(request, TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  // At B: 18 s to face the rack, 20 s of loading, 18 s back to the aisle.
  EXPECT_THAT(TimelineOf(result->route, m),
              ElementsAre("A[0,0]", "B[1000,57000]", "C[58000,58000]"));
  EXPECT_THAT(result->route.leg_ends, ElementsAre(1u, 2u));
  EXPECT_EQ(result->route.turns, 2);
}

TEST(SippPlannerTest, ServiceTimeDelaysNextStopByExactlyThatTime) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C", "D"});
  const SippPlanner planner(m, SlowTurnMotion());  // continuous time
  MissionRequest request = Request(m, "A", {"B", "D"});
  absl::StatusOr<PlanResult> quick =
      planner.Plan(request, TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  request.stops[0].service = 7500;
  absl::StatusOr<PlanResult> served =
      planner.Plan(request, TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(quick, IsOk());
  ASSERT_THAT(served, IsOk());
  ASSERT_EQ(quick->outcome, PlanOutcome::kFeasible) << quick->reason;
  ASSERT_EQ(served->outcome, PlanOutcome::kFeasible) << served->reason;
  EXPECT_EQ(quick->route.end_time(), 3000);
  EXPECT_EQ(served->route.end_time(), 3000 + 7500);
  EXPECT_THAT(TimelineOf(served->route, m),
              ElementsAre("A[0,0]", "B[1000,8500]", "C[9500,9500]", "D[10500,10500]"));
}

TEST(SippPlannerTest, ServiceTimeOnTimeGridDelaysNextStopByExactlyThatTime) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C", "D"});
  const SippPlanner planner(m, FreeTurnMotion());  // 1 s grid
  MissionRequest request = Request(m, "A", {"B", "D"});
  request.stops[0].service = 3000;
  absl::StatusOr<PlanResult> served =
      planner.Plan(request, TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(served, IsOk());
  ASSERT_EQ(served->outcome, PlanOutcome::kFeasible) << served->reason;
  EXPECT_EQ(served->route.end_time(), 3000 + 3000);
}

TEST(SippPlannerTest, StopAtTheStartIsServedBeforeLeaving) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, FreeTurnMotion());
  MissionRequest request = Request(m, "A", {"A", "C"});
  request.stops[0].service = 4000;
  absl::StatusOr<PlanResult> result =
      planner.Plan(request, TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m),
              ElementsAre("A[0,4000]", "B[5000,5000]", "C[6000,6000]"));
  EXPECT_THAT(result->route.leg_ends, ElementsAre(0u, 2u));
  EXPECT_EQ(result->route.steps[0].stop, 0);
}

// A hub H with 300 spokes around it: H has 300 ways in. The heading the
// forklift arrives with must be known whichever spoke it comes from.
TEST(SippPlannerTest, HubWithManyWaysInKeepsArrivalHeading) {
  constexpr int kSpokes = 300;
  std::vector<map::NodeSpec> nodes = {{"H", 0, 0, map::NodeKind::kIntersection}};
  std::vector<map::ArcSpec> arcs;
  for (int i = 0; i < kSpokes; ++i) {
    const double angle = 2.0 * 3.14159265358979323846 * i / kSpokes;
    nodes.push_back(
        {absl::StrCat("s", i), std::cos(angle), std::sin(angle), map::NodeKind::kAisle});
    arcs.push_back({absl::StrCat("s", i), "H", 1.0, true, std::nullopt});
  }
  const map::WarehouseMap m = MapOrDie("hub", std::move(nodes), std::move(arcs));
  const SippPlanner planner(m, SlowTurnMotion());
  // From the last spoke, leave a quarter turn to the left (75 spokes further
  // round than straight on).
  const std::string from = absl::StrCat("s", kSpokes - 1);
  const std::string to = absl::StrCat("s", (kSpokes - 1 + kSpokes / 2 + kSpokes / 4) % kSpokes);
  const map::Node& hub = m.node(NodeOf(m, "H"));
  const Ticks turn = planner.TurnTicks(map::HeadingDeg(m.node(NodeOf(m, from)), hub),
                                       map::HeadingDeg(hub, m.node(NodeOf(m, to))));
  ASSERT_NEAR(static_cast<double>(turn), 18000.0, 1.0);
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, from, {to}), TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  ASSERT_EQ(result->route.steps.size(), 3u);
  EXPECT_EQ(result->route.steps[1].depart - result->route.steps[1].arrive, turn)
      << ::testing::PrintToString(TimelineOf(result->route, m));
  EXPECT_EQ(result->route.end_time(), 1000 + turn + 1000);
}

// --- Blockages. ---

TEST(SippPlannerTest, BlockedArcIsAvoided) {
  const map::WarehouseMap m = GridMap(2, 2);
  const SippPlanner planner(m, FreeTurnMotion());
  Blockages blocked;
  blocked.arcs.insert(ArcOf(m, "x0y0", "x1y0"));
  absl::StatusOr<PlanResult> result = planner.Plan(Request(m, "x0y0", {"x1y0"}), TableFor(m),
                                                   PlannerMode::kTimeWindowsManeuvers, blocked);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m),
              ElementsAre("x0y0[0,0]", "x0y1[1000,1000]", "x1y1[2000,2000]", "x1y0[3000,3000]"));
}

TEST(SippPlannerTest, BlockedNodeIsAvoided) {
  const map::WarehouseMap m = GridMap(3, 2);
  const SippPlanner planner(m, FreeTurnMotion());
  Blockages blocked;
  blocked.nodes.insert(NodeOf(m, "x1y0"));
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "x0y0", {"x2y0"}), TableFor(m), PlannerMode::kTimeWindows, blocked);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(NodesOf(result->route, m), ElementsAre("x0y0", "x0y1", "x1y1", "x2y1", "x2y0"));
}

TEST(SippPlannerTest, BlockingTheOnlyWayIsUnreachable) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, FreeTurnMotion());
  Blockages blocked;
  blocked.arcs.insert(ArcOf(m, "B", "C"));
  for (PlannerMode mode : {PlannerMode::kShortest, PlannerMode::kTimeWindowsManeuvers}) {
    absl::StatusOr<PlanResult> result =
        planner.Plan(Request(m, "A", {"C"}), TableFor(m), mode, blocked);
    ASSERT_THAT(result, IsOk());
    EXPECT_EQ(result->outcome, PlanOutcome::kUnreachable) << PlannerModeName(mode);
    EXPECT_THAT(result->reason, HasSubstr("node 'C' cannot be reached from node 'A'"));
    EXPECT_THAT(result->reason, HasSubstr("blocked"));
  }
}

TEST(SippPlannerTest, BlockedGoalNodeIsUnreachable) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, FreeTurnMotion());
  Blockages blocked;
  blocked.nodes.insert(NodeOf(m, "C"));
  absl::StatusOr<PlanResult> result = planner.Plan(Request(m, "A", {"C"}), TableFor(m),
                                                   PlannerMode::kTimeWindowsManeuvers, blocked);
  ASSERT_THAT(result, IsOk());
  EXPECT_EQ(result->outcome, PlanOutcome::kUnreachable) << result->reason;
  EXPECT_THAT(result->reason, HasSubstr("'C'"));
}

// --- The kShortest baseline. ---

TEST(SippPlannerTest, ShortestModeDrivesThroughOthersHolds) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, FreeTurnMotion());
  ReservationTable table = TableFor(m);
  ASSERT_THAT(table.Reserve(table.NodeResource(NodeOf(m, "B")), 0, kForever, kOther), IsOk());
  absl::StatusOr<PlanResult> result =
      planner.Plan(Request(m, "A", {"C"}), table, PlannerMode::kShortest);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_THAT(TimelineOf(result->route, m), ElementsAre("A[0,0]", "B[1000,1000]", "C[2000,2000]"));
  EXPECT_THAT(result->route.leg_ends, ElementsAre(2u));
}

TEST(SippPlannerTest, ShortestModeTimesIncludeTurnsAndService) {
  const map::WarehouseMap m = ElbowMap();
  const SippPlanner planner(m, SlowTurnMotion());
  MissionRequest request = Request(m, "A", {"B", "C"});
  request.stops[0].service = 5000;
  request.stops[0].heading_deg = 180.0;
  absl::StatusOr<PlanResult> result = planner.Plan(request, TableFor(m), PlannerMode::kShortest);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  // At B: 36 s to face 180, 5 s of service, 18 s to face C (90).
  EXPECT_THAT(TimelineOf(result->route, m),
              ElementsAre("A[0,0]", "B[1000,60000]", "C[61000,61000]"));
  EXPECT_THAT(result->route.leg_ends, ElementsAre(1u, 2u));
  EXPECT_EQ(result->route.turns, 2);
}

// --- A whole mission: start -> load -> unload -> depot. ---
//
//   S(0,0) - L(1,0) - M(2,0) - U(3,0)      load at L facing +y (the rack),
//                     |                    unload at U (any heading),
//                     Dp(2,1)              park at the depot Dp.
map::WarehouseMap MissionMap() {
  return MapOrDie("mission",
                  {{"S", 0, 0, map::NodeKind::kAisle},
                   {"L", 1, 0, map::NodeKind::kShelf},
                   {"M", 2, 0, map::NodeKind::kIntersection},
                   {"U", 3, 0, map::NodeKind::kUnloading},
                   {"Dp", 2, 1, map::NodeKind::kDepot}},
                  {{"S", "L", std::nullopt, true, std::nullopt},
                   {"L", "M", std::nullopt, true, std::nullopt},
                   {"M", "U", std::nullopt, true, std::nullopt},
                   {"M", "Dp", std::nullopt, true, std::nullopt}},
                  {{"load1", "L", map::StationKind::kLoading, 90.0},
                   {"unload1", "U", map::StationKind::kUnloading, std::nullopt},
                   {"depot1", "Dp", map::StationKind::kDepot, std::nullopt}});
}

map::MotionModel MissionMotion() {
  map::MotionModel motion = SlowTurnMotion();
  motion.load_seconds = 20.0;
  motion.unload_seconds = 10.0;
  return motion;
}

std::vector<Stop> MissionStops(const map::WarehouseMap& m) {
  Stop load = StopAt(m, "L");
  load.action = plan::Action::kLoad;
  load.station = "load1";
  load.service = 20000;
  load.heading_deg = 90.0;
  Stop unload = StopAt(m, "U");
  unload.action = plan::Action::kUnload;
  unload.station = "unload1";
  unload.service = 10000;
  return {load, unload, StopAt(m, "Dp")};
}

TEST(SippPlannerTest, MultiStopMissionServesEveryStopInOrder) {
  const map::WarehouseMap m = MissionMap();
  const SippPlanner planner(m, MissionMotion());
  MissionRequest request = Request(m, "S", {});
  request.stops = MissionStops(m);
  request.start_heading_deg = 0.0;
  absl::StatusOr<PlanResult> result =
      planner.Plan(request, TableFor(m), PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  const Route& route = result->route;
  // L: turn to the rack 18 s + load 20 s + turn back 18 s. U: unload 10 s +
  // U-turn 36 s. M: turn from west to north 18 s.
  EXPECT_THAT(TimelineOf(route, m),
              ElementsAre("S[0,0]", "L[1000,57000]", "M[58000,58000]", "U[59000,105000]",
                          "M[106000,124000]", "Dp[125000,125000]"));
  EXPECT_THAT(route.leg_ends, ElementsAre(1u, 3u, 5u));
  std::vector<int> stop_of_step;
  for (const RouteStep& step : route.steps) stop_of_step.push_back(step.stop);
  EXPECT_THAT(stop_of_step, ElementsAre(-1, 0, -1, 1, -1, 2));
  EXPECT_EQ(route.turns, 4);
  EXPECT_EQ(CountTurns(route, m, 0.0, request.stops), 4);
}

TEST(SippPlannerTest, MultiStopMissionPassesTheChecker) {
  const map::WarehouseMap m = MissionMap();
  const map::MotionModel motion = MissionMotion();
  FleetPlanner fleet(m, motion);
  absl::StatusOr<OwnerId> f = fleet.AddForklift("F1", NodeOf(m, "S"), 0, 0.0);
  ASSERT_THAT(f, IsOk());
  absl::StatusOr<PlanResult> result =
      fleet.PlanMission(*f, MissionStops(m), 0, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(result, IsOk());
  ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
  EXPECT_EQ(result->route.end_time(), 125000);
  const check::CheckReport report = CheckFleet(fleet, motion);
  EXPECT_TRUE(report.ok()) << DescribeProblems(report);
  EXPECT_EQ(report.turns, 4);
  const plan::Plan plan = fleet.ExportPlan();
  ASSERT_EQ(plan.forklifts.size(), 1u);
  ASSERT_EQ(plan.forklifts[0].waypoints.size(), 6u);
  EXPECT_EQ(plan.forklifts[0].waypoints[1].action, plan::Action::kLoad);
  EXPECT_EQ(plan.forklifts[0].waypoints[1].station, "load1");
  EXPECT_EQ(plan.forklifts[0].waypoints[3].action, plan::Action::kUnload);
  EXPECT_DOUBLE_EQ(plan.forklifts[0].waypoints[5].arrive, 125.0);
}

// --- Legs in turn (SearchLimits::legs_in_turn). ---

// A - B - C - D on the x axis, A-B 3 m (3 s), the others 1 m; B is the first
// stop (1 s of service). Another forklift passes B during [4500, 4999] and
// a third stands on C until 5999: served at its earliest (arriving 3000,
// done 4000), the forklift must leave B by 4499 and cannot reach C, so it
// backs off to A and comes again; served after the pass (arriving 5000), it
// drives on to D at 8000. `a_to_b_only`: A-B one-way, no backing off.
map::WarehouseMap StopWithAPassMap(bool a_to_b_only) {
  return MapOrDie("stop-with-a-pass",
                  {{"A", 0, 0, map::NodeKind::kAisle},
                   {"B", 3, 0, map::NodeKind::kAisle},
                   {"C", 4, 0, map::NodeKind::kAisle},
                   {"D", 5, 0, map::NodeKind::kAisle}},
                  {{"A", "B", 3.0, !a_to_b_only, std::nullopt},
                   {"B", "C", 1.0, true, std::nullopt},
                   {"C", "D", 1.0, true, std::nullopt}});
}

ReservationTable StopWithAPassTable(const map::WarehouseMap& m) {
  ReservationTable table = TableFor(m);
  EXPECT_THAT(table.Reserve(table.NodeResource(NodeOf(m, "B")), 4500, 4999, kOther), IsOk());
  EXPECT_THAT(table.Reserve(table.NodeResource(NodeOf(m, "C")), 0, 5999, OwnerId(2)), IsOk());
  return table;
}

absl::StatusOr<PlanResult> PlanStopWithAPass(const map::WarehouseMap& m, bool legs_in_turn) {
  const SippPlanner planner(m, FreeTurnMotion());
  MissionRequest request = Request(m, "A", {"B", "D"});
  request.stops[0].service = 1000;
  SearchLimits limits;
  limits.legs_in_turn = legs_in_turn;
  return planner.Plan(request, StopWithAPassTable(m), PlannerMode::kTimeWindowsManeuvers, {}, limits);
}

// The mission of StopWithAPassMap searched whole and with its legs in turn,
// both planned.
void PlanBothWays(const map::WarehouseMap& m, PlanResult* joint, PlanResult* in_turn) {
  absl::StatusOr<PlanResult> whole = PlanStopWithAPass(m, false);
  absl::StatusOr<PlanResult> turn = PlanStopWithAPass(m, true);
  ASSERT_THAT(whole, IsOk());
  ASSERT_THAT(turn, IsOk());
  ASSERT_EQ(whole->outcome, PlanOutcome::kFeasible) << whole->reason;
  ASSERT_EQ(turn->outcome, PlanOutcome::kFeasible) << turn->reason;
  *joint = *std::move(whole);
  *in_turn = *std::move(turn);
}

TEST(SippPlannerTest, LegsInTurnServeEachStopAtItsEarliest) {
  const map::WarehouseMap m = StopWithAPassMap(false);
  PlanResult joint, in_turn;
  ASSERT_NO_FATAL_FAILURE(PlanBothWays(m, &joint, &in_turn));
  // The whole mission at its earliest: B served after the pass.
  EXPECT_THAT(TimelineOf(joint.route, m),
              ElementsAre("A[0,2000]", "B[5000,6000]", "C[7000,7000]", "D[8000,8000]"));
  // In turn: B served at its earliest, then the way on from there.
  EXPECT_THAT(TimelineOf(in_turn.route, m),
              ElementsAre("A[0,0]", "B[3000,4000]", "A[7000,7000]", "B[10000,10000]", "C[11000,11000]",
                          "D[12000,12000]"));
  EXPECT_THAT(in_turn.route.leg_ends, ElementsAre(1u, 5u));
  // Both keep clear of the others' holds.
  for (const PlanResult* r : {&joint, &in_turn}) {
    ReservationTable table = StopWithAPassTable(m);
    EXPECT_THAT(ReserveRoute(r->route, kMe, SippPlanner(m, FreeTurnMotion()), true, table), IsOk());
  }
}

TEST(SippPlannerTest, LegsInTurnGoBackToEarlierServicesWhenTheEarliestLeadsNowhere) {
  // A-B one-way: served at its earliest, the forklift is stuck on B when the
  // other comes; the search takes up the later service instead.
  const map::WarehouseMap m = StopWithAPassMap(true);
  PlanResult joint, in_turn;
  ASSERT_NO_FATAL_FAILURE(PlanBothWays(m, &joint, &in_turn));
  EXPECT_THAT(TimelineOf(in_turn.route, m),
              ElementsAre("A[0,2000]", "B[5000,6000]", "C[7000,7000]", "D[8000,8000]"));
  EXPECT_THAT(TimelineOf(in_turn.route, m), ::testing::ContainerEq(TimelineOf(joint.route, m)));
}

// The k-th of the busy 12 x 12 grid's three-stop missions, each 2 s after
// the one before.
MissionRequest BusyGridMission(const map::WarehouseMap& m, int k) {
  MissionRequest request;
  request.forklift = OwnerId(k);
  request.start = NodeOf(m, GridNodeId(k % 12, k / 12 * 11 % 12));
  request.start_time = k * 2000;
  request.stops = {StopAt(m, GridNodeId((k * 5 + 3) % 12, (k * 7 + 2) % 12)),
                   StopAt(m, GridNodeId((k * 3 + 7) % 12, (k * 11 + 5) % 12)),
                   StopAt(m, GridNodeId(k % 12, 11 - k / 12))};
  request.stops[0].service = 5000;
  request.stops[1].service = 5000;
  request.park_at_end = false;
  return request;
}

TEST(SippPlannerTest, LegsInTurnPlanABusyWarehouseWithFewerExpansions) {
  // The same multi-stop missions, planned one after the other against the
  // ones before, both ways: every route keeps clear of the others' holds,
  // and in turn the searches expand fewer states in all.
  const map::WarehouseMap m = GridMap(12, 12);
  const SippPlanner planner(m, SlowTurnMotion());
  int64_t expansions[2] = {0, 0};
  for (bool in_turn : {false, true}) {
    ReservationTable table = TableFor(m);
    for (int k = 0; k < 30; ++k) {
      const MissionRequest request = BusyGridMission(m, k);
      SearchLimits limits;
      limits.legs_in_turn = in_turn;
      absl::StatusOr<PlanResult> r = planner.Plan(request, table, PlannerMode::kTimeWindowsManeuvers, {}, limits);
      ASSERT_THAT(r, IsOk());
      if (r->outcome != PlanOutcome::kFeasible) continue;
      expansions[in_turn] += r->stats.expansions;
      ASSERT_THAT(ReserveRoute(r->route, request.forklift, planner, false, table), IsOk()) << "mission " << k;
    }
  }
  EXPECT_LT(expansions[1], expansions[0]) << "joint " << expansions[0] << ", in turn " << expansions[1];
}

// Weighted A* (SearchLimits::heuristic_weight): the same busy warehouse,
// planned exactly and with w = 8. Every weighted route keeps clear of the
// holds and ends at most w times later than the exact one from the same
// table, and the weighted searches expand fewer states in all.
TEST(SippPlannerTest, WeightedSearchEndsWithinItsBoundWithFewerExpansions) {
  const map::WarehouseMap m = GridMap(12, 12);
  const SippPlanner planner(m, SlowTurnMotion());
  ReservationTable table = TableFor(m);
  int64_t expansions[2] = {0, 0};
  int planned = 0;
  for (int k = 0; k < 30; ++k) {
    const MissionRequest request = BusyGridMission(m, k);
    SearchLimits exact, weighted;
    exact.legs_in_turn = weighted.legs_in_turn = true;
    weighted.heuristic_weight = 8.0;
    absl::StatusOr<PlanResult> e = planner.Plan(request, table, PlannerMode::kTimeWindowsManeuvers, {}, exact);
    absl::StatusOr<PlanResult> w = planner.Plan(request, table, PlannerMode::kTimeWindowsManeuvers, {}, weighted);
    ASSERT_THAT(e, IsOk());
    ASSERT_THAT(w, IsOk());
    ASSERT_EQ(w->outcome, e->outcome) << "mission " << k;  // complete both ways
    if (w->outcome != PlanOutcome::kFeasible) continue;
    ++planned;
    expansions[0] += e->stats.expansions;
    expansions[1] += w->stats.expansions;
    const Ticks took_exact = e->route.end_time() - request.start_time;
    const Ticks took_weighted = w->route.end_time() - request.start_time;
    EXPECT_GE(took_weighted, took_exact) << "mission " << k;  // the exact one is the earliest
    EXPECT_LE(took_weighted, 8 * took_exact) << "mission " << k;
    ASSERT_THAT(ReserveRoute(w->route, request.forklift, planner, false, table), IsOk()) << "mission " << k;
  }
  EXPECT_GT(planned, 20);
  EXPECT_LT(expansions[1], expansions[0]) << "exact " << expansions[0] << ", weighted " << expansions[1];
}

TEST(SippPlannerTest, RejectsHeuristicWeightOutOfRange) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, FreeTurnMotion());
  for (double w : {0.0, 0.99, -1.0, 1001.0, std::numeric_limits<double>::infinity(),
                   std::numeric_limits<double>::quiet_NaN()}) {
    SearchLimits limits;
    limits.heuristic_weight = w;
    EXPECT_THAT(planner.Plan(Request(m, "A", {"C"}, 0), TableFor(m), PlannerMode::kTimeWindowsManeuvers, {}, limits),
                StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("heuristic weight")))
        << w;
  }
  SearchLimits greedy;
  greedy.heuristic_weight = kMaxHeuristicWeight;
  absl::StatusOr<PlanResult> r =
      planner.Plan(Request(m, "A", {"C"}, 0), TableFor(m), PlannerMode::kTimeWindowsManeuvers, {}, greedy);
  ASSERT_THAT(r, IsOk());
  EXPECT_EQ(r->outcome, PlanOutcome::kFeasible);
}

// --- ReserveRoute. ---

// Warm makes the tables ahead: the planner hands out those very tables
// afterwards, and a stop request ends it before the first goal.
TEST(SippPlannerTest, WarmMakesTheTablesOfEveryGoalAhead) {
  const map::WarehouseMap m = GridMap(6, 4);
  const SippPlanner planner(m, SlowTurnMotion());
  EXPECT_EQ(planner.Warm({NodeOf(m, "x0y0"), NodeOf(m, "x5y3")}, [] { return true; }), 0);
  EXPECT_EQ(planner.Warm({NodeOf(m, "x0y0"), NodeOf(m, "x5y3")}, [] { return false; }), 2);
  const auto before = planner.TurnTimeToGoal(NodeOf(m, "x5y3"));
  EXPECT_EQ(planner.TurnTimeToGoal(NodeOf(m, "x5y3")), before);
  EXPECT_EQ(planner.TimeToGoal(NodeOf(m, "x0y0")), planner.TimeToGoal(NodeOf(m, "x0y0")));
  EXPECT_EQ((*planner.TimeToGoal(NodeOf(m, "x0y0")))[NodeOf(m, "x5y3")], 8 * 1000u) << "8 arcs of 1 s";
}

TEST(ReserveRouteTest, ReservesNodeAndArcHoldsAndParks) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  map::MotionModel motion = FreeTurnMotion();
  motion.safety_margin_seconds = 0.25;
  const SippPlanner planner(m, motion);
  Route route;
  route.steps = {{NodeOf(m, "A"), 0, 500, -1},
                 {NodeOf(m, "B"), 1500, 1500, -1},
                 {NodeOf(m, "C"), 2500, 2500, 0}};
  route.leg_ends = {2};
  ReservationTable table = TableFor(m);
  ASSERT_THAT(ReserveRoute(route, kMe, planner, true, table), IsOk());
  auto only = [&](ResourceId r) { return table.holds(r).size() == 1 ? table.holds(r)[0] : Hold{}; };
  const Hold a = only(table.NodeResource(NodeOf(m, "A")));
  EXPECT_EQ(std::make_pair(a.lo, a.hi), std::make_pair(Ticks{0}, Ticks{750}));
  const Hold ab = only(table.ArcResource(ArcOf(m, "A", "B")));
  EXPECT_EQ(std::make_pair(ab.lo, ab.hi), std::make_pair(Ticks{500}, Ticks{1749}));
  const Hold b = only(table.NodeResource(NodeOf(m, "B")));
  EXPECT_EQ(std::make_pair(b.lo, b.hi), std::make_pair(Ticks{1500}, Ticks{1750}));
  const Hold c = only(table.NodeResource(NodeOf(m, "C")));
  EXPECT_EQ(std::make_pair(c.lo, c.hi), std::make_pair(Ticks{2500}, kForever));
  EXPECT_EQ(c.owner, kMe);
}

TEST(ReserveRouteTest, ConflictLeavesTableUnchanged) {
  const map::WarehouseMap m = CorridorMap({"A", "B", "C"});
  const SippPlanner planner(m, FreeTurnMotion());
  Route route;
  route.steps = {{NodeOf(m, "A"), 0, 0, -1},
                 {NodeOf(m, "B"), 1000, 1000, -1},
                 {NodeOf(m, "C"), 2000, 2000, 0}};
  route.leg_ends = {2};
  ReservationTable table = TableFor(m);
  ASSERT_THAT(table.Reserve(table.NodeResource(NodeOf(m, "C")), 5000, 6000, kOther), IsOk());
  EXPECT_THAT(ReserveRoute(route, kMe, planner, true, table),
              StatusIs(absl::StatusCode::kAlreadyExists, HasSubstr("forklift #1")));
  EXPECT_EQ(table.total_holds(), 1u);
  // Without parking the route fits.
  EXPECT_THAT(ReserveRoute(route, kMe, planner, false, table), IsOk());
}

}  // namespace
}  // namespace forklane::routing
