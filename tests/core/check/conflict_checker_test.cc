// Tests of the conflict checker, the oracle of the planner tests: tiny
// hand-drawn maps and hand-written plans with the exact expected problems,
// plus seeded random plans cross-checked against an all-pairs reference.
#include "core/check/conflict_checker.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <ostream>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/plan/plan.h"
#include "tests/testing/status_matchers.h"

namespace forklane::check {

// Readable gtest output for failed expectations on problems.
void PrintTo(const Problem& p, std::ostream* os) {
  *os << "{" << ProblemKindName(p.kind) << " " << p.forklift << "/" << p.other_forklift << " "
      << p.resource << " [" << p.start << ", " << p.end << "] \"" << p.message << "\"}";
}

namespace {

using ::forklane::testing::IsOk;
using ::testing::AllOf;
using ::testing::DoubleEq;
using ::testing::ElementsAre;
using ::testing::Eq;
using ::testing::Field;
using ::testing::Gt;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::Matcher;
using ::testing::Not;

using map::ArcSpec;
using map::MotionModel;
using map::NodeSpec;
using map::StationSpec;
using map::WarehouseMap;
using plan::Action;
using plan::ForkliftPlan;
using plan::Plan;
using plan::Waypoint;

// ----------------------------------------------------------------- fixtures

NodeSpec NodeAt(std::string id, double x, double y) {
  NodeSpec node;
  node.id = std::move(id);
  node.x = x;
  node.y = y;
  return node;
}

// A two-way arc as long as the distance between its nodes, no speed limit.
ArcSpec Lane(std::string from, std::string to) {
  ArcSpec arc;
  arc.from = std::move(from);
  arc.to = std::move(to);
  return arc;
}

ArcSpec OneWayLane(std::string from, std::string to) {
  ArcSpec arc = Lane(std::move(from), std::move(to));
  arc.two_way = false;
  return arc;
}

ArcSpec LimitedLane(std::string from, std::string to, double speed_limit) {
  ArcSpec arc = Lane(std::move(from), std::move(to));
  arc.speed_limit = speed_limit;
  return arc;
}

ArcSpec LaneOfLength(std::string from, std::string to, double length) {
  ArcSpec arc = Lane(std::move(from), std::move(to));
  arc.length = length;
  return arc;
}

StationSpec StationAt(std::string id, std::string node, map::StationKind kind,
                      std::optional<double> heading_deg = std::nullopt) {
  StationSpec station;
  station.id = std::move(id);
  station.node = std::move(node);
  station.kind = kind;
  station.heading_deg = heading_deg;
  return station;
}

WarehouseMap MakeMap(std::vector<NodeSpec> nodes, std::vector<ArcSpec> arcs,
                     std::vector<StationSpec> stations = {}) {
  absl::StatusOr<WarehouseMap> map =
      WarehouseMap::Create("test", std::move(nodes), std::move(arcs), std::move(stations));
  EXPECT_THAT(map, IsOk());
  return *std::move(map);
}

// n0 - n1 - ... - n{count-1} along +x, `spacing` metres apart, two-way.
WarehouseMap LineMap(int count, double spacing = 1.0) {
  std::vector<NodeSpec> nodes;
  std::vector<ArcSpec> arcs;
  for (int i = 0; i < count; ++i) {
    nodes.push_back(NodeAt(absl::StrCat("n", i), i * spacing, 0.0));
    if (i > 0) arcs.push_back(Lane(absl::StrCat("n", i - 1), absl::StrCat("n", i)));
  }
  return MakeMap(std::move(nodes), std::move(arcs));
}

std::string Cell(int x, int y) { return absl::StrCat("x", x, "y", y); }

// A 4-connected grid of unit arcs, node "x<col>y<row>" at (col, row).
WarehouseMap GridMap(int width, int height) {
  std::vector<NodeSpec> nodes;
  std::vector<ArcSpec> arcs;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      nodes.push_back(NodeAt(Cell(x, y), static_cast<double>(x), static_cast<double>(y)));
      if (x > 0) arcs.push_back(Lane(Cell(x - 1, y), Cell(x, y)));
      if (y > 0) arcs.push_back(Lane(Cell(x, y - 1), Cell(x, y)));
    }
  }
  return MakeMap(std::move(nodes), std::move(arcs));
}

Waypoint Wp(std::string node, double arrive, double depart) {
  Waypoint wp;
  wp.node = std::move(node);
  wp.arrive = arrive;
  wp.depart = depart;
  return wp;
}

Waypoint Serve(std::string node, double arrive, double depart, Action action,
               std::string station) {
  Waypoint wp = Wp(std::move(node), arrive, depart);
  wp.action = action;
  wp.station = std::move(station);
  return wp;
}

ForkliftPlan Forklift(std::string id, std::vector<Waypoint> waypoints) {
  ForkliftPlan forklift;
  forklift.id = std::move(id);
  forklift.waypoints = std::move(waypoints);
  return forklift;
}

Plan MakePlan(std::vector<ForkliftPlan> forklifts) {
  Plan plan;
  plan.forklifts = std::move(forklifts);
  return plan;
}

// Classic MAPF on unit grids: unit speed, free turns, no service, no margin.
MotionModel Classic() {
  MotionModel motion;
  motion.max_speed_mps = 1.0;
  motion.turn_rate_dps = std::numeric_limits<double>::infinity();
  motion.load_seconds = 0.0;
  motion.unload_seconds = 0.0;
  motion.safety_margin_seconds = 0.0;
  return motion;
}

// Vivaldini et al. 2010, section IV: 1 m/s, 5 deg/s; 20 s per load/unload.
MotionModel Vivaldini() {
  MotionModel motion;
  motion.max_speed_mps = 1.0;
  motion.turn_rate_dps = 5.0;
  motion.load_seconds = 20.0;
  motion.unload_seconds = 20.0;
  motion.safety_margin_seconds = 0.0;
  return motion;
}

Matcher<const Problem&> ProblemIs(ProblemKind kind, absl::string_view forklift,
                                  absl::string_view other, absl::string_view resource) {
  return AllOf(Field(&Problem::kind, Eq(kind)), Field(&Problem::forklift, Eq(forklift)),
               Field(&Problem::other_forklift, Eq(other)),
               Field(&Problem::resource, Eq(resource)));
}

Matcher<const Problem&> During(double start, double end) {
  return AllOf(Field(&Problem::start, DoubleEq(start)), Field(&Problem::end, DoubleEq(end)));
}

Matcher<const Problem&> MessageHas(absl::string_view text) {
  return Field(&Problem::message, HasSubstr(std::string(text)));
}

// ---------------------------------------------------------------- conflicts

TEST(ConflictCheckerTest, ValidTwoForkliftPlanPasses) {
  const WarehouseMap map = LineMap(5);
  const Plan plan = MakePlan({Forklift("A", {Wp("n0", 0, 0), Wp("n1", 1, 1), Wp("n2", 2, 2)}),
                              Forklift("B", {Wp("n4", 0, 0), Wp("n3", 1, 1)})});

  const CheckReport report = CheckPlan(map, Classic(), plan);

  EXPECT_THAT(report.problems, IsEmpty());
  EXPECT_TRUE(report.ok());
  EXPECT_EQ(report.conflicts(), 0);
}

TEST(ConflictCheckerTest, EnteringAtTheInstantAnotherDepartsIsNodeOverlap) {
  const WarehouseMap map = LineMap(3);
  const Plan plan = MakePlan({Forklift("A", {Wp("n1", 0, 5), Wp("n2", 6, 6)}),
                              Forklift("B", {Wp("n0", 0, 4), Wp("n1", 5, 5)})});

  const CheckReport report = CheckPlan(map, Classic(), plan);

  EXPECT_THAT(report.problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kNodeOverlap, "A", "B", "n1"), During(5, 5),
                                Field(&Problem::x, DoubleEq(1.0)),
                                Field(&Problem::message,
                                      Eq("forklifts A and B both hold node n1 during [5, 5] s")))));
  EXPECT_EQ(report.conflicts(), 1);
}

TEST(ConflictCheckerTest, EnteringOneSecondAfterDepartureIsFine) {
  const WarehouseMap map = LineMap(3);
  const Plan plan = MakePlan({Forklift("A", {Wp("n1", 0, 5), Wp("n2", 6, 6)}),
                              Forklift("B", {Wp("n0", 0, 5), Wp("n1", 6, 6)})});

  EXPECT_THAT(CheckPlan(map, Classic(), plan).problems, IsEmpty());
}

TEST(ConflictCheckerTest, FollowingOneStepBehindIsFine) {
  const WarehouseMap map = LineMap(5);
  const Plan plan = MakePlan(
      {Forklift("A", {Wp("n1", 0, 0), Wp("n2", 1, 1), Wp("n3", 2, 2), Wp("n4", 3, 3)}),
       Forklift("B", {Wp("n0", 0, 0), Wp("n1", 1, 1), Wp("n2", 2, 2), Wp("n3", 3, 3)})});

  EXPECT_THAT(CheckPlan(map, Classic(), plan).problems, IsEmpty());
}

TEST(ConflictCheckerTest, SwapAcrossOneArcIsArcOverlap) {
  const WarehouseMap map = LineMap(2);
  const Plan plan = MakePlan({Forklift("A", {Wp("n0", 0, 0), Wp("n1", 1, 1)}),
                              Forklift("B", {Wp("n1", 0, 0), Wp("n0", 1, 1)})});

  const CheckReport report = CheckPlan(map, Classic(), plan);

  EXPECT_THAT(report.problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kArcOverlap, "A", "B", "n0--n1"),
                                During(0, 1), Field(&Problem::x, DoubleEq(0.5)),
                                Field(&Problem::message, Eq("forklifts A and B both hold arc "
                                                            "n0--n1 during (0, 1) s")))));
  EXPECT_EQ(report.conflicts(), 1);
}

TEST(ConflictCheckerTest, HeadOnMeetingInsideArcIsArcOverlap) {
  const WarehouseMap map =
      MakeMap({NodeAt("a", 0, 0), NodeAt("b", 10, 0)}, {Lane("a", "b")});
  const Plan plan = MakePlan({Forklift("A", {Wp("a", 0, 0), Wp("b", 10, 10)}),
                              Forklift("B", {Wp("b", 0, 3), Wp("a", 13, 13)})});

  EXPECT_THAT(CheckPlan(map, Classic(), plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kArcOverlap, "A", "B", "a--b"),
                                During(3, 10))));
}

TEST(ConflictCheckerTest, CrossingAtIntersectionIsNodeOverlap) {
  const WarehouseMap map = MakeMap(
      {NodeAt("c", 0, 0), NodeAt("w", -1, 0), NodeAt("e", 1, 0), NodeAt("s", 0, -1),
       NodeAt("n", 0, 1)},
      {Lane("w", "c"), Lane("c", "e"), Lane("s", "c"), Lane("c", "n")});
  const Plan plan = MakePlan({Forklift("A", {Wp("w", 0, 0), Wp("c", 1, 1), Wp("e", 2, 2)}),
                              Forklift("B", {Wp("s", 0, 0), Wp("c", 1, 1), Wp("n", 2, 2)})});

  EXPECT_THAT(CheckPlan(map, Classic(), plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kNodeOverlap, "A", "B", "c"),
                                During(1, 1))));
}

TEST(ConflictCheckerTest, ParkedForkliftBlocksLaterArrivalForever) {
  const WarehouseMap map = LineMap(4);
  const Plan plan = MakePlan({Forklift("A", {Wp("n0", 0, 0), Wp("n1", 1, 1), Wp("n2", 2, 2)}),
                              Forklift("B", {Wp("n3", 0, 999), Wp("n2", 1000, 1000)})});

  EXPECT_THAT(
      CheckPlan(map, Classic(), plan).problems,
      ElementsAre(AllOf(ProblemIs(ProblemKind::kNodeOverlap, "A", "B", "n2"),
                        Field(&Problem::start, DoubleEq(1000)), Field(&Problem::end, Gt(1e9)),
                        Field(&Problem::message,
                              Eq("forklifts A and B both hold node n2 from 1000 s on")))));
}

TEST(ConflictCheckerTest, LastWaypointIsHeldWhateverItsDepartSays) {
  const WarehouseMap map = LineMap(3);
  const Plan plan = MakePlan({Forklift("A", {Wp("n0", 0, 0), Wp("n1", 1, 2)}),
                              Forklift("B", {Wp("n2", 0, 9), Wp("n1", 10, 10)})});

  EXPECT_THAT(CheckPlan(map, Classic(), plan).problems,
              ElementsAre(ProblemIs(ProblemKind::kNodeOverlap, "A", "B", "n1")));
}

TEST(ConflictCheckerTest, RemovedForkliftHoldsItsLastNodeOnlyUntilRemoved) {
  const WarehouseMap map = LineMap(3);
  Plan plan = MakePlan({Forklift("A", {Wp("n0", 0, 0), Wp("n1", 1, 2)}),
                        Forklift("B", {Wp("n2", 0, 9), Wp("n1", 10, 10)})});
  plan.forklifts[0].removed_at = 9.5;  // taken off the floor before B arrives
  EXPECT_THAT(CheckPlan(map, Classic(), plan).problems, IsEmpty());

  plan.forklifts[0].removed_at = 10.0;  // still there when B arrives
  EXPECT_THAT(CheckPlan(map, Classic(), plan).problems,
              ElementsAre(ProblemIs(ProblemKind::kNodeOverlap, "A", "B", "n1")));
}

TEST(ConflictCheckerTest, SafetyMarginExtendsNodeHold) {
  const WarehouseMap map = LineMap(3);
  MotionModel motion = Classic();
  motion.safety_margin_seconds = 2.0;
  const Plan plan = MakePlan({Forklift("A", {Wp("n1", 0, 5), Wp("n2", 6, 6)}),
                              Forklift("B", {Wp("n0", 0, 5.5), Wp("n1", 6.5, 6.5)})});

  EXPECT_THAT(CheckPlan(map, motion, plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kNodeOverlap, "A", "B", "n1"),
                                During(6.5, 7),
                                MessageHas("both hold node n1 during [6.5, 7] s"))));
}

TEST(ConflictCheckerTest, ArrivalAfterSafetyMarginIsFine) {
  const WarehouseMap map = LineMap(3);
  MotionModel motion = Classic();
  motion.safety_margin_seconds = 2.0;
  const Plan plan = MakePlan({Forklift("A", {Wp("n1", 0, 5), Wp("n2", 6, 6)}),
                              Forklift("B", {Wp("n0", 0, 6.5), Wp("n1", 7.5, 7.5)})});

  EXPECT_THAT(CheckPlan(map, motion, plan).problems, IsEmpty());
}

TEST(ConflictCheckerTest, SafetyMarginExtendsArcHold) {
  const WarehouseMap map = LineMap(3);
  MotionModel motion = Classic();
  motion.safety_margin_seconds = 2.0;
  // A holds n0 [0, 2], arc n0--n1 (0, 3), n1 [1, 3]. B follows into the arc
  // after A's node hold on n0 ended: at 2.5 s it is inside A's arc margin, at
  // 3 s it is not.
  const ForkliftPlan a = Forklift("A", {Wp("n0", 0, 0), Wp("n1", 1, 1), Wp("n2", 2, 2)});
  const Plan early = MakePlan({a, Forklift("B", {Wp("n0", 2.5, 2.5), Wp("n1", 3.5, 3.5)})});
  const Plan late = MakePlan({a, Forklift("B", {Wp("n0", 3, 3), Wp("n1", 4, 4)})});

  EXPECT_THAT(CheckPlan(map, motion, early).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kArcOverlap, "A", "B", "n0--n1"),
                                During(2.5, 3))));
  EXPECT_THAT(CheckPlan(map, motion, late).problems, IsEmpty());
}

TEST(ConflictCheckerTest, ReportsOneProblemPerOverlappingRun) {
  const WarehouseMap map = LineMap(3);
  MotionModel motion = Classic();
  motion.safety_margin_seconds = 2.0;
  // With the margin, A's two visits to n1 ([0, 3] and [3, 5]) form one run;
  // B, parked at n1 from 2.5 s, overlaps both visits.
  const Plan plan = MakePlan(
      {Forklift("A", {Wp("n1", 0, 1), Wp("n2", 2, 2), Wp("n1", 3, 3), Wp("n0", 4, 4)}),
       Forklift("B", {Wp("n1", 2.5, 2.5)})});

  EXPECT_THAT(CheckPlan(map, motion, plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kNodeOverlap, "A", "B", "n1"),
                                During(2.5, 5))));
}

// ------------------------------------------------------------------ physics

TEST(ConflictCheckerTest, RejectsDrivingFasterThanSpeedLimit) {
  const WarehouseMap map = MakeMap({NodeAt("a", 0, 0), NodeAt("b", 10, 0)},
                                   {LimitedLane("a", "b", 0.5)});
  const Plan plan = MakePlan({Forklift("A", {Wp("a", 0, 0), Wp("b", 19.9, 19.9)})});

  EXPECT_THAT(CheckPlan(map, Vivaldini(), plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kTooFast, "A", "", "a--b"),
                                During(0, 19.9), MessageHas("in 19.9 s; it needs at least 20 s"))));
}

TEST(ConflictCheckerTest, AcceptsDrivingAtSpeedLimitWithinOneMillisecond) {
  const WarehouseMap map = MakeMap({NodeAt("a", 0, 0), NodeAt("b", 10, 0)},
                                   {LimitedLane("a", "b", 0.5)});

  EXPECT_THAT(CheckPlan(map, Vivaldini(),
                        MakePlan({Forklift("A", {Wp("a", 0, 0), Wp("b", 19.999, 19.999)})}))
                  .problems,
              IsEmpty());
  EXPECT_THAT(CheckPlan(map, Vivaldini(),
                        MakePlan({Forklift("A", {Wp("a", 0, 0), Wp("b", 19.998, 19.998)})}))
                  .problems,
              ElementsAre(ProblemIs(ProblemKind::kTooFast, "A", "", "a--b")));
}

TEST(ConflictCheckerTest, RejectsDrivingFasterThanMaxSpeed) {
  const WarehouseMap map =
      MakeMap({NodeAt("a", 0, 0), NodeAt("b", 10, 0)}, {Lane("a", "b")});
  MotionModel motion = Vivaldini();
  motion.max_speed_mps = 2.0;
  const Plan plan = MakePlan({Forklift("A", {Wp("a", 0, 0), Wp("b", 4.9, 4.9)})});

  EXPECT_THAT(CheckPlan(map, motion, plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kTooFast, "A", "", "a--b"),
                                MessageHas("it needs at least 5 s"))));
}

TEST(ConflictCheckerTest, UsesArcLengthRatherThanDistance) {
  const WarehouseMap map =
      MakeMap({NodeAt("a", 0, 0), NodeAt("b", 1, 0)}, {LaneOfLength("a", "b", 30.0)});
  const Plan plan = MakePlan({Forklift("A", {Wp("a", 0, 0), Wp("b", 29, 29)})});

  EXPECT_THAT(CheckPlan(map, Vivaldini(), plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kTooFast, "A", "", "a--b"),
                                MessageHas("it needs at least 30 s"))));
}

// a (0,0) -> b (10,0) -> c (10,10): a 90-degree left turn at b.
WarehouseMap LMap() {
  return MakeMap({NodeAt("a", 0, 0), NodeAt("b", 10, 0), NodeAt("c", 10, 10)},
                 {Lane("a", "b"), Lane("b", "c")});
}

TEST(ConflictCheckerTest, RejectsStayTooShortForNinetyDegreeTurn) {
  const Plan plan =
      MakePlan({Forklift("A", {Wp("a", 0, 0), Wp("b", 10, 27.9), Wp("c", 37.9, 37.9)})});

  EXPECT_THAT(CheckPlan(LMap(), Vivaldini(), plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kTooShortStay, "A", "", "b"),
                                During(10, 27.9),
                                Field(&Problem::message,
                                      Eq("forklift A waypoints[1] (node 'b') stays 17.9 s, but "
                                         "turning 90 deg take 18 s")))));
}

TEST(ConflictCheckerTest, AcceptsStayCoveringNinetyDegreeTurn) {
  const Plan plan =
      MakePlan({Forklift("A", {Wp("a", 0, 0), Wp("b", 10, 28), Wp("c", 38, 38)})});

  const CheckReport report = CheckPlan(LMap(), Vivaldini(), plan);

  EXPECT_THAT(report.problems, IsEmpty());
  EXPECT_EQ(report.turns, 1);
}

TEST(ConflictCheckerTest, InfiniteTurnRateMakesTurnsFreeButCounted) {
  const Plan plan =
      MakePlan({Forklift("A", {Wp("a", 0, 0), Wp("b", 10, 10), Wp("c", 20, 20)})});
  MotionModel motion = Vivaldini();
  motion.turn_rate_dps = std::numeric_limits<double>::infinity();

  const CheckReport report = CheckPlan(LMap(), motion, plan);

  EXPECT_THAT(report.problems, IsEmpty());
  EXPECT_EQ(report.turns, 1);
}

TEST(ConflictCheckerTest, LoadWaypointNeedsServiceTime) {
  const WarehouseMap map =
      MakeMap({NodeAt("a", 0, 0), NodeAt("b", 10, 0), NodeAt("c", 20, 0)},
              {Lane("a", "b"), Lane("b", "c")}, {StationAt("S", "b", map::StationKind::kLoading)});
  const Plan plan = MakePlan({Forklift(
      "A", {Wp("a", 0, 0), Serve("b", 10, 29.9, Action::kLoad, "S"), Wp("c", 39.9, 39.9)})});

  EXPECT_THAT(CheckPlan(map, Vivaldini(), plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kTooShortStay, "A", "", "b"),
                                MessageHas("stays 19.9 s, but 20 s of loading take 20 s"))));
}

TEST(ConflictCheckerTest, UnloadAtLastWaypointNeedsServiceTime) {
  const WarehouseMap map = MakeMap({NodeAt("a", 0, 0), NodeAt("b", 10, 0)},
                                   {Lane("a", "b")},
                                   {StationAt("U", "b", map::StationKind::kUnloading)});
  const Plan plan =
      MakePlan({Forklift("A", {Wp("a", 0, 0), Serve("b", 10, 25, Action::kUnload, "U")})});

  EXPECT_THAT(CheckPlan(map, Vivaldini(), plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kTooShortStay, "A", "", "b"),
                                MessageHas("stays 15 s, but 20 s of unloading take 20 s"))));
}

// a (0,0) <-> b (10,0); station S at b must be served facing +y (90 deg).
WarehouseMap StationMap() {
  return MakeMap({NodeAt("a", 0, 0), NodeAt("b", 10, 0)}, {Lane("a", "b")},
                 {StationAt("S", "b", map::StationKind::kLoading, 90.0)});
}

TEST(ConflictCheckerTest, StationHeadingForcesExtraTurn) {
  // Passing straight through b, but loading there facing 90: 18 + 20 + 18 s.
  const WarehouseMap map =
      MakeMap({NodeAt("a", 0, 0), NodeAt("b", 10, 0), NodeAt("c", 20, 0)},
              {Lane("a", "b"), Lane("b", "c")},
              {StationAt("S", "b", map::StationKind::kLoading, 90.0)});
  const Plan plan = MakePlan({Forklift(
      "A", {Wp("a", 0, 0), Serve("b", 10, 65.9, Action::kLoad, "S"), Wp("c", 75.9, 75.9)})});

  EXPECT_THAT(CheckPlan(map, Vivaldini(), plan).problems,
              ElementsAre(AllOf(
                  ProblemIs(ProblemKind::kTooShortStay, "A", "", "b"),
                  MessageHas("stays 55.9 s, but turning 180 deg and 20 s of loading take 56 s"))));
}

TEST(ConflictCheckerTest, StationHeadingTurnsAreCounted) {
  // Arrive facing 0, load facing 90, leave facing 180: two turns in 56 s.
  const Plan plan = MakePlan({Forklift(
      "A", {Wp("a", 0, 0), Serve("b", 10, 66, Action::kLoad, "S"), Wp("a", 76, 76)})});

  const CheckReport report = CheckPlan(StationMap(), Vivaldini(), plan);

  EXPECT_THAT(report.problems, IsEmpty());
  EXPECT_EQ(report.turns, 2);
}

TEST(ConflictCheckerTest, InitialHeadingCostsATurn) {
  const WarehouseMap map =
      MakeMap({NodeAt("a", 0, 0), NodeAt("b", 10, 0)}, {Lane("a", "b")});
  ForkliftPlan forklift = Forklift("A", {Wp("a", 0, 17.9), Wp("b", 27.9, 27.9)});
  forklift.initial_heading_deg = 90.0;

  const CheckReport report = CheckPlan(map, Vivaldini(), MakePlan({forklift}));

  EXPECT_THAT(report.problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kTooShortStay, "A", "", "a"),
                                MessageHas("waypoints[0] (node 'a') stays 17.9 s, but turning "
                                           "90 deg take 18 s"))));
  EXPECT_EQ(report.turns, 1);
}

TEST(ConflictCheckerTest, FreeFirstHeadingCostsNothingAndIsNotCounted) {
  const WarehouseMap map =
      MakeMap({NodeAt("a", 0, 0), NodeAt("b", 0, 10)}, {Lane("a", "b")});
  const Plan plan = MakePlan({Forklift("A", {Wp("a", 0, 0), Wp("b", 10, 10)})});

  const CheckReport report = CheckPlan(map, Vivaldini(), plan);

  EXPECT_THAT(report.problems, IsEmpty());
  EXPECT_EQ(report.turns, 0);
}

TEST(ConflictCheckerTest, CountsTurnsExactlyOnLShapedRoutes) {
  const WarehouseMap map = GridMap(3, 3);
  // A: along row 0 to the corner, then up column 2: one turn.
  ForkliftPlan a = Forklift("A", {Wp(Cell(0, 0), 0, 0), Wp(Cell(1, 0), 1, 1), Wp(Cell(2, 0), 2, 2),
                                  Wp(Cell(2, 1), 3, 3), Wp(Cell(2, 2), 4, 4)});
  // B: starts facing +x, drives -y (one turn), then +x (another).
  ForkliftPlan b =
      Forklift("B", {Wp(Cell(0, 2), 0, 0), Wp(Cell(0, 1), 1, 1), Wp(Cell(1, 1), 2, 2)});
  b.initial_heading_deg = 0.0;

  const CheckReport report = CheckPlan(map, Classic(), MakePlan({a, b}));

  EXPECT_THAT(report.problems, IsEmpty());
  EXPECT_EQ(report.turns, 3);
}

// The example of docs/plan-format.md, on the map it describes.
TEST(ConflictCheckerTest, DocumentedPlanExampleIsValidWithEightTurns) {
  const WarehouseMap map = MakeMap(
      {NodeAt("d1", -5, 0), NodeAt("hub", 0, 0), NodeAt("a1", 5, 2), NodeAt("p1", 5, -2),
       NodeAt("d2", -5, 2), NodeAt("c1", -5, -2)},
      {Lane("d1", "hub"), Lane("hub", "a1"), Lane("hub", "p1"), Lane("d2", "hub"),
       Lane("c1", "hub")},
      {StationAt("A01", "a1", map::StationKind::kLoading, 0.0),
       StationAt("PLATFORM-1", "p1", map::StationKind::kUnloading, 270.0)});
  ForkliftPlan f1 = Forklift(
      "F1", {Wp("d1", 0, 18), Wp("hub", 23, 27.361),
             Serve("a1", 32.747, 88.747, Action::kLoad, "A01"), Wp("hub", 94.133, 121.413),
             Serve("p1", 126.799, 182.799, Action::kUnload, "PLATFORM-1"),
             Wp("hub", 188.185, 192.546), Wp("d1", 197.546, 197.546)});
  f1.initial_heading_deg = 90.0;
  ForkliftPlan f3 = Forklift("F3", {Wp("c1", 0, 0)});
  f3.failure = "planning budget spent before a route to station 'A02' was found";
  const Plan plan = MakePlan({f1, Forklift("F2", {Wp("d2", 0, 0)}), f3});

  const CheckReport report = CheckPlan(map, Vivaldini(), plan);

  EXPECT_THAT(report.problems, IsEmpty());
  EXPECT_EQ(report.turns, 8);
}

// ---------------------------------------------------------------- structure

TEST(ConflictCheckerTest, ReportsUnknownNode) {
  const WarehouseMap map = LineMap(2);
  const Plan plan = MakePlan({Forklift("A", {Wp("n0", 0, 0), Wp("zz", 1, 1), Wp("n1", 2, 2)})});

  EXPECT_THAT(CheckPlan(map, Classic(), plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kUnknownNode, "A", "", "zz"),
                                Field(&Problem::message,
                                      Eq("forklift A waypoints[1] names unknown node 'zz'")))));
}

TEST(ConflictCheckerTest, ReportsMissingArc) {
  const WarehouseMap map = LineMap(3);
  const Plan plan = MakePlan({Forklift("A", {Wp("n0", 0, 0), Wp("n2", 2, 2)})});

  EXPECT_THAT(CheckPlan(map, Classic(), plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kNoSuchArc, "A", "", "n0--n2"),
                                MessageHas("waypoints[0] -> [1]: no arc joins 'n0' and 'n2'"))));
}

TEST(ConflictCheckerTest, ReportsWrongWayOnOneWayArc) {
  const WarehouseMap map = MakeMap({NodeAt("a", 0, 0), NodeAt("b", 1, 0)},
                                   {OneWayLane("a", "b")});
  const Plan plan = MakePlan({Forklift("A", {Wp("b", 0, 0), Wp("a", 1, 1)})});

  EXPECT_THAT(CheckPlan(map, Classic(), plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kWrongWay, "A", "", "a--b"),
                                MessageHas("one-way arc a--b from 'b' to 'a'"))));
}

TEST(ConflictCheckerTest, ReportsRepeatedNode) {
  const WarehouseMap map = LineMap(2);
  const Plan plan = MakePlan({Forklift("A", {Wp("n0", 0, 1), Wp("n0", 2, 2)})});

  EXPECT_THAT(CheckPlan(map, Classic(), plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kNoSuchArc, "A", "", "n0"),
                                MessageHas("waypoint repeats node 'n0'"))));
}

TEST(ConflictCheckerTest, ReportsDepartureBeforeArrival) {
  const WarehouseMap map = LineMap(2);
  const Plan plan = MakePlan({Forklift("A", {Wp("n0", 5, 4), Wp("n1", 6, 6)})});

  EXPECT_THAT(CheckPlan(map, Classic(), plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kBadTimes, "A", "", "n0"),
                                MessageHas("waypoints[0] (node 'n0') departs at 4 s, before it "
                                           "arrives at 5 s"))));
}

TEST(ConflictCheckerTest, ReportsTimeGoingBackwards) {
  const WarehouseMap map = LineMap(2);
  const Plan plan = MakePlan({Forklift("A", {Wp("n0", 0, 5), Wp("n1", 4, 6)})});

  EXPECT_THAT(CheckPlan(map, Classic(), plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kBadTimes, "A", "", "n1"),
                                MessageHas("waypoints[1] (node 'n1') arrives at 4 s, before "
                                           "waypoints[0] departs at 5 s"))));
}

TEST(ConflictCheckerTest, ReportsUnknownStation) {
  const WarehouseMap map = StationMap();
  const Plan plan = MakePlan(
      {Forklift("A", {Wp("a", 0, 0), Serve("b", 10, 40, Action::kLoad, "S9")})});

  EXPECT_THAT(CheckPlan(map, Vivaldini(), plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kUnknownNode, "A", "", "b"),
                                MessageHas("is loading at unknown station 'S9'"))));
}

TEST(ConflictCheckerTest, ReportsServiceAtStationOfAnotherNode) {
  const WarehouseMap map = StationMap();
  const Plan plan = MakePlan(
      {Forklift("A", {Serve("a", 0, 30, Action::kLoad, "S"), Wp("b", 40, 40)})});

  EXPECT_THAT(CheckPlan(map, Vivaldini(), plan).problems,
              ElementsAre(AllOf(ProblemIs(ProblemKind::kUnknownNode, "A", "", "a"),
                                MessageHas("at station 'S', which is on node 'b'"))));
}

TEST(ConflictCheckerTest, SkipsFailedForklift) {
  const WarehouseMap map = LineMap(2);
  ForkliftPlan failed = Forklift("B", {Wp("n0", 0, 0), Wp("zz", 0, 0)});
  failed.failure = "no route";
  const Plan plan = MakePlan({Forklift("A", {Wp("n0", 0, 0)}), failed});

  EXPECT_THAT(CheckPlan(map, Classic(), plan).problems, IsEmpty());
}

// ------------------------------------------------------------------- report

TEST(ConflictCheckerTest, ProblemKindNamesAreStable) {
  EXPECT_EQ(ProblemKindName(ProblemKind::kNodeOverlap), "node_overlap");
  EXPECT_EQ(ProblemKindName(ProblemKind::kArcOverlap), "arc_overlap");
  EXPECT_EQ(ProblemKindName(ProblemKind::kUnknownNode), "unknown_node");
  EXPECT_EQ(ProblemKindName(ProblemKind::kNoSuchArc), "no_such_arc");
  EXPECT_EQ(ProblemKindName(ProblemKind::kWrongWay), "wrong_way");
  EXPECT_EQ(ProblemKindName(ProblemKind::kTooFast), "too_fast");
  EXPECT_EQ(ProblemKindName(ProblemKind::kTooShortStay), "too_short_stay");
  EXPECT_EQ(ProblemKindName(ProblemKind::kBadTimes), "bad_times");
}

TEST(ConflictCheckerTest, ConflictsCountsOnlyOverlaps) {
  const WarehouseMap map = LineMap(4);
  const Plan plan = MakePlan({Forklift("A", {Wp("n0", 0, 0), Wp("n1", 1, 1)}),
                              Forklift("B", {Wp("n1", 0, 0), Wp("n0", 1, 1)}),
                              Forklift("C", {Wp("n2", 0, 0), Wp("n3", 0.5, 0.5)})});

  const CheckReport report = CheckPlan(map, Classic(), plan);

  EXPECT_THAT(report.problems,
              ElementsAre(ProblemIs(ProblemKind::kArcOverlap, "A", "B", "n0--n1"),
                          ProblemIs(ProblemKind::kTooFast, "C", "", "n2--n3")));
  EXPECT_EQ(report.conflicts(), 1);
  EXPECT_FALSE(report.ok());
}

TEST(ConflictCheckerTest, SortsProblemsByStartThenKindThenForklift) {
  const WarehouseMap map = LineMap(6);
  const Plan plan = MakePlan({
      Forklift("D", {Wp("n5", 10, 10), Wp("n4", 10.5, 10.5)}),  // too fast from 10 s
      Forklift("C", {Wp("n3", 0, 0), Wp("n2", 5, 5)}),          // parks at n2 from 5 s
      Forklift("B", {Wp("n1", 0, 4), Wp("n2", 5, 5)}),          // also from 5 s
      Forklift("E", {Wp("yy", 5, 5)}),                          // unknown node at 5 s
      Forklift("A", {Wp("zz", 5, 5)}),                          // also
  });

  EXPECT_THAT(CheckPlan(map, Classic(), plan).problems,
              ElementsAre(ProblemIs(ProblemKind::kNodeOverlap, "C", "B", "n2"),
                          ProblemIs(ProblemKind::kUnknownNode, "A", "", "zz"),
                          ProblemIs(ProblemKind::kUnknownNode, "E", "", "yy"),
                          ProblemIs(ProblemKind::kTooFast, "D", "", "n4--n5")));
}

// ------------------------------------------------------------- randomized

TEST(ConflictCheckerTest, RandomParkedFleetHasExactlyTheInjectedConflict) {
  constexpr int kWidth = 20;
  constexpr int kHeight = 20;
  constexpr int kForklifts = 100;
  const WarehouseMap map = GridMap(kWidth, kHeight);
  std::mt19937 rng(20240601);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<int> cells(kWidth * kHeight);
    std::iota(cells.begin(), cells.end(), 0);
    std::shuffle(cells.begin(), cells.end(), rng);
    std::vector<bool> occupied(cells.size(), false);
    Plan plan;
    for (int i = 0; i < kForklifts; ++i) {
      const int cell = cells[static_cast<size_t>(i)];
      occupied[static_cast<size_t>(cell)] = true;
      plan.forklifts.push_back(
          Forklift(absl::StrCat("F", i), {Wp(Cell(cell % kWidth, cell / kWidth), 0, 0)}));
    }
    ASSERT_THAT(CheckPlan(map, Classic(), plan).problems, IsEmpty()) << "trial " << trial;

    // Forklift `mover` starts next to `parked` instead and drives onto it.
    const int parked = static_cast<int>(rng() % kForklifts);
    const int px = cells[static_cast<size_t>(parked)] % kWidth;
    const int py = cells[static_cast<size_t>(parked)] / kWidth;
    int from_x = -1;
    int from_y = -1;
    for (const auto& [dx, dy] : {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1},
                                std::pair{0, -1}}) {
      const int x = px + dx;
      const int y = py + dy;
      if (x < 0 || y < 0 || x >= kWidth || y >= kHeight) continue;
      if (occupied[static_cast<size_t>(y * kWidth + x)]) continue;
      from_x = x;
      from_y = y;
      break;
    }
    if (from_x < 0) continue;  // boxed in: no free neighbour
    const int mover = (parked + 1 + static_cast<int>(rng() % (kForklifts - 1))) % kForklifts;
    const double depart = 1.0 + static_cast<double>(rng() % 100);
    plan.forklifts[static_cast<size_t>(mover)].waypoints = {
        Wp(Cell(from_x, from_y), 0, depart), Wp(Cell(px, py), depart + 1, depart + 1)};

    EXPECT_THAT(CheckPlan(map, Classic(), plan).problems,
                ElementsAre(AllOf(ProblemIs(ProblemKind::kNodeOverlap, absl::StrCat("F", parked),
                                            absl::StrCat("F", mover), Cell(px, py)),
                                  Field(&Problem::start, DoubleEq(depart + 1)))))
        << "trial " << trial;
  }
}

// (kind, resource, first forklift id, second forklift id), ids sorted.
using ConflictKey = std::tuple<ProblemKind, std::string, std::string, std::string>;

ConflictKey KeyOf(ProblemKind kind, std::string resource, std::string a, std::string b) {
  if (b < a) std::swap(a, b);
  return {kind, std::move(resource), std::move(a), std::move(b)};
}

// The all-pairs reference: every hold of every forklift against every hold
// of every other forklift, straight from the plan format's definitions.
std::set<ConflictKey> AllPairsConflicts(const WarehouseMap& map, const MotionModel& motion,
                                        const Plan& plan) {
  struct RefHold {
    bool arc = false;
    std::string resource;
    long long lo = 0;
    long long hi = 0;
  };
  const auto ms = [](double seconds) { return std::llround(seconds * 1000.0); };
  const long long margin = ms(motion.safety_margin_seconds);
  const long long forever = std::numeric_limits<long long>::max() / 4;
  std::vector<std::vector<RefHold>> holds(plan.forklifts.size());
  for (size_t f = 0; f < plan.forklifts.size(); ++f) {
    if (plan.forklifts[f].failure) continue;
    const std::vector<Waypoint>& wps = plan.forklifts[f].waypoints;
    for (size_t k = 0; k < wps.size(); ++k) {
      const bool last = k + 1 == wps.size();
      holds[f].push_back(RefHold{false, wps[k].node, ms(wps[k].arrive),
                                 last ? forever : ms(wps[k].depart) + margin});
      if (last) continue;
      const map::Arc& arc =
          map.arc(*map.FindArc(*map.FindNode(wps[k].node), *map.FindNode(wps[k + 1].node)));
      holds[f].push_back(RefHold{true,
                                 absl::StrCat(map.node(arc.from).id, "--", map.node(arc.to).id),
                                 ms(wps[k].depart), ms(wps[k + 1].arrive) + margin});
    }
  }
  std::set<ConflictKey> conflicts;
  for (size_t i = 0; i < holds.size(); ++i) {
    for (size_t j = i + 1; j < holds.size(); ++j) {
      for (const RefHold& a : holds[i]) {
        for (const RefHold& b : holds[j]) {
          if (a.arc != b.arc || a.resource != b.resource) continue;
          const bool overlap =
              a.arc ? (a.lo < a.hi && b.lo < b.hi && a.lo < b.hi && b.lo < a.hi)
                    : (a.lo <= b.hi && b.lo <= a.hi);
          if (!overlap) continue;
          conflicts.insert(KeyOf(a.arc ? ProblemKind::kArcOverlap : ProblemKind::kNodeOverlap,
                                 a.resource, plan.forklifts[i].id, plan.forklifts[j].id));
        }
      }
    }
  }
  return conflicts;
}

TEST(ConflictCheckerTest, MatchesAllPairsReferenceOnRandomPlans) {
  const WarehouseMap line = LineMap(5);
  const WarehouseMap grid = GridMap(3, 3);
  std::mt19937 rng(7);
  const auto pick = [&rng](int lo, int hi) {
    return std::uniform_int_distribution<int>(lo, hi)(rng);
  };
  int conflicting_plans = 0;
  for (int iteration = 0; iteration < 200; ++iteration) {
    const WarehouseMap& map = iteration % 2 == 0 ? line : grid;
    MotionModel motion = Classic();
    motion.safety_margin_seconds = 0.5 * pick(0, 2);
    Plan plan;
    const int forklifts = pick(2, 5);
    for (int f = 0; f < forklifts; ++f) {
      ForkliftPlan forklift;
      forklift.id = absl::StrCat("F", f);
      if (pick(0, 9) == 0) forklift.failure = "unplannable";
      map::NodeIndex node(pick(0, map.num_nodes() - 1));
      double t = 0.5 * pick(0, 8);
      const int length = pick(1, 6);
      for (int k = 0; k < length; ++k) {
        const double depart = t + 0.5 * pick(0, 4);
        forklift.waypoints.push_back(Wp(map.node(node).id, t, depart));
        const std::vector<map::Move>& moves = map.moves_from(node);
        node = moves[static_cast<size_t>(pick(0, static_cast<int>(moves.size()) - 1))].to;
        t = depart + 0.5 * pick(0, 3);
      }
      plan.forklifts.push_back(std::move(forklift));
    }

    const CheckReport report = CheckPlan(map, motion, plan);
    std::set<ConflictKey> found;
    for (const Problem& p : report.problems) {
      if (p.kind != ProblemKind::kNodeOverlap && p.kind != ProblemKind::kArcOverlap) continue;
      found.insert(KeyOf(p.kind, p.resource, p.forklift, p.other_forklift));
    }
    const std::set<ConflictKey> expected = AllPairsConflicts(map, motion, plan);
    EXPECT_EQ(found, expected) << "iteration " << iteration;
    if (!expected.empty()) ++conflicting_plans;
  }
  // The generator must exercise both outcomes.
  EXPECT_GT(conflicting_plans, 20);
  EXPECT_LT(conflicting_plans, 180);
}

// The checker's speed is measured by `make bench` (docs/benchmarks.md), not
// here; this test checks that a fleet-sized plan is checked correctly.
TEST(ConflictCheckerTest, ChecksEightHundredForkliftsExactly) {
  constexpr int kForklifts = 800;
  constexpr int kWaypoints = 300;
  // Each forklift shuttles on its own lane a<i> -- b<i>.
  std::vector<NodeSpec> nodes;
  std::vector<ArcSpec> arcs;
  for (int i = 0; i < kForklifts; ++i) {
    nodes.push_back(NodeAt(absl::StrCat("a", i), 0.0, 2.0 * i));
    nodes.push_back(NodeAt(absl::StrCat("b", i), 1.0, 2.0 * i));
    arcs.push_back(Lane(absl::StrCat("a", i), absl::StrCat("b", i)));
  }
  const WarehouseMap map = MakeMap(std::move(nodes), std::move(arcs));
  Plan plan;
  for (int i = 0; i < kForklifts; ++i) {
    ForkliftPlan forklift;
    forklift.id = absl::StrCat("F", i);
    for (int k = 0; k < kWaypoints; ++k) {
      forklift.waypoints.push_back(Wp(absl::StrCat(k % 2 == 0 ? "a" : "b", i), k, k));
    }
    plan.forklifts.push_back(std::move(forklift));
  }
  // F0 parks at b0 from 299 s; the intruder parks there from 1000 s.
  plan.forklifts.push_back(Forklift("intruder", {Wp("b0", 1000, 1000)}));

  const CheckReport report = CheckPlan(map, Classic(), plan);

  EXPECT_THAT(report.problems,
              ElementsAre(ProblemIs(ProblemKind::kNodeOverlap, "F0", "intruder", "b0")));
  EXPECT_EQ(report.turns, kForklifts * (kWaypoints - 2));  // a U-turn at every inner waypoint
}

}  // namespace
}  // namespace forklane::check
