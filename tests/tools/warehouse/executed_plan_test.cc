// Executed trajectories -> plan, maneuver counting, and the conflict check of
// a run, on a small T-shaped map:
//
//        d (1,1)
//        |
//   a ---b--- c      a (0,0), b (1,0), c (2,0); two-way 1 m arcs
#include "tools/warehouse/executed_plan.h"

#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/map_fixtures.h"

namespace forklane::warehouse {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;

map::WarehouseMap TMap() {
  return testing::MapOrDie("t",
                           {{"a", 0, 0, map::NodeKind::kAisle},
                            {"b", 1, 0, map::NodeKind::kIntersection},
                            {"c", 2, 0, map::NodeKind::kAisle},
                            {"d", 1, 1, map::NodeKind::kAisle}},
                           {{"a", "b", 1.0, true, std::nullopt},
                            {"b", "c", 1.0, true, std::nullopt},
                            {"b", "d", 1.0, true, std::nullopt}});
}

struct V {
  std::string node;
  double arrive;
  std::optional<double> depart;
};

fleet::v1::Trajectory Trajectory(const std::string& id, const std::vector<V>& visits,
                                 bool out_of_service = false) {
  fleet::v1::Trajectory trajectory;
  trajectory.set_forklift_id(id);
  trajectory.set_out_of_service(out_of_service);
  for (const V& v : visits) {
    fleet::v1::Visit* visit = trajectory.add_visits();
    visit->set_node(v.node);
    visit->set_arrive_s(v.arrive);
    visit->set_has_depart(v.depart.has_value());
    visit->set_depart_s(v.depart.value_or(0.0));
  }
  return trajectory;
}

fleet::v1::GetTrajectoriesResponse Response(const std::vector<fleet::v1::Trajectory>& trajectories) {
  fleet::v1::GetTrajectoriesResponse response;
  for (const auto& t : trajectories) *response.add_trajectories() = t;
  return response;
}

// "node[arrive,depart]" per waypoint.
std::vector<std::string> Timeline(const plan::ForkliftPlan& forklift) {
  std::vector<std::string> out;
  for (const plan::Waypoint& w : forklift.waypoints) {
    out.push_back(absl::StrFormat("%s[%.3f,%.3f]", w.node, w.arrive, w.depart));
  }
  return out;
}

// Turning is free and there is no margin: only overlaps matter here.
map::MotionModel FreeTurns() { return testing::FreeTurnMotion(); }

TEST(ExecutedPlanTest, VisitsBecomeWaypointsWithTheirNodesPositions) {
  const map::WarehouseMap map = TMap();
  const ExecutedPlan executed =
      PlanFromTrajectories(Response({Trajectory("F1", {{"a", 0, 1}, {"b", 2, 3}, {"d", 4, std::nullopt}})}), map, {});
  ASSERT_EQ(executed.plan.forklifts.size(), 1u);
  const plan::ForkliftPlan& f1 = executed.plan.forklifts[0];
  EXPECT_EQ(f1.id, "F1");
  EXPECT_THAT(Timeline(f1), ElementsAre("a[0.000,1.000]", "b[2.000,3.000]", "d[4.000,4.000]"));
  EXPECT_EQ(f1.waypoints[2].x, 1.0);
  EXPECT_EQ(f1.waypoints[2].y, 1.0);
  EXPECT_FALSE(f1.removed_at.has_value());
}

TEST(ExecutedPlanTest, ParkedForkliftStillBlocksItsLastNode) {
  const map::WarehouseMap map = TMap();
  // F1 parks on b at 2 s; F2 drives through b at 10 s.
  const ExecutedPlan executed = PlanFromTrajectories(
      Response({Trajectory("F1", {{"a", 0, 1}, {"b", 2, std::nullopt}}),
                Trajectory("F2", {{"c", 0, 9}, {"b", 10, 11}, {"a", 12, std::nullopt}})}),
      map, {});
  const check::CheckReport report = CheckExecutedPlan(map, FreeTurns(), executed);
  EXPECT_EQ(report.conflicts(), 1);
}

TEST(ExecutedPlanTest, ConsecutiveVisitsOfOneNodeMerge) {
  const map::WarehouseMap map = TMap();
  const ExecutedPlan executed = PlanFromTrajectories(
      Response({Trajectory("F1", {{"a", 0, 5}, {"a", 5, 7}, {"b", 8, std::nullopt}})}), map, {});
  EXPECT_THAT(Timeline(executed.plan.forklifts[0]), ElementsAre("a[0.000,7.000]", "b[8.000,8.000]"));
}

TEST(ExecutedPlanTest, TimesAreRoundedToMilliseconds) {
  const map::WarehouseMap map = TMap();
  const ExecutedPlan executed =
      PlanFromTrajectories(Response({Trajectory("F1", {{"a", 0.00049, 1.2346}, {"b", 2.5, std::nullopt}})}), map, {});
  EXPECT_EQ(executed.plan.forklifts[0].waypoints[0].arrive, 0.0);
  EXPECT_EQ(executed.plan.forklifts[0].waypoints[0].depart, 1.235);
}

TEST(ExecutedPlanTest, InitialHeadingComesFromTheScenario) {
  const map::WarehouseMap map = TMap();
  const ExecutedPlan executed = PlanFromTrajectories(
      Response({Trajectory("F1", {{"a", 0, std::nullopt}}), Trajectory("F2", {{"c", 0, std::nullopt}})}), map,
      {{"F1", 90.0}, {"F2", std::nullopt}});
  EXPECT_EQ(executed.plan.forklifts[0].initial_heading_deg, 90.0);
  EXPECT_FALSE(executed.plan.forklifts[1].initial_heading_deg.has_value());
}

TEST(ExecutedPlanTest, MetricsMeasureTheExecution) {
  const map::WarehouseMap map = TMap();
  const ExecutedPlan executed = PlanFromTrajectories(
      Response({Trajectory("F1", {{"a", 0, 1}, {"b", 2, 3}, {"d", 4, std::nullopt}}),
                Trajectory("F2", {{"c", 1, 6}, {"b", 7, std::nullopt}})}),
      map, {});
  EXPECT_DOUBLE_EQ(executed.plan.metrics.sum_of_costs, 4.0 + 6.0);
  EXPECT_DOUBLE_EQ(executed.plan.metrics.makespan, 7.0);
  EXPECT_EQ(executed.plan.metrics.turns, 1);  // F1: east, then north
}

TEST(ExecutedPlanTest, OutOfServiceForkliftRecordsWhenItWasTakenOut) {
  const map::WarehouseMap map = TMap();
  const ExecutedPlan executed = PlanFromTrajectories(
      Response({Trajectory("F1", {{"a", 0, 1}, {"b", 2, 30}}, /*out_of_service=*/true)}), map, {});
  EXPECT_THAT(Timeline(executed.plan.forklifts[0]), ElementsAre("a[0.000,1.000]", "b[2.000,30.000]"));
  EXPECT_EQ(executed.plan.forklifts[0].removed_at, 30.0);
}

TEST(ExecutedPlanTest, OutOfServiceForkliftNoLongerHoldsItsNodeOnceTakenOut) {
  const map::WarehouseMap map = TMap();
  // F1 is taken out on b at 30 s; F2 drives through b at 40 s.
  const ExecutedPlan executed = PlanFromTrajectories(
      Response({Trajectory("F1", {{"a", 0, 1}, {"b", 2, 30}}, /*out_of_service=*/true),
                Trajectory("F2", {{"c", 0, 39}, {"b", 40, 41}, {"a", 42, std::nullopt}})}),
      map, {});
  EXPECT_EQ(executed.plan.forklifts[0].removed_at, 30.0);
  EXPECT_EQ(CheckExecutedPlan(map, FreeTurns(), executed).conflicts(), 0);
  // Without the removal, the plan semantics keep F1 parked on b for good.
  plan::Plan kept = executed.plan;
  kept.forklifts[0].removed_at.reset();
  EXPECT_EQ(check::CheckPlan(map, FreeTurns(), kept).conflicts(), 1);
}

// Issue 13: a busy 1,000-forklift load run ended with 46 conflicts in its last
// two wall seconds, "F113 and F429 both hold node pl5-76 from 6664.459 s on":
// every trajectory is taken up to one instant, and one that had just left a
// node (on its next arc then) seemed parked there for good when another
// arrived. It holds that node until it left.
TEST(ExecutedPlanTest, ForkliftRecordedWhileDrivingDoesNotParkWhereItCameFrom) {
  const map::WarehouseMap map = TMap();
  // F1 leaves b at 5 s and the record ends on its way to c; F2 arrives at b at 10 s.
  const ExecutedPlan executed = PlanFromTrajectories(
      Response({Trajectory("F1", {{"a", 0, 1}, {"b", 2, 5}}),
                Trajectory("F2", {{"d", 0, 9}, {"b", 10, std::nullopt}})}),
      map, {});
  EXPECT_EQ(executed.plan.forklifts[0].removed_at, 5.0);
  EXPECT_FALSE(executed.plan.forklifts[1].removed_at.has_value()) << "F2 is parked on b";
  EXPECT_EQ(CheckExecutedPlan(map, FreeTurns(), executed).conflicts(), 0);
  // Still a conflict when F2 arrives before F1 has left.
  const ExecutedPlan early = PlanFromTrajectories(
      Response({Trajectory("F1", {{"a", 0, 1}, {"b", 2, 5}}),
                Trajectory("F2", {{"d", 0, 3}, {"b", 4, std::nullopt}})}),
      map, {});
  EXPECT_EQ(CheckExecutedPlan(map, FreeTurns(), early).conflicts(), 1);
}

TEST(ExecutedPlanTest, OutOfServiceForkliftConflictsBeforeRemovalAreKept) {
  const map::WarehouseMap map = TMap();
  // F2 enters b at 20 s while F1 still stands there (taken out at 30 s).
  const ExecutedPlan executed = PlanFromTrajectories(
      Response({Trajectory("F1", {{"a", 0, 1}, {"b", 2, 30}}, /*out_of_service=*/true),
                Trajectory("F2", {{"c", 0, 19}, {"b", 20, 21}, {"a", 22, std::nullopt}})}),
      map, {});
  const check::CheckReport report = CheckExecutedPlan(map, FreeTurns(), executed);
  ASSERT_EQ(report.conflicts(), 1);
  EXPECT_EQ(report.problems[0].resource, "b");
}

TEST(ExecutedPlanTest, ForkliftsFollowingEachOtherDoNotConflict) {
  const map::WarehouseMap map = TMap();
  const ExecutedPlan executed = PlanFromTrajectories(
      Response({Trajectory("F1", {{"a", 0, 1}, {"b", 2, 3}, {"d", 4, std::nullopt}}),
                Trajectory("F2", {{"c", 0, 4}, {"b", 5, 6}, {"a", 7, std::nullopt}})}),
      map, {});
  const check::CheckReport report = CheckExecutedPlan(map, FreeTurns(), executed);
  EXPECT_THAT(report.problems, IsEmpty());
}

TEST(ExecutedPlanTest, HeadOnMeetingOnAnArcIsAConflict) {
  const map::WarehouseMap map = TMap();
  // F1 drives a -> b during (1, 3) while F2 drives b -> a during (1.5, 2.5).
  const ExecutedPlan executed = PlanFromTrajectories(
      Response({Trajectory("F1", {{"a", 0, 1}, {"b", 3, std::nullopt}}),
                Trajectory("F2", {{"b", 0, 1.5}, {"a", 2.5, std::nullopt}})}),
      map, {});
  const check::CheckReport report = CheckExecutedPlan(map, FreeTurns(), executed);
  bool arc_overlap = false;
  for (const check::Problem& p : report.problems) arc_overlap = arc_overlap || p.kind == check::ProblemKind::kArcOverlap;
  EXPECT_TRUE(arc_overlap);
}

plan::Plan OneForklift(const std::vector<std::string>& nodes, std::optional<double> heading) {
  plan::ForkliftPlan forklift;
  forklift.id = "F1";
  forklift.initial_heading_deg = heading;
  double t = 0;
  for (const std::string& node : nodes) {
    forklift.waypoints.push_back({node, 0, 0, t, t + 1, plan::Action::kNone, ""});
    t += 2;
  }
  plan::Plan p;
  p.forklifts.push_back(forklift);
  return p;
}

TEST(CountManeuversTest, StraightDriveHasNone) {
  EXPECT_EQ(CountManeuvers(TMap(), OneForklift({"a", "b", "c"}, 0.0)), 0);
}

TEST(CountManeuversTest, EachHeadingChangeBetweenArcsCounts) {
  EXPECT_EQ(CountManeuvers(TMap(), OneForklift({"a", "b", "d", "b", "c"}, std::nullopt)), 3);
}

TEST(CountManeuversTest, TurningBackCountsOnce) {
  EXPECT_EQ(CountManeuvers(TMap(), OneForklift({"a", "b", "a"}, std::nullopt)), 1);
}

TEST(CountManeuversTest, InitialHeadingCountsTheFirstTurn) {
  EXPECT_EQ(CountManeuvers(TMap(), OneForklift({"a", "b"}, 90.0)), 1);
  EXPECT_EQ(CountManeuvers(TMap(), OneForklift({"a", "b"}, std::nullopt)), 0);
}

TEST(CountManeuversTest, AgreesWithTheCheckerWithoutStationTurns) {
  const map::WarehouseMap map = TMap();
  const plan::Plan p = OneForklift({"d", "b", "a", "b", "c"}, 180.0);
  EXPECT_EQ(CountManeuvers(map, p), check::CheckPlan(map, FreeTurns(), p).turns);
}

}  // namespace
}  // namespace forklane::warehouse
