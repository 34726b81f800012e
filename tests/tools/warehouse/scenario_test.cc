// Scenario (task file) -> simulated forklifts and orders.
#include "tools/warehouse/scenario.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "core/map/map_json.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace forklane::warehouse {
namespace {

using ::forklane::testing::StatusIs;
using ::testing::HasSubstr;

const std::string kPaperMap = std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json";
const std::string kPaperOrders = std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-orders.json";

map::WarehouseMap PaperMap() {
  absl::StatusOr<map::WarehouseMap> loaded = map::LoadMapFile(kPaperMap);
  EXPECT_TRUE(loaded.ok()) << loaded.status();
  return *std::move(loaded);
}

TEST(ScenarioTest, ForkliftsKeepTheirStartNodeAndHeading) {
  const absl::StatusOr<Scenario> scenario = LoadScenario(kPaperOrders, PaperMap());
  ASSERT_TRUE(scenario.ok()) << scenario.status();
  ASSERT_EQ(scenario->forklifts.size(), 6u);
  EXPECT_EQ(scenario->forklifts[0].id, "F1");
  EXPECT_EQ(scenario->forklifts[0].node, "D1");
  EXPECT_EQ(scenario->forklifts[0].heading_deg, 0.0);
  EXPECT_EQ(scenario->forklifts[5].id, "F6");
  EXPECT_EQ(scenario->forklifts[5].node, "D6");
}

TEST(ScenarioTest, EveryTaskBecomesOneOrderInFileOrder) {
  const absl::StatusOr<Scenario> scenario = LoadScenario(kPaperOrders, PaperMap());
  ASSERT_TRUE(scenario.ok()) << scenario.status();
  ASSERT_EQ(scenario->orders.size(), 12u);
  EXPECT_EQ(scenario->orders[0].request_id, "paper-orders-F1-T1");
  EXPECT_EQ(scenario->orders[0].pickup_station, "D-05");
  EXPECT_EQ(scenario->orders[0].dropoff_station, "dock-2");
  EXPECT_EQ(scenario->orders[1].request_id, "paper-orders-F1-T2");
  EXPECT_EQ(scenario->orders[2].request_id, "paper-orders-F2-T1");
  EXPECT_EQ(scenario->orders[2].pickup_station, "A-03");
  EXPECT_EQ(scenario->orders[11].request_id, "paper-orders-F6-T2");
}

TEST(ScenarioTest, AbsentHeadingStaysAbsent) {
  plan::TaskFile file;
  file.forklifts.push_back({"F9", "n1", std::nullopt, 0.0, {{"T1", "A01", "P1"}}, std::nullopt});
  const Scenario scenario = ScenarioFromTaskFile(file, "runs/small.json");
  ASSERT_EQ(scenario.forklifts.size(), 1u);
  EXPECT_FALSE(scenario.forklifts[0].heading_deg.has_value());
  ASSERT_EQ(scenario.orders.size(), 1u);
  EXPECT_EQ(scenario.orders[0].request_id, "small-T1");
}

TEST(ScenarioTest, FileStemDropsDirectoriesAndTheLastExtension) {
  EXPECT_EQ(FileStem("sim/scenarios/paper-orders.json"), "paper-orders");
  EXPECT_EQ(FileStem("orders.v2.json"), "orders.v2");
  EXPECT_EQ(FileStem("plain"), "plain");
  EXPECT_EQ(FileStem("/tmp/.hidden"), ".hidden");
}

TEST(ScenarioTest, UnreadableFileIsNamed) {
  EXPECT_THAT(LoadScenario("/nonexistent/orders.json", PaperMap()),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("/nonexistent/orders.json")));
}

TEST(ScenarioTest, InvalidTaskIsNamedWithItsFile) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "forklane_warehouse_scenario_test.json").string();
  {
    std::ofstream out(path);
    out << R"({"forklifts": [{"id": "F1", "start": "D1", "tasks": [{"id": "T1", "pickup": "A-99", "dropoff": "dock-1"}]}]})";
  }
  EXPECT_THAT(LoadScenario(path, PaperMap()),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr(path + ": forklifts[0].tasks[0].pickup")));
  std::remove(path.c_str());
}

TEST(ScenarioTest, PaperFaultsScenarioCarriesItsFaults) {
  const absl::StatusOr<Scenario> scenario =
      LoadScenario(std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-faults.json", PaperMap());
  ASSERT_TRUE(scenario.ok()) << scenario.status();
  EXPECT_EQ(scenario->orders.size(), 12u);
  ASSERT_EQ(scenario->faults.size(), 3u);
  EXPECT_THAT(scenario->faults[0].fault_json, HasSubstr("FAULT_KIND_BLOCK_ARC"));
}

TEST(ScenarioTest, FaultThatIsNoFaultIsNamedWithItsFile) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "forklane_warehouse_fault_test.json").string();
  for (const auto& [fault, message] : std::vector<std::pair<std::string, std::string>>{
           {R"({"kind": "FAULT_KIND_BLOCK_ARC", "colour": "red"})", "faults[0].fault: "},
           {R"({"kind": "FAULT_KIND_FLOOD"})", "faults[0].fault: "},
           {R"({"forklift_id": "F1"})", "faults[0].fault: kind is required"}}) {
    {
      std::ofstream out(path);
      out << R"({"forklifts": [], "faults": [{"at_s": 5, "fault": )" << fault << "}]}";
    }
    EXPECT_THAT(LoadScenario(path, PaperMap()),
                StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr(path + ": " + message)))
        << fault;
  }
  std::remove(path.c_str());
}

}  // namespace
}  // namespace forklane::warehouse
