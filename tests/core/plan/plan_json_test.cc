#include "core/plan/plan_json.h"

#include <fstream>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/common/json_reader.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace forklane::plan {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::Optional;

Waypoint At(std::string node, double x, double y, double arrive, double depart) {
  Waypoint w;
  w.node = std::move(node);
  w.x = x;
  w.y = y;
  w.arrive = arrive;
  w.depart = depart;
  return w;
}

Plan OneForklift(std::vector<Waypoint> waypoints) {
  Plan plan;
  plan.forklifts.push_back(ForkliftPlan{"F1", std::nullopt, std::move(waypoints), std::nullopt});
  return plan;
}

// Every field set at least once, with values that are exact at the written
// precision (times in ms, positions in um, wall time in us).
Plan FullPlan() {
  Plan plan;
  Waypoint load = At("a1", 5, 2.25, 31.5, 51.5);
  load.action = Action::kLoad;
  load.station = "A01";
  Waypoint unload = At("p1", 5, -2, 70.125, 90.125);
  unload.action = Action::kUnload;
  unload.station = "PLATFORM-1";
  plan.forklifts.push_back(ForkliftPlan{
      "F1", 90.0, {At("d1", -5, 0, 0, 18), At("hub", 0, 0, 23, 28), load, unload}, std::nullopt});
  plan.forklifts.push_back(ForkliftPlan{"F2", std::nullopt,
                                        {At("d2", -5, 2, 0, 0)},
                                        std::string("no route from 'd2' to station 'A02'")});
  plan.forklifts.push_back(ForkliftPlan{"F3", -45.5, {}, std::string("start node unknown")});
  plan.forklifts.push_back(ForkliftPlan{"F4", std::nullopt, {At("d3", -5, 4, 0, 0)}, std::nullopt, 42.5});
  plan.metrics = {70.125, 70.125, 3, 0.012345};
  return plan;
}

void ExpectWaypointsEqual(const Waypoint& actual, const Waypoint& expected) {
  EXPECT_EQ(actual.node, expected.node);
  EXPECT_EQ(actual.x, expected.x);
  EXPECT_EQ(actual.y, expected.y);
  EXPECT_EQ(actual.arrive, expected.arrive);
  EXPECT_EQ(actual.depart, expected.depart);
  EXPECT_EQ(actual.action, expected.action);
  EXPECT_EQ(actual.station, expected.station);
}

void ExpectPlansEqual(const Plan& actual, const Plan& expected) {
  ASSERT_EQ(actual.forklifts.size(), expected.forklifts.size());
  for (size_t i = 0; i < expected.forklifts.size(); ++i) {
    SCOPED_TRACE(absl::StrCat("forklift ", i));
    const ForkliftPlan& a = actual.forklifts[i];
    const ForkliftPlan& e = expected.forklifts[i];
    EXPECT_EQ(a.id, e.id);
    EXPECT_EQ(a.initial_heading_deg, e.initial_heading_deg);
    EXPECT_EQ(a.failure, e.failure);
    EXPECT_EQ(a.removed_at, e.removed_at);
    ASSERT_EQ(a.waypoints.size(), e.waypoints.size());
    for (size_t k = 0; k < e.waypoints.size(); ++k) {
      SCOPED_TRACE(absl::StrCat("waypoint ", k));
      ExpectWaypointsEqual(a.waypoints[k], e.waypoints[k]);
    }
  }
  EXPECT_EQ(actual.metrics.sum_of_costs, expected.metrics.sum_of_costs);
  EXPECT_EQ(actual.metrics.makespan, expected.metrics.makespan);
  EXPECT_EQ(actual.metrics.turns, expected.metrics.turns);
  EXPECT_EQ(actual.metrics.planning_seconds, expected.metrics.planning_seconds);
}

absl::StatusOr<Plan> Parse(absl::string_view text) { return ParsePlanJson(text, "plan.json"); }

// A valid plan whose one waypoint carries `fields` after the required ones.
std::string PlanWithWaypointFields(absl::string_view fields) {
  return absl::StrCat(R"({"forklifts": [{"id": "F1", "waypoints": [)",
                      R"({"node": "n1", "x": 0, "y": 0, "arrive": 0, "depart": 1)", fields,
                      "}]}]}");
}

// The first ```json block of docs/`doc`.
std::string DocumentedExample(absl::string_view doc) {
  const std::string path = absl::StrCat(FL_SOURCE_DIR, "/docs/", doc);
  absl::StatusOr<std::string> text = json::ReadFile(path);
  EXPECT_THAT(text, IsOk());
  if (!text.ok()) return "";
  const size_t begin = text->find("```json\n");
  const size_t end = text->find("```", begin + 8);
  EXPECT_NE(begin, std::string::npos) << path;
  EXPECT_NE(end, std::string::npos) << path;
  if (begin == std::string::npos || end == std::string::npos) return "";
  return text->substr(begin + 8, end - begin - 8);
}

TEST(PlanJsonTest, DocumentedExampleParses) {
  absl::StatusOr<Plan> plan = Parse(DocumentedExample("plan-format.md"));

  ASSERT_THAT(plan, IsOk());
  ASSERT_EQ(plan->forklifts.size(), 3u);
  ASSERT_EQ(plan->forklifts[0].waypoints.size(), 7u);
  EXPECT_EQ(plan->forklifts[0].waypoints[2].action, Action::kLoad);
  EXPECT_EQ(plan->forklifts[0].waypoints[4].station, "PLATFORM-1");
  EXPECT_TRUE(plan->forklifts[2].failure.has_value());
  EXPECT_EQ(plan->metrics.turns, 8);
}

TEST(PlanJsonTest, DocumentedExampleIsWhatPlanToJsonWrites) {
  const std::string example = DocumentedExample("plan-format.md");
  absl::StatusOr<Plan> plan = Parse(example);
  ASSERT_THAT(plan, IsOk());

  EXPECT_EQ(PlanToJson(*plan), example);
}

TEST(PlanJsonTest, RoundTripsEveryField) {
  const Plan plan = FullPlan();
  absl::StatusOr<Plan> parsed = Parse(PlanToJson(plan));

  ASSERT_THAT(parsed, IsOk());
  ExpectPlansEqual(*parsed, plan);
}

TEST(PlanJsonTest, RejectsRemovalBeforeTheLastArrival) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "removed_at": 4, "waypoints": [
                  {"node": "a", "x": 0, "y": 0, "arrive": 5, "depart": 5}]}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       AllOf(HasSubstr("forklifts[0].removed_at"), HasSubstr("before the arrival"))));
}

TEST(PlanJsonTest, WritesIntegralNumbersAsIntegers) {
  const std::string json = PlanToJson(OneForklift({At("n12", 3.0, 4.0, 0.0, 18.0)}));

  EXPECT_THAT(json, HasSubstr(R"("x": 3,)"));
  EXPECT_THAT(json, HasSubstr(R"("arrive": 0,)"));
  EXPECT_THAT(json, HasSubstr(R"("depart": 18)"));
  EXPECT_THAT(json, Not(HasSubstr("18.0")));
}

TEST(PlanJsonTest, WritesTimesRoundedToTheMillisecond) {
  const std::string json = PlanToJson(OneForklift({At("n1", 0, 0, 18.5, 1.41421356 + 18.5)}));

  EXPECT_THAT(json, HasSubstr(R"("arrive": 18.5,)"));
  EXPECT_THAT(json, HasSubstr(R"("depart": 19.914)"));
}

TEST(PlanJsonTest, WritesPositionsRoundedToSixDecimals) {
  const std::string json = PlanToJson(OneForklift({At("n1", 0.12345678, -2.5, 0, 0)}));

  EXPECT_THAT(json, HasSubstr(R"("x": 0.123457,)"));
  EXPECT_THAT(json, HasSubstr(R"("y": -2.5,)"));
}

TEST(PlanJsonTest, WritesFieldsInDocumentedOrder) {
  const std::string json = PlanToJson(OneForklift({At("n1", 1, 2, 3, 4)}));

  EXPECT_THAT(json, HasSubstr(R"({"node": "n1", "x": 1, "y": 2, "arrive": 3, "depart": 4})"));
  EXPECT_LT(json.find("\"forklifts\""), json.find("\"metrics\""));
}

TEST(PlanJsonTest, WritesActionAndStation) {
  Waypoint w = At("a1", 0, 0, 0, 20);
  w.action = Action::kLoad;
  w.station = "A01";
  const std::string json = PlanToJson(OneForklift({w}));

  EXPECT_THAT(json, HasSubstr(R"("depart": 20, "action": "load", "station": "A01"})"));
}

TEST(PlanJsonTest, RoundTripsIdsThatNeedEscaping) {
  const std::string id = "F\"1\\\n\t\x01 Gabelstapler-\xc3\xbc";
  Plan plan = OneForklift({At(id, 0, 0, 0, 0)});
  plan.forklifts[0].id = id;
  absl::StatusOr<Plan> parsed = Parse(PlanToJson(plan));

  ASSERT_THAT(parsed, IsOk());
  EXPECT_EQ(parsed->forklifts[0].id, id);
  EXPECT_EQ(parsed->forklifts[0].waypoints[0].node, id);
}

TEST(PlanJsonTest, ReplacesInvalidUtf8InsteadOfFailing) {
  Plan plan = OneForklift({});
  plan.forklifts[0].id = "F\xff";
  absl::StatusOr<Plan> parsed = Parse(PlanToJson(plan));

  ASSERT_THAT(parsed, IsOk());
  EXPECT_EQ(parsed->forklifts[0].id, "F\xef\xbf\xbd");  // U+FFFD
}

TEST(PlanJsonTest, WritesEmptyPlan) {
  absl::StatusOr<Plan> parsed = Parse(PlanToJson(Plan()));

  ASSERT_THAT(parsed, IsOk());
  EXPECT_TRUE(parsed->forklifts.empty());
}

TEST(PlanJsonTest, WritesNegativeNumbersWithoutNegativeZero) {
  const std::string json = PlanToJson(OneForklift({At("n1", -0.0000001, -1.25, 0, 0)}));

  EXPECT_THAT(json, HasSubstr(R"("x": 0, "y": -1.25,)"));
}

TEST(PlanJsonTest, OmitsActionAndStationWhenThereIsNone) {
  const std::string json = PlanToJson(OneForklift({At("n1", 0, 0, 0, 0)}));

  EXPECT_THAT(json, Not(HasSubstr("\"action\"")));
  EXPECT_THAT(json, Not(HasSubstr("\"station\"")));
}

TEST(PlanJsonTest, OmitsAbsentHeadingAndFailure) {
  const std::string json = PlanToJson(OneForklift({At("n1", 0, 0, 0, 0)}));

  EXPECT_THAT(json, Not(HasSubstr("initial_heading_deg")));
  EXPECT_THAT(json, Not(HasSubstr("failure")));
}

TEST(PlanJsonTest, WritesMetrics) {
  Plan plan = OneForklift({At("n1", 0, 0, 0, 0)});
  plan.metrics = {42.5, 19, 7, 0.25};
  const std::string json = PlanToJson(plan);

  EXPECT_THAT(json, HasSubstr(R"("metrics": {
    "sum_of_costs": 42.5,
    "makespan": 19,
    "turns": 7,
    "planning_seconds": 0.25
  })"));
}

// Speed is measured by benchmarks, not here: this checks a fleet-sized plan is
// written whole.
TEST(PlanJsonTest, SerializesBigPlanWhole) {
  Plan plan;
  for (int f = 0; f < 800; ++f) {
    ForkliftPlan forklift{absl::StrCat("F", f), 0.0, {}, std::nullopt};
    for (int k = 0; k < 300; ++k) {
      forklift.waypoints.push_back(At(absl::StrCat("n", f, "_", k), k * 1.5, f * 0.25,
                                      k * 2.001, k * 2.001 + 1));
    }
    plan.forklifts.push_back(std::move(forklift));
  }
  const std::string json = PlanToJson(plan);

  EXPECT_THAT(json, HasSubstr(R"("node": "n799_299")"));
  size_t waypoints = 0;
  for (size_t at = json.find("\"node\""); at != std::string::npos; at = json.find("\"node\"", at + 1)) {
    ++waypoints;
  }
  EXPECT_EQ(waypoints, 800u * 300u);
}

TEST(PlanJsonTest, ParsesPlanWithoutMetrics) {
  absl::StatusOr<Plan> plan = Parse(R"({"forklifts": [{"id": "F1", "waypoints": [
      {"node": "n12", "x": 3.0, "y": 4.0, "arrive": 0.0, "depart": 18.0},
      {"node": "n13", "x": 4.0, "y": 4.0, "arrive": 19.0, "depart": 19.0}]}]})");

  ASSERT_THAT(plan, IsOk());
  ASSERT_EQ(plan->forklifts.size(), 1u);
  ASSERT_EQ(plan->forklifts[0].waypoints.size(), 2u);
  EXPECT_EQ(plan->forklifts[0].waypoints[1].node, "n13");
  EXPECT_EQ(plan->forklifts[0].waypoints[1].arrive, 19.0);
  EXPECT_EQ(plan->metrics.turns, 0);
  EXPECT_EQ(plan->metrics.makespan, 0.0);
}

TEST(PlanJsonTest, ParsesLoadAction) {
  absl::StatusOr<Plan> plan =
      Parse(PlanWithWaypointFields(R"(, "action": "load", "station": "A01")"));

  ASSERT_THAT(plan, IsOk());
  EXPECT_EQ(plan->forklifts[0].waypoints[0].action, Action::kLoad);
  EXPECT_EQ(plan->forklifts[0].waypoints[0].station, "A01");
}

TEST(PlanJsonTest, ParsesInitialHeadingAndFailure) {
  absl::StatusOr<Plan> plan = Parse(
      R"({"forklifts": [{"id": "F1", "initial_heading_deg": 90, "failure": "boxed in",
          "waypoints": []}]})");

  ASSERT_THAT(plan, IsOk());
  EXPECT_THAT(plan->forklifts[0].initial_heading_deg, Optional(90.0));
  EXPECT_THAT(plan->forklifts[0].failure, Optional(std::string("boxed in")));
}

TEST(PlanJsonTest, RejectsMalformedJsonWithLineAndColumn) {
  EXPECT_THAT(Parse("{\"forklifts\": [\n]]"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json:2:2: malformed JSON")));
}

TEST(PlanJsonTest, RejectsMissingForklifts) {
  EXPECT_THAT(Parse(R"({"metrics": {}})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: forklifts: missing")));
}

TEST(PlanJsonTest, RejectsUnknownTopLevelField) {
  EXPECT_THAT(Parse(R"({"forklifts": [], "robots": []})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: robots: unknown field")));
}

TEST(PlanJsonTest, RejectsUnknownForkliftField) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "waypoints": [], "speed": 1}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: forklifts[0].speed: unknown field")));
}

TEST(PlanJsonTest, RejectsUnknownWaypointField) {
  EXPECT_THAT(Parse(PlanWithWaypointFields(R"(, "heading": 90)")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: forklifts[0].waypoints[0].heading: unknown field")));
}

TEST(PlanJsonTest, RejectsMissingForkliftId) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"waypoints": []}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: forklifts[0].id: missing")));
}

TEST(PlanJsonTest, RejectsDuplicateForkliftId) {
  EXPECT_THAT(
      Parse(R"({"forklifts": [{"id": "F1", "waypoints": []}, {"id": "F1", "waypoints": []}]})"),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("plan.json: forklifts[1].id: duplicate forklift id 'F1' (also "
                         "forklifts[0])")));
}

TEST(PlanJsonTest, RejectsMissingWaypoints) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1"}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: forklifts[0].waypoints: missing")));
}

TEST(PlanJsonTest, RejectsMissingWaypointTime) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "waypoints": [
                  {"node": "n1", "x": 0, "y": 0, "arrive": 0}]}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: forklifts[0].waypoints[0].depart: missing")));
}

TEST(PlanJsonTest, RejectsIllTypedCoordinate) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "waypoints": [
                  {"node": "n1", "x": "0", "y": 0, "arrive": 0, "depart": 0}]}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: forklifts[0].waypoints[0].x: expected a number, got "
                                 "string")));
}

TEST(PlanJsonTest, RejectsDepartBeforeArrive) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "waypoints": [
                  {"node": "n1", "x": 0, "y": 0, "arrive": 5, "depart": 4.5}]}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: forklifts[0].waypoints[0].depart: departs at 4.5 s, "
                                 "before it arrives at 5 s")));
}

TEST(PlanJsonTest, RejectsArrivalBeforePreviousDeparture) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "waypoints": [
                  {"node": "n1", "x": 0, "y": 0, "arrive": 0, "depart": 10},
                  {"node": "n2", "x": 1, "y": 0, "arrive": 9, "depart": 12}]}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: forklifts[0].waypoints[1].arrive: arrives at 9 s, "
                                 "before the forklift departs from waypoints[0] at 10 s")));
}

TEST(PlanJsonTest, RejectsUnknownAction) {
  EXPECT_THAT(Parse(PlanWithWaypointFields(R"(, "action": "charge", "station": "C1")")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: forklifts[0].waypoints[0].action: unknown action "
                                 "'charge'")));
}

TEST(PlanJsonTest, RejectsActionWithoutStation) {
  EXPECT_THAT(Parse(PlanWithWaypointFields(R"(, "action": "unload")")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: forklifts[0].waypoints[0].station: missing: an "
                                 "\"unload\" waypoint must name the station it serves")));
}

TEST(PlanJsonTest, RejectsStationWithoutAction) {
  EXPECT_THAT(Parse(PlanWithWaypointFields(R"(, "station": "A01")")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: forklifts[0].waypoints[0].station: given without an "
                                 "action")));
}

TEST(PlanJsonTest, RejectsUnknownMetricsField) {
  EXPECT_THAT(Parse(R"({"forklifts": [], "metrics": {"sum_of_costs": 0, "makespan": 0,
                  "turns": 0, "planning_seconds": 0, "cost": 1}})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: metrics.cost: unknown field")));
}

TEST(PlanJsonTest, RejectsMissingMetricsField) {
  EXPECT_THAT(Parse(R"({"forklifts": [], "metrics": {"sum_of_costs": 0, "makespan": 0,
                  "turns": 0}})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: metrics.planning_seconds: missing")));
}

TEST(PlanJsonTest, RejectsNegativeMetric) {
  EXPECT_THAT(Parse(R"({"forklifts": [], "metrics": {"sum_of_costs": 0, "makespan": -1,
                  "turns": 0, "planning_seconds": 0}})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: metrics.makespan: must be >= 0, got -1")));
}

TEST(PlanJsonTest, RejectsFractionalTurns) {
  EXPECT_THAT(Parse(R"({"forklifts": [], "metrics": {"sum_of_costs": 0, "makespan": 0,
                  "turns": 2.5, "planning_seconds": 0}})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("plan.json: metrics.turns: must be a whole number, got 2.5")));
}

TEST(PlanJsonTest, LoadReportsUnreadableFileAsNotFound) {
  const std::string path = ::testing::TempDir() + "/no_such_plan.json";
  EXPECT_THAT(LoadPlanJson(path), StatusIs(absl::StatusCode::kNotFound, HasSubstr(path)));
}

TEST(PlanJsonTest, LoadReadsWhatPlanToJsonWrote) {
  const std::string path = ::testing::TempDir() + "/round_trip_plan.json";
  const Plan plan = FullPlan();
  std::ofstream(path) << PlanToJson(plan);
  absl::StatusOr<Plan> loaded = LoadPlanJson(path);

  ASSERT_THAT(loaded, IsOk());
  ExpectPlansEqual(*loaded, plan);
}

}  // namespace
}  // namespace forklane::plan
