#include "core/plan/task_file.h"

#include <fstream>
#include <string>
#include <utility>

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
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Optional;

map::ArcSpec TwoWay(std::string from, std::string to) {
  map::ArcSpec arc;
  arc.from = std::move(from);
  arc.to = std::move(to);
  return arc;
}

// A small warehouse in the spirit of the paper's Fig. 3: two depots, a
// charger, two shelves (loading) and a platform (unloading) around a hub.
map::WarehouseMap PaperWarehouse() {
  std::vector<map::NodeSpec> nodes = {
      {"hub", 0, 0, map::NodeKind::kIntersection}, {"d1", -5, 0, map::NodeKind::kDepot},
      {"d2", -5, 2, map::NodeKind::kDepot},        {"c1", -5, -2, map::NodeKind::kCharger},
      {"a1", 5, 2, map::NodeKind::kShelf},         {"a2", 5, 4, map::NodeKind::kShelf},
      {"p1", 5, -2, map::NodeKind::kUnloading},
  };
  std::vector<map::ArcSpec> arcs;
  for (const char* node : {"d1", "d2", "c1", "a1", "a2", "p1"}) arcs.push_back(TwoWay("hub", node));
  std::vector<map::StationSpec> stations = {
      {"DEPOT-1", "d1", map::StationKind::kDepot, 180.0},
      {"DEPOT-2", "d2", map::StationKind::kDepot, std::nullopt},
      {"CHARGER-1", "c1", map::StationKind::kCharger, std::nullopt},
      {"A01", "a1", map::StationKind::kLoading, 0.0},
      {"A02", "a2", map::StationKind::kLoading, 0.0},
      {"PLATFORM-1", "p1", map::StationKind::kUnloading, 270.0},
  };
  absl::StatusOr<map::WarehouseMap> map =
      map::WarehouseMap::Create("paper-warehouse", std::move(nodes), std::move(arcs),
                                std::move(stations));
  EXPECT_THAT(map, IsOk());
  return *std::move(map);
}

absl::StatusOr<TaskFile> Parse(absl::string_view text) {
  static const map::WarehouseMap* const kMap = new map::WarehouseMap(PaperWarehouse());
  return ParseTaskFile(text, "tasks.json", *kMap);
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

TEST(TaskFileTest, DocumentedExampleParses) {
  absl::StatusOr<TaskFile> file = Parse(DocumentedExample("task-format.md"));

  ASSERT_THAT(file, IsOk());
  ASSERT_EQ(file->forklifts.size(), 3u);
  EXPECT_EQ(file->forklifts[0].tasks.size(), 2u);
  EXPECT_EQ(file->forklifts[1].release, 12.5);
  EXPECT_THAT(file->forklifts[1].depot_station, Optional(std::string("CHARGER-1")));
  EXPECT_TRUE(file->forklifts[2].tasks.empty());
}

TEST(TaskFileTest, ParsesEveryField) {
  absl::StatusOr<TaskFile> file = Parse(R"({
    "forklifts": [
      {"id": "F1", "start": "d1", "heading_deg": 90, "release": 2.5, "depot": "DEPOT-1",
       "tasks": [{"id": "T1", "pickup": "A01", "dropoff": "PLATFORM-1"},
                 {"id": "T2", "pickup": "A02", "dropoff": "PLATFORM-1"}]}
    ]})");

  ASSERT_THAT(file, IsOk());
  ASSERT_EQ(file->forklifts.size(), 1u);
  const ForkliftTasks& f = file->forklifts[0];
  EXPECT_EQ(f.id, "F1");
  EXPECT_EQ(f.start_node, "d1");
  EXPECT_THAT(f.heading_deg, Optional(90.0));
  EXPECT_EQ(f.release, 2.5);
  EXPECT_THAT(f.depot_station, Optional(std::string("DEPOT-1")));
  ASSERT_EQ(f.tasks.size(), 2u);
  EXPECT_EQ(f.tasks[0].id, "T1");
  EXPECT_EQ(f.tasks[0].pickup_station, "A01");
  EXPECT_EQ(f.tasks[0].dropoff_station, "PLATFORM-1");
  EXPECT_EQ(f.tasks[1].id, "T2");
  EXPECT_EQ(f.tasks[1].pickup_station, "A02");
}

TEST(TaskFileTest, AppliesDefaultsForOptionalFields) {
  absl::StatusOr<TaskFile> file = Parse(R"({"forklifts": [{"id": "F1", "start": "hub"}]})");

  ASSERT_THAT(file, IsOk());
  ASSERT_EQ(file->forklifts.size(), 1u);
  const ForkliftTasks& f = file->forklifts[0];
  EXPECT_EQ(f.heading_deg, std::nullopt);
  EXPECT_EQ(f.release, 0.0);
  EXPECT_EQ(f.depot_station, std::nullopt);
  EXPECT_TRUE(f.tasks.empty());
}

TEST(TaskFileTest, KeepsForkliftOrder) {
  absl::StatusOr<TaskFile> file = Parse(R"({"forklifts": [
      {"id": "F2", "start": "d2"}, {"id": "F1", "start": "d1"}, {"id": "F3", "start": "c1"}]})");

  ASSERT_THAT(file, IsOk());
  std::vector<std::string> ids;
  for (const ForkliftTasks& f : file->forklifts) ids.push_back(f.id);
  EXPECT_THAT(ids, ElementsAre("F2", "F1", "F3"));
}

TEST(TaskFileTest, AcceptsEmptyForkliftList) {
  absl::StatusOr<TaskFile> file = Parse(R"({"forklifts": []})");

  ASSERT_THAT(file, IsOk());
  EXPECT_TRUE(file->forklifts.empty());
}

TEST(TaskFileTest, AcceptsChargerAsDepot) {
  absl::StatusOr<TaskFile> file =
      Parse(R"({"forklifts": [{"id": "F1", "start": "d1", "depot": "CHARGER-1"}]})");

  ASSERT_THAT(file, IsOk());
  EXPECT_THAT(file->forklifts[0].depot_station, Optional(std::string("CHARGER-1")));
}

TEST(TaskFileTest, KeepsTheFaultsSectionAsGiven) {
  const absl::StatusOr<TaskFile> file = Parse(R"({"forklifts": [], "faults": [
      {"at_s": 30, "fault": {"kind": "FAULT_KIND_STALL_FORKLIFT", "forklift_id": "F1", "duration_s": 9}},
      {"at_s": 0, "fault": {"kind": "FAULT_KIND_KILL_FORKLIFT", "forklift_id": "F2"}}]})");
  ASSERT_THAT(file, IsOk());
  ASSERT_EQ(file->faults.size(), 2u);
  EXPECT_DOUBLE_EQ(file->faults[0].at_s, 30.0);
  EXPECT_EQ(file->faults[0].fault_json,
            R"({"duration_s":9,"forklift_id":"F1","kind":"FAULT_KIND_STALL_FORKLIFT"})");
  EXPECT_DOUBLE_EQ(file->faults[1].at_s, 0.0);
}

TEST(TaskFileTest, RejectsABadFaultNamingIt) {
  EXPECT_THAT(Parse(R"({"forklifts": [], "faults": [{"at_s": -1, "fault": {}}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("faults[0].at_s: must be >= 0")));
  EXPECT_THAT(Parse(R"({"forklifts": [], "faults": [{"at_s": 1, "fault": 3}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("faults[0].fault: must be an object")));
  EXPECT_THAT(Parse(R"({"forklifts": [], "faults": [{"at_s": 1}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("faults[0].fault")));
  EXPECT_THAT(Parse(R"({"forklifts": [], "faults": [{"at": 1, "fault": {}}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("faults[0]")));
}

TEST(TaskFileTest, RejectsMalformedJsonWithLineAndColumn) {
  EXPECT_THAT(Parse("{\"forklifts\": [\n  {\"id\": \"F1\",, }]}"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json:2:15: malformed JSON")));
}

TEST(TaskFileTest, RejectsMissingForklifts) {
  EXPECT_THAT(Parse(R"({})"), StatusIs(absl::StatusCode::kInvalidArgument,
                                       HasSubstr("tasks.json: forklifts: missing")));
}

TEST(TaskFileTest, RejectsNonObjectTopLevel) {
  EXPECT_THAT(Parse(R"([])"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: top level: expected an object, got array")));
}

TEST(TaskFileTest, RejectsUnknownForkliftField) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "start": "d1", "tsks": []}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[0].tsks: unknown field")));
}

TEST(TaskFileTest, RejectsUnknownTaskField) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "start": "d1", "tasks": [
                  {"id": "T1", "pickup": "A01", "dropoff": "PLATFORM-1", "weight": 3}]}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[0].tasks[0].weight: unknown field")));
}

TEST(TaskFileTest, RejectsIllTypedRelease) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "start": "d1", "release": "soon"}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[0].release: expected a number, got "
                                 "string")));
}

TEST(TaskFileTest, RejectsMissingForkliftId) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"start": "d1"}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[0].id: missing")));
}

TEST(TaskFileTest, RejectsDuplicateForkliftId) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "start": "d1"}, {"id": "F1", "start": "d2"}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[1].id: duplicate forklift id 'F1' (also "
                                 "forklifts[0])")));
}

TEST(TaskFileTest, RejectsUnknownStartNode) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "start": "nowhere"}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[0].start: node 'nowhere' is not a node of "
                                 "map 'paper-warehouse'")));
}

TEST(TaskFileTest, RejectsSharedStartNode) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "start": "d1"}, {"id": "F2", "start": "d1"}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[1].start: node 'd1' is already the start "
                                 "of forklifts[0] 'F1'")));
}

TEST(TaskFileTest, RejectsNegativeRelease) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "start": "d1", "release": -1}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[0].release: must be >= 0 seconds, got "
                                 "-1")));
}

TEST(TaskFileTest, RejectsUnknownPickupStation) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "start": "d1"}, {"id": "F2", "start": "d2",
                  "tasks": [{"id": "T1", "pickup": "A99", "dropoff": "PLATFORM-1"}]}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[1].tasks[0].pickup: station 'A99' is not "
                                 "a station of map 'paper-warehouse'")));
}

TEST(TaskFileTest, RejectsUnloadingStationAsPickup) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "start": "d1",
                  "tasks": [{"id": "T1", "pickup": "PLATFORM-1", "dropoff": "PLATFORM-1"}]}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[0].tasks[0].pickup: station 'PLATFORM-1' "
                                 "is an unloading station, a pickup must be a loading station")));
}

TEST(TaskFileTest, RejectsLoadingStationAsDropoff) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "start": "d1",
                  "tasks": [{"id": "T1", "pickup": "A01", "dropoff": "A02"}]}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[0].tasks[0].dropoff: station 'A02' is a "
                                 "loading station, a dropoff must be an unloading station")));
}

TEST(TaskFileTest, RejectsUnknownDepot) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "start": "d1", "depot": "DEPOT-9"}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[0].depot: station 'DEPOT-9' is not a "
                                 "station of map 'paper-warehouse'")));
}

TEST(TaskFileTest, RejectsLoadingStationAsDepot) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "start": "d1", "depot": "A01"}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[0].depot: station 'A01' is a loading "
                                 "station, a depot must be a depot or charger station")));
}

TEST(TaskFileTest, RejectsDuplicateTaskIdAcrossForklifts) {
  EXPECT_THAT(Parse(R"({"forklifts": [
      {"id": "F1", "start": "d1",
       "tasks": [{"id": "T1", "pickup": "A01", "dropoff": "PLATFORM-1"}]},
      {"id": "F2", "start": "d2",
       "tasks": [{"id": "T1", "pickup": "A02", "dropoff": "PLATFORM-1"}]}
    ]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[1].tasks[0].id: duplicate task id 'T1' "
                                 "(also forklifts[0].tasks[0])")));
}

TEST(TaskFileTest, RejectsMissingTaskId) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "start": "d1",
                  "tasks": [{"pickup": "A01", "dropoff": "PLATFORM-1"}]}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[0].tasks[0].id: missing")));
}

TEST(TaskFileTest, RejectsNonObjectTask) {
  EXPECT_THAT(Parse(R"({"forklifts": [{"id": "F1", "start": "d1", "tasks": ["T1"]}]})"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("tasks.json: forklifts[0].tasks[0]: expected an object, got "
                                 "string")));
}

TEST(TaskFileTest, LoadReportsUnreadableFileAsNotFound) {
  const std::string path = ::testing::TempDir() + "/no_such_tasks.json";
  EXPECT_THAT(LoadTaskFile(path, PaperWarehouse()),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr(path)));
}

TEST(TaskFileTest, LoadNamesTheFileInErrors) {
  const std::string path = ::testing::TempDir() + "/bad_tasks.json";
  std::ofstream(path) << R"({"forklifts": [{"id": "F1", "start": "x9"}]})";
  EXPECT_THAT(LoadTaskFile(path, PaperWarehouse()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr(path + ": forklifts[0].start: node 'x9'")));
}

TEST(TaskFileTest, LoadReadsFile) {
  const std::string path = ::testing::TempDir() + "/good_tasks.json";
  std::ofstream(path) << R"({"forklifts": [{"id": "F1", "start": "d1",
      "tasks": [{"id": "T1", "pickup": "A01", "dropoff": "PLATFORM-1"}]}]})";
  absl::StatusOr<TaskFile> file = LoadTaskFile(path, PaperWarehouse());

  ASSERT_THAT(file, IsOk());
  ASSERT_EQ(file->forklifts.size(), 1u);
  ASSERT_EQ(file->forklifts[0].tasks.size(), 1u);
  EXPECT_EQ(file->forklifts[0].tasks[0].id, "T1");
}

}  // namespace
}  // namespace forklane::plan
