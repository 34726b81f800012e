// Unit tests of FleetPlanner::Replan, the paper's Steps 5-6 (Vivaldini et al.
// 2010, sections II.E-F): the broken sub-route is replanned from where the
// forklift stands, later sub-routes keep their paths with shifted windows
// unless the shift conflicts, and a forklift that cannot go on is parked.
//
// The map is a 5x3 grid with the cells (1,1) and (3,1) blocked, a ladder of
// three rungs (columns 0, 2 and 4):
//
//   x0y2 - x1y2 - x2y2 - x3y2 - x4y2(unload)
//    |             |             |
//   x0y1          x2y1          x4y1
//    |             |             |
//   x0y0 - x1y0 - x2y0 - x3y0 - x4y0
//                (load)
//
// F1's mission from x0y0: load at x2y0, unload at x4y2, park at the depot
// x0y2. Turning is free and arcs take 1 s (discrete time); loading and
// unloading take 2 s each. Its first route is
//   x0y0 0, x1y0 1, x2y0 [2, 4], x3y0 5, x4y0 6, x4y1 7, x4y2 [8, 10],
//   x3y2 11, x2y2 12, x1y2 13, x0y2 14 (seconds).
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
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

using ::forklane::testing::ArcOf;
using ::forklane::testing::CheckFleet;
using ::forklane::testing::CorridorMap;
using ::forklane::testing::DescribeProblems;
using ::forklane::testing::FreeTurnMotion;
using ::forklane::testing::GridMap;
using ::forklane::testing::IsOk;
using ::forklane::testing::NodeOf;
using ::forklane::testing::NodesOf;
using ::forklane::testing::StatusIs;
using ::forklane::testing::TimelineOf;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Optional;

map::MotionModel LadderMotion() {
  map::MotionModel motion = FreeTurnMotion();
  motion.load_seconds = 2.0;
  motion.unload_seconds = 2.0;
  return motion;
}

Stop ServiceStop(const map::WarehouseMap& m, absl::string_view node, plan::Action action,
                 absl::string_view station) {
  Stop stop;
  stop.node = NodeOf(m, node);
  stop.action = action;
  stop.station = std::string(station);
  stop.service = action == plan::Action::kNone ? 0 : 2000;
  return stop;
}

// True when the route drives the arc a -- b (either way).
bool Drives(const Route& route, const map::WarehouseMap& m, absl::string_view a,
            absl::string_view b) {
  const std::vector<std::string> nodes = NodesOf(route, m);
  for (size_t k = 0; k + 1 < nodes.size(); ++k) {
    if ((nodes[k] == a && nodes[k + 1] == b) || (nodes[k] == b && nodes[k + 1] == a)) return true;
  }
  return false;
}

// The stop indices served along the route, in order.
std::vector<int> ServedStops(const Route& route) {
  std::vector<int> served;
  for (const RouteStep& step : route.steps) {
    if (step.stop >= 0) served.push_back(step.stop);
  }
  return served;
}

class LadderReplanTest : public ::testing::Test {
 protected:
  LadderReplanTest()
      : m_(GridMap(5, 3, {{1, 1}, {3, 1}},
                   {{"load1", "x2y0", map::StationKind::kLoading, std::nullopt},
                    {"unload1", "x4y2", map::StationKind::kUnloading, std::nullopt},
                    {"depot1", "x0y2", map::StationKind::kDepot, std::nullopt}})),
        motion_(LadderMotion()),
        fleet_(m_, motion_) {}

  std::vector<Stop> Mission() const {
    return {ServiceStop(m_, "x2y0", plan::Action::kLoad, "load1"),
            ServiceStop(m_, "x4y2", plan::Action::kUnload, "unload1"),
            ServiceStop(m_, "x0y2", plan::Action::kNone, "")};
  }

  // Registers F1 at x0y0 and plans its mission from time 0.
  void PlanF1() {
    absl::StatusOr<OwnerId> f = fleet_.AddForklift("F1", NodeOf(m_, "x0y0"), 0, std::nullopt);
    ASSERT_THAT(f, IsOk());
    f1_ = *f;
    absl::StatusOr<PlanResult> result =
        fleet_.PlanMission(f1_, Mission(), 0, PlannerMode::kTimeWindowsManeuvers);
    ASSERT_THAT(result, IsOk());
    ASSERT_EQ(result->outcome, PlanOutcome::kFeasible) << result->reason;
    ASSERT_THAT(
        TimelineOf(fleet_.route(f1_), m_),
        ElementsAre("x0y0[0,0]", "x1y0[1000,1000]", "x2y0[2000,4000]", "x3y0[5000,5000]",
                    "x4y0[6000,6000]", "x4y1[7000,7000]", "x4y2[8000,10000]", "x3y2[11000,11000]",
                    "x2y2[12000,12000]", "x1y2[13000,13000]", "x0y2[14000,14000]"));
  }

  void ExpectCleanPlan() {
    const check::CheckReport report = CheckFleet(fleet_, motion_);
    EXPECT_TRUE(report.ok()) << DescribeProblems(report);
  }

  const map::WarehouseMap m_;
  const map::MotionModel motion_;
  FleetPlanner fleet_;
  OwnerId f1_ = kNoOwner;
};

// --- Errors. ---

TEST_F(LadderReplanTest, ReplanRejectsUnknownForklift) {
  EXPECT_THAT(fleet_.Replan(OwnerId(4), NodeOf(m_, "x0y0"), 0, std::nullopt, 0, std::nullopt),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("#4")));
}

TEST_F(LadderReplanTest, ReplanRejectsNodeOutsideMap) {
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  EXPECT_THAT(fleet_.Replan(f1_, map::NodeIndex(99), 1000, std::nullopt, 0, std::nullopt),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("node index 99")));
}

TEST_F(LadderReplanTest, ReplanRejectsStopBeyondMission) {
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  EXPECT_THAT(fleet_.Replan(f1_, NodeOf(m_, "x1y0"), 1000, 0.0, 3, std::nullopt),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no stop #3")));
}

TEST_F(LadderReplanTest, ReplanRejectsArcOutsideMap) {
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  EXPECT_THAT(fleet_.Replan(f1_, NodeOf(m_, "x1y0"), 1000, 0.0, 0, map::ArcIndex(m_.num_arcs())),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr(absl::StrCat("arc index ", m_.num_arcs()))));
  // Nothing changed.
  EXPECT_EQ(fleet_.route(f1_).end_time(), 14000);
}

TEST_F(LadderReplanTest, ReplanRejectsForkliftWithoutMission) {
  absl::StatusOr<OwnerId> f = fleet_.AddForklift("F9", NodeOf(m_, "x0y0"), 0, std::nullopt);
  ASSERT_THAT(f, IsOk());
  EXPECT_THAT(fleet_.Replan(*f, NodeOf(m_, "x0y0"), 0, std::nullopt, 0, std::nullopt),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'F9'")));
}

// --- Replanning. ---

TEST_F(LadderReplanTest, ReplanWithoutFaultKeepsTheTiming) {
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  absl::StatusOr<ReplanReport> report =
      fleet_.Replan(f1_, NodeOf(m_, "x1y0"), 1000, 0.0, 0, std::nullopt);
  ASSERT_THAT(report, IsOk());
  EXPECT_EQ(report->outcome, PlanOutcome::kFeasible) << report->reason;
  EXPECT_EQ(report->delay, 0);
  EXPECT_EQ(report->legs_replanned, 1);
  EXPECT_EQ(report->legs_shifted, 2);
  EXPECT_THAT(
      TimelineOf(fleet_.route(f1_), m_),
      ElementsAre("x1y0[1000,1000]", "x2y0[2000,4000]", "x3y0[5000,5000]", "x4y0[6000,6000]",
                  "x4y1[7000,7000]", "x4y2[8000,10000]", "x3y2[11000,11000]", "x2y2[12000,12000]",
                  "x1y2[13000,13000]", "x0y2[14000,14000]"));
  ExpectCleanPlan();
}

// F2 waits on the middle rung and then drives x2y0 (5 s), x3y0, x4y0, where
// it parks at 7 s: behind F1, through F1's load station after F1 has left it.
// A replan of F1 without any fault must keep its route: the load station is
// free while F1 serves it, and F1 is gone before F2 comes through.
TEST_F(LadderReplanTest, ReplanWithoutFaultIgnoresLaterTrafficThroughTheStop) {
  absl::StatusOr<OwnerId> f2 = fleet_.AddForklift("F2", NodeOf(m_, "x2y1"), 0, std::nullopt);
  ASSERT_THAT(f2, IsOk());
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  Stop park;
  park.node = NodeOf(m_, "x4y0");
  absl::StatusOr<PlanResult> f2_plan =
      fleet_.PlanMission(*f2, {park}, 0, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(f2_plan, IsOk());
  ASSERT_EQ(f2_plan->outcome, PlanOutcome::kFeasible) << f2_plan->reason;
  ASSERT_THAT(TimelineOf(fleet_.route(*f2), m_),
              ElementsAre("x2y1[0,4000]", "x2y0[5000,5000]", "x3y0[6000,6000]", "x4y0[7000,7000]"));
  absl::StatusOr<ReplanReport> report =
      fleet_.Replan(f1_, NodeOf(m_, "x1y0"), 1000, 0.0, 0, std::nullopt);
  ASSERT_THAT(report, IsOk());
  EXPECT_EQ(report->outcome, PlanOutcome::kFeasible) << report->reason;
  EXPECT_EQ(report->delay, 0);
  EXPECT_EQ(report->legs_shifted, 2);
  EXPECT_THAT(
      TimelineOf(fleet_.route(f1_), m_),
      ElementsAre("x1y0[1000,1000]", "x2y0[2000,4000]", "x3y0[5000,5000]", "x4y0[6000,6000]",
                  "x4y1[7000,7000]", "x4y2[8000,10000]", "x3y2[11000,11000]", "x2y2[12000,12000]",
                  "x1y2[13000,13000]", "x0y2[14000,14000]"));
  ExpectCleanPlan();
}

// The arc x1y0 -- x2y0 fails when F1 is at x1y0 (1 s): the way to the load
// station is now round the left and top of the ladder and down the middle
// rung (7 s instead of 1 s); the unloading and depot legs keep their paths,
// 6 s later.
TEST_F(LadderReplanTest, ReplanAvoidsFaultyArcAndShiftsLaterLegs) {
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  const Ticks old_end = fleet_.route(f1_).end_time();
  const map::ArcIndex faulty = ArcOf(m_, "x1y0", "x2y0");
  absl::StatusOr<ReplanReport> report =
      fleet_.Replan(f1_, NodeOf(m_, "x1y0"), 1000, 0.0, 0, faulty);
  ASSERT_THAT(report, IsOk());
  ASSERT_EQ(report->outcome, PlanOutcome::kFeasible) << report->reason;
  const Route& route = fleet_.route(f1_);
  EXPECT_FALSE(Drives(route, m_, "x1y0", "x2y0"));
  EXPECT_TRUE(fleet_.blockages().arcs.contains(faulty));
  EXPECT_THAT(
      TimelineOf(route, m_),
      ElementsAre("x1y0[1000,1000]", "x0y0[2000,2000]", "x0y1[3000,3000]", "x0y2[4000,4000]",
                  "x1y2[5000,5000]", "x2y2[6000,6000]", "x2y1[7000,7000]", "x2y0[8000,10000]",
                  "x3y0[11000,11000]", "x4y0[12000,12000]", "x4y1[13000,13000]",
                  "x4y2[14000,16000]", "x3y2[17000,17000]", "x2y2[18000,18000]",
                  "x1y2[19000,19000]", "x0y2[20000,20000]"));
  EXPECT_THAT(ServedStops(route), ElementsAre(0, 1, 2));
  EXPECT_EQ(report->legs_replanned, 1);
  EXPECT_EQ(report->legs_shifted, 2);
  EXPECT_GE(report->legs_shifted, 1);
  EXPECT_EQ(report->delay, route.end_time() - old_end);
  EXPECT_EQ(report->delay, 6000);
  // It went round: 7 s of driving instead of 1 s, and no waiting.
  EXPECT_EQ(report->detour, 6000);
  EXPECT_EQ(report->waited, 0);
  ExpectCleanPlan();
}

// F1 is late at x1y0 (3 s) and F2 stands on its load station x2y0 over
// [4.5, 8] s: every way into x2y0 ends there, so F1 waits at x1y0 until F2
// is gone (to 8 s on the 1 s grid) rather than detour; the report says so.
TEST_F(LadderReplanTest, ReplanSaysItWaitsWhenWaitingIsCheaper) {
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  ASSERT_THAT(fleet_.AddForklift("F2", NodeOf(m_, "x2y0"), 4500, std::nullopt, 8000), IsOk());
  absl::StatusOr<ReplanReport> report =
      fleet_.Replan(f1_, NodeOf(m_, "x1y0"), 3000, 0.0, 0, std::nullopt);
  ASSERT_THAT(report, IsOk());
  ASSERT_EQ(report->outcome, PlanOutcome::kFeasible) << report->reason;
  EXPECT_THAT(NodesOf(fleet_.route(f1_), m_).front(), "x1y0");
  EXPECT_EQ(fleet_.route(f1_).steps[1].arrive, 9000);
  EXPECT_EQ(report->waited, 5000);
  EXPECT_EQ(report->detour, 0);
  // (No fleet check here: the exported plan shows F2 standing for good, not
  // only over its hold.)
}

TEST_F(LadderReplanTest, ReplanOnSecondLegShiftsTheLastLeg) {
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  const Ticks old_end = fleet_.route(f1_).end_time();
  // At x3y0 (5 s) on the way to unload, x3y0 -- x4y0 fails: back and up the
  // middle rung, 5 s instead of 3 s.
  absl::StatusOr<ReplanReport> report =
      fleet_.Replan(f1_, NodeOf(m_, "x3y0"), 5000, 0.0, 1, ArcOf(m_, "x3y0", "x4y0"));
  ASSERT_THAT(report, IsOk());
  ASSERT_EQ(report->outcome, PlanOutcome::kFeasible) << report->reason;
  const Route& route = fleet_.route(f1_);
  EXPECT_FALSE(Drives(route, m_, "x3y0", "x4y0"));
  EXPECT_THAT(
      TimelineOf(route, m_),
      ElementsAre("x3y0[5000,5000]", "x2y0[6000,6000]", "x2y1[7000,7000]", "x2y2[8000,8000]",
                  "x3y2[9000,9000]", "x4y2[10000,12000]", "x3y2[13000,13000]", "x2y2[14000,14000]",
                  "x1y2[15000,15000]", "x0y2[16000,16000]"));
  EXPECT_THAT(ServedStops(route), ElementsAre(1, 2));
  EXPECT_EQ(report->legs_replanned, 1);
  EXPECT_EQ(report->legs_shifted, 1);
  EXPECT_EQ(report->delay, route.end_time() - old_end);
  EXPECT_EQ(report->delay, 2000);
  ExpectCleanPlan();
}

// F2 starts on the middle rung x2y1 and parks at x4y1 at 8 s, right after F1
// has passed it. After the fault of the first test, F1's shifted unloading leg
// would reach x4y1 at 13 s, where F2 now stands: that leg is planned anew
// (up the middle rung and along the top), the depot leg is shifted again.
TEST_F(LadderReplanTest, ReplanPlansShiftedLegAnewWhenItConflicts) {
  absl::StatusOr<OwnerId> f2 = fleet_.AddForklift("F2", NodeOf(m_, "x2y1"), 0, std::nullopt);
  ASSERT_THAT(f2, IsOk());
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  Stop park;
  park.node = NodeOf(m_, "x4y1");
  absl::StatusOr<PlanResult> f2_plan =
      fleet_.PlanMission(*f2, {park}, 0, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(f2_plan, IsOk());
  ASSERT_EQ(f2_plan->outcome, PlanOutcome::kFeasible) << f2_plan->reason;
  ASSERT_THAT(TimelineOf(fleet_.route(*f2), m_),
              ElementsAre("x2y1[0,4000]", "x2y0[5000,5000]", "x3y0[6000,6000]", "x4y0[7000,7000]",
                          "x4y1[8000,8000]"));

  const Ticks old_end = fleet_.route(f1_).end_time();
  absl::StatusOr<ReplanReport> report =
      fleet_.Replan(f1_, NodeOf(m_, "x1y0"), 1000, 0.0, 0, ArcOf(m_, "x1y0", "x2y0"));
  ASSERT_THAT(report, IsOk());
  ASSERT_EQ(report->outcome, PlanOutcome::kFeasible) << report->reason;
  const Route& route = fleet_.route(f1_);
  EXPECT_FALSE(Drives(route, m_, "x1y0", "x2y0"));
  EXPECT_THAT(
      TimelineOf(route, m_),
      ElementsAre("x1y0[1000,1000]", "x0y0[2000,2000]", "x0y1[3000,3000]", "x0y2[4000,4000]",
                  "x1y2[5000,5000]", "x2y2[6000,6000]", "x2y1[7000,7000]", "x2y0[8000,10000]",
                  "x2y1[11000,11000]", "x2y2[12000,12000]", "x3y2[13000,13000]",
                  "x4y2[14000,16000]", "x3y2[17000,17000]", "x2y2[18000,18000]",
                  "x1y2[19000,19000]", "x0y2[20000,20000]"));
  EXPECT_THAT(ServedStops(route), ElementsAre(0, 1, 2));
  EXPECT_GE(report->legs_replanned, 2);
  EXPECT_EQ(report->legs_replanned, 2);
  EXPECT_EQ(report->legs_shifted, 1);
  EXPECT_EQ(report->delay, route.end_time() - old_end);
  ExpectCleanPlan();
}

// Two faults on the same sub-route, one after the other. The second replan
// starts from a route that is itself the product of a replan (it begins at
// stop #1): the broken unloading leg is planned anew and the depot leg, which
// conflicts with nothing, is shifted.
TEST_F(LadderReplanTest, ReplanTwiceOnTheSameLeg) {
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  absl::StatusOr<ReplanReport> first =
      fleet_.Replan(f1_, NodeOf(m_, "x3y0"), 5000, 0.0, 1, ArcOf(m_, "x3y0", "x4y0"));
  ASSERT_THAT(first, IsOk());
  ASSERT_EQ(first->outcome, PlanOutcome::kFeasible) << first->reason;
  const Ticks old_end = fleet_.route(f1_).end_time();
  ASSERT_EQ(old_end, 16000);
  // At x2y1 (7 s, heading north) the rung x2y1 -- x2y2 fails too: back along
  // the bottom, up the left side and along the top.
  absl::StatusOr<ReplanReport> second =
      fleet_.Replan(f1_, NodeOf(m_, "x2y1"), 7000, 90.0, 1, ArcOf(m_, "x2y1", "x2y2"));
  ASSERT_THAT(second, IsOk());
  ASSERT_EQ(second->outcome, PlanOutcome::kFeasible) << second->reason;
  const Route& route = fleet_.route(f1_);
  EXPECT_THAT(TimelineOf(route, m_),
              ElementsAre("x2y1[7000,7000]", "x2y0[8000,8000]", "x1y0[9000,9000]",
                          "x0y0[10000,10000]", "x0y1[11000,11000]", "x0y2[12000,12000]",
                          "x1y2[13000,13000]", "x2y2[14000,14000]", "x3y2[15000,15000]",
                          "x4y2[16000,18000]", "x3y2[19000,19000]", "x2y2[20000,20000]",
                          "x1y2[21000,21000]", "x0y2[22000,22000]"));
  EXPECT_THAT(ServedStops(route), ElementsAre(1, 2));
  EXPECT_EQ(second->legs_replanned, 1);
  EXPECT_EQ(second->legs_shifted, 1);
  EXPECT_EQ(second->delay, route.end_time() - old_end);
  ExpectCleanPlan();
}

// --- Giving up. ---

TEST(ReplanTest, UnreachableStopParksForkliftWhereItStands) {
  const map::WarehouseMap m = CorridorMap(
      {"A", "B", "C", "D"}, {{"load1", "D", map::StationKind::kLoading, std::nullopt},
                             {"unload1", "B", map::StationKind::kUnloading, std::nullopt}});
  const map::MotionModel motion = LadderMotion();
  FleetPlanner fleet(m, motion);
  absl::StatusOr<OwnerId> f = fleet.AddForklift("F1", NodeOf(m, "A"), 0, std::nullopt);
  ASSERT_THAT(f, IsOk());
  const std::vector<Stop> mission = {ServiceStop(m, "D", plan::Action::kLoad, "load1"),
                                     ServiceStop(m, "B", plan::Action::kUnload, "unload1"),
                                     ServiceStop(m, "A", plan::Action::kNone, "")};
  absl::StatusOr<PlanResult> planned =
      fleet.PlanMission(*f, mission, 0, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(planned, IsOk());
  ASSERT_EQ(planned->outcome, PlanOutcome::kFeasible) << planned->reason;

  // At B (1 s), on the way to D, the arc B -- C fails: D is cut off.
  absl::StatusOr<ReplanReport> report =
      fleet.Replan(*f, NodeOf(m, "B"), 1000, 0.0, 0, ArcOf(m, "B", "C"));
  ASSERT_THAT(report, IsOk());
  EXPECT_EQ(report->outcome, PlanOutcome::kUnreachable);
  EXPECT_THAT(report->reason, HasSubstr("'D'"));
  EXPECT_TRUE(fleet.route(*f).empty());
  // It holds B for good from now on, and nothing else.
  const ReservationTable& table = fleet.table();
  const absl::Span<const Hold> b = table.holds(table.NodeResource(NodeOf(m, "B")));
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].lo, 1000);
  EXPECT_EQ(b[0].hi, kForever);
  EXPECT_EQ(table.total_holds(), 1u);
  const plan::Plan plan = fleet.ExportPlan();
  ASSERT_EQ(plan.forklifts.size(), 1u);
  EXPECT_THAT(plan.forklifts[0].failure, Optional(HasSubstr("'D'")));
  ASSERT_EQ(plan.forklifts[0].waypoints.size(), 1u);
  EXPECT_EQ(plan.forklifts[0].waypoints[0].node, "B");
  EXPECT_DOUBLE_EQ(plan.forklifts[0].waypoints[0].arrive, 1.0);
}

// --- Where the forklift is: stalled, on an arc, slowed down. ---

TEST_F(LadderReplanTest, ReplanRejectsArcThatDoesNotLeadToTheNode) {
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  ReplanStart start;
  start.arriving_on = ArcOf(m_, "x3y0", "x4y0");
  start.remaining_m = 0.5;
  EXPECT_THAT(fleet_.Replan(f1_, NodeOf(m_, "x2y0"), 1500, 0.0, 0, std::nullopt, start),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'x3y0' -> 'x4y0'")));
  EXPECT_EQ(fleet_.route(f1_).end_time(), 14000);  // nothing changed
}

TEST_F(LadderReplanTest, ReplanRejectsNegativeRemainingDistance) {
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  ReplanStart start;
  start.arriving_on = ArcOf(m_, "x1y0", "x2y0");
  start.remaining_m = -1.0;
  EXPECT_THAT(fleet_.Replan(f1_, NodeOf(m_, "x2y0"), 1500, 0.0, 0, std::nullopt, start),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("-1 m")));
}

// F1 stalls at x1y0 (1 s) until 4 s: the new route waits there until then,
// and the later sub-routes are shifted by the 3 s.
TEST_F(LadderReplanTest, StalledForkliftLeavesWhenReady) {
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  ReplanStart start;
  start.ready = 4000;
  absl::StatusOr<ReplanReport> report =
      fleet_.Replan(f1_, NodeOf(m_, "x1y0"), 1000, 0.0, 0, std::nullopt, start);
  ASSERT_THAT(report, IsOk());
  ASSERT_EQ(report->outcome, PlanOutcome::kFeasible) << report->reason;
  EXPECT_THAT(
      TimelineOf(fleet_.route(f1_), m_),
      ElementsAre("x1y0[1000,4000]", "x2y0[5000,7000]", "x3y0[8000,8000]", "x4y0[9000,9000]",
                  "x4y1[10000,10000]", "x4y2[11000,13000]", "x3y2[14000,14000]", "x2y2[15000,15000]",
                  "x1y2[16000,16000]", "x0y2[17000,17000]"));
  EXPECT_EQ(report->delay, 3000);
  EXPECT_EQ(report->legs_shifted, 2);
  // It holds x1y0 from the replan on, through the stall.
  const absl::Span<const Hold> held = fleet_.table().holds(fleet_.table().NodeResource(NodeOf(m_, "x1y0")));
  ASSERT_EQ(held.size(), 1u);
  EXPECT_EQ(held[0].lo, 1000);
  EXPECT_EQ(held[0].hi, 4000);
  ExpectCleanPlan();
}

// F1 stalls half-way along x1y0 -> x2y0 at 1.5 s, until 3 s: it reaches
// x2y0 at 3.5 s (the last half metre at 1 m/s). Its new route starts there
// then, and routing holds the arc it stands on until it arrives.
TEST_F(LadderReplanTest, ForkliftOnAnArcHoldsTheArcUntilItArrives) {
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  const map::ArcIndex arc = ArcOf(m_, "x1y0", "x2y0");
  ReplanStart start;
  start.arriving_on = arc;
  start.remaining_m = 0.5;
  start.ready = 3000;
  absl::StatusOr<ReplanReport> report =
      fleet_.Replan(f1_, NodeOf(m_, "x2y0"), 1500, 0.0, 0, std::nullopt, start);
  ASSERT_THAT(report, IsOk());
  ASSERT_EQ(report->outcome, PlanOutcome::kFeasible) << report->reason;
  const Route& route = fleet_.route(f1_);
  ASSERT_FALSE(route.empty());
  EXPECT_EQ(NodesOf(route, m_).front(), "x2y0");
  EXPECT_EQ(route.steps.front().arrive, 3500);
  EXPECT_EQ(route.steps.front().depart, 5500);  // loading takes 2 s
  EXPECT_TRUE(report->crossing_forklifts.empty());
  const absl::Span<const Hold> held = fleet_.table().holds(fleet_.table().ArcResource(arc));
  ASSERT_EQ(held.size(), 1u);
  EXPECT_EQ(held[0].owner, f1_);
  EXPECT_EQ(held[0].lo, 1500);
  EXPECT_EQ(held[0].hi, 3499);
  ExpectCleanPlan();
}

// F2 was planned behind F1 through x1y0 -> x2y0 after F1 had left it. F1
// now stands on that arc much longer (stalled until 6 s): routing keeps the
// arc for F1 until F2's hold begins and names F2, which must be rerouted.
TEST_F(LadderReplanTest, ForkliftOnAnArcNamesThoseWhoseHoldsItOverlaps) {
  absl::StatusOr<OwnerId> f2 = fleet_.AddForklift("F2", NodeOf(m_, "x0y1"), 0, std::nullopt);
  ASSERT_THAT(f2, IsOk());
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  Stop park;
  park.node = NodeOf(m_, "x3y0");
  absl::StatusOr<PlanResult> f2_plan = fleet_.PlanMission(*f2, {park}, 0, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(f2_plan, IsOk());
  ASSERT_EQ(f2_plan->outcome, PlanOutcome::kFeasible) << f2_plan->reason;
  ASSERT_TRUE(Drives(fleet_.route(*f2), m_, "x1y0", "x2y0"));
  const map::ArcIndex arc = ArcOf(m_, "x1y0", "x2y0");
  const Ticks f2_on_arc = fleet_.table().holds(fleet_.table().ArcResource(arc)).back().lo;
  ASSERT_GT(f2_on_arc, 1500);
  ASSERT_LT(f2_on_arc, 6500);

  ReplanStart start;
  start.arriving_on = arc;
  start.remaining_m = 0.5;
  start.ready = 6000;
  absl::StatusOr<ReplanReport> report =
      fleet_.Replan(f1_, NodeOf(m_, "x2y0"), 1500, 0.0, 0, std::nullopt, start);
  ASSERT_THAT(report, IsOk());
  EXPECT_THAT(report->crossing_forklifts, ElementsAre("F2"));
  const absl::Span<const Hold> held = fleet_.table().holds(fleet_.table().ArcResource(arc));
  ASSERT_GE(held.size(), 2u);
  EXPECT_EQ(held[0].owner, f1_);
  EXPECT_EQ(held[0].lo, 1500);
  EXPECT_EQ(held[0].hi, f2_on_arc - 1);
}

// F1 stalls at x1y0 for long, where F2 is planned to pass at 2 s: there is
// no way for F1 before F2 comes, so F1 stands there, held only until F2's
// hold, and F2 is named. Replanned, F2 must go round F1: F1's hold grows
// back to "for good" as soon as F2's old holds are released.
TEST_F(LadderReplanTest, StuckForkliftsHoldGrowsBackWhenTheOneCrossingItIsReplanned) {
  absl::StatusOr<OwnerId> f2 = fleet_.AddForklift("F2", NodeOf(m_, "x0y1"), 0, std::nullopt);
  ASSERT_THAT(f2, IsOk());
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  Stop park;
  park.node = NodeOf(m_, "x3y0");
  absl::StatusOr<PlanResult> f2_plan = fleet_.PlanMission(*f2, {park}, 0, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(f2_plan, IsOk());
  ASSERT_EQ(f2_plan->outcome, PlanOutcome::kFeasible) << f2_plan->reason;
  ASSERT_THAT(NodesOf(fleet_.route(*f2), m_), ::testing::Contains("x1y0"));

  ReplanStart stalled;
  stalled.ready = 100000;
  absl::StatusOr<ReplanReport> stuck =
      fleet_.Replan(f1_, NodeOf(m_, "x1y0"), 1000, 0.0, 0, std::nullopt, stalled);
  ASSERT_THAT(stuck, IsOk());
  EXPECT_EQ(stuck->outcome, PlanOutcome::kNoRouteInWindow);
  EXPECT_THAT(stuck->crossing_forklifts, ElementsAre("F2"));
  const ResourceId x1y0 = fleet_.table().NodeResource(NodeOf(m_, "x1y0"));
  ASSERT_LT(fleet_.table().holds(x1y0).front().hi, kForever);  // cut short before F2

  absl::StatusOr<ReplanReport> around = fleet_.Replan(*f2, NodeOf(m_, "x0y1"), 500, std::nullopt, 0, std::nullopt);
  ASSERT_THAT(around, IsOk());
  ASSERT_EQ(around->outcome, PlanOutcome::kFeasible) << around->reason;
  EXPECT_THAT(NodesOf(fleet_.route(*f2), m_), ::testing::Not(::testing::Contains("x1y0")));
  const absl::Span<const Hold> held = fleet_.table().holds(x1y0);
  ASSERT_FALSE(held.empty());
  EXPECT_EQ(held.back().owner, f1_);
  EXPECT_EQ(held.back().hi, kForever);
  for (const Hold& h : held) EXPECT_EQ(h.owner, f1_);
}

TEST_F(LadderReplanTest, SetSpeedFactorRejectsValuesOutOfRange) {
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  EXPECT_THAT(fleet_.SetSpeedFactor(f1_, 0.0),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'F1'")));
  EXPECT_THAT(fleet_.SetSpeedFactor(f1_, 1.5),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("1.5")));
  EXPECT_THAT(fleet_.SetSpeedFactor(OwnerId(7), 0.5), StatusIs(absl::StatusCode::kNotFound, HasSubstr("#7")));
  EXPECT_DOUBLE_EQ(fleet_.speed_factor(f1_), 1.0);
}

// F1 slowed to half speed at x1y0: every arc now takes 2 s. The later
// sub-routes were planned at full speed, so they are planned anew rather
// than shifted; loading and unloading take as long as before.
TEST_F(LadderReplanTest, SlowedForkliftIsReplannedAtItsSpeed) {
  ASSERT_NO_FATAL_FAILURE(PlanF1());
  ASSERT_THAT(fleet_.SetSpeedFactor(f1_, 0.5), IsOk());
  absl::StatusOr<ReplanReport> report =
      fleet_.Replan(f1_, NodeOf(m_, "x1y0"), 1000, 0.0, 0, std::nullopt);
  ASSERT_THAT(report, IsOk());
  ASSERT_EQ(report->outcome, PlanOutcome::kFeasible) << report->reason;
  EXPECT_THAT(
      TimelineOf(fleet_.route(f1_), m_),
      ElementsAre("x1y0[1000,1000]", "x2y0[3000,5000]", "x3y0[7000,7000]", "x4y0[9000,9000]",
                  "x4y1[11000,11000]", "x4y2[13000,15000]", "x3y2[17000,17000]", "x2y2[19000,19000]",
                  "x1y2[21000,21000]", "x0y2[23000,23000]"));
  EXPECT_EQ(report->legs_shifted, 0);
  EXPECT_EQ(report->legs_replanned, 3);
  ExpectCleanPlan();
}

// A mission planned after the slow-down is planned at the forklift's speed.
TEST_F(LadderReplanTest, SlowedForkliftsNextMissionIsPlannedAtItsSpeed) {
  absl::StatusOr<OwnerId> f = fleet_.AddForklift("F1", NodeOf(m_, "x0y0"), 0, std::nullopt);
  ASSERT_THAT(f, IsOk());
  ASSERT_THAT(fleet_.SetSpeedFactor(*f, 0.25), IsOk());
  Stop park;
  park.node = NodeOf(m_, "x2y0");
  absl::StatusOr<PlanResult> planned = fleet_.PlanMission(*f, {park}, 0, PlannerMode::kTimeWindowsManeuvers);
  ASSERT_THAT(planned, IsOk());
  ASSERT_EQ(planned->outcome, PlanOutcome::kFeasible) << planned->reason;
  EXPECT_THAT(TimelineOf(fleet_.route(*f), m_),
              ElementsAre("x0y0[0,0]", "x1y0[4000,4000]", "x2y0[8000,8000]"));
}

}  // namespace
}  // namespace forklane::routing
