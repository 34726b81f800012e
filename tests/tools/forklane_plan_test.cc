// End-to-end tests of the offline planner binary: flags, exit statuses, the
// summary line, and the plan file it writes (re-checked here with the
// conflict checker).
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <regex>
#include <string>

#include "core/check/conflict_checker.h"
#include "core/map/map_json.h"
#include "core/plan/plan_json.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/process.h"

namespace forklane {
namespace {

using ::testing::HasSubstr;

using CliRun = ::forklane::testing::CommandResult;

CliRun Plan(const std::string& args) {
  return ::forklane::testing::RunCommand(std::string(FL_PLAN_BINARY) + " " + args);
}

std::map<std::string, std::string> Summary(const std::string& out) {
  std::map<std::string, std::string> fields;
  const std::regex kv(R"((\w+)=([^\s]+))");
  for (auto it = std::sregex_iterator(out.begin(), out.end(), kv); it != std::sregex_iterator(); ++it) {
    fields[(*it)[1]] = (*it)[2];
  }
  return fields;
}

std::string Src(const std::string& rel) { return std::string(FL_SOURCE_DIR) + "/" + rel; }
const std::string kPaper =
    "--map " + Src("sim/scenarios/paper-warehouse.json") + " --tasks " + Src("sim/scenarios/paper-orders.json");
const std::string kGrid = "--map " + Src("tests/testdata/movingai/random-32-32-20.map") + " --scen " +
                          Src("tests/testdata/movingai/random-32-32-20-random-1.scen");

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("forklane_plan_test_" + name)).string();
}

TEST(ForkliftPlanCliTest, HelpAndVersion) {
  const CliRun help = Plan("--help");
  EXPECT_EQ(help.exit_code, 0) << help.output;
  EXPECT_THAT(help.output, HasSubstr("--map"));
  EXPECT_THAT(help.output, HasSubstr("--scen"));
  const CliRun version = Plan("--version");
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_THAT(version.output, HasSubstr("forklane-plan 0."));
}

TEST(ForkliftPlanCliTest, MissingMapIsAnError) {
  const CliRun run = Plan("--tasks x.json");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.output, HasSubstr("--map is required"));
}

TEST(ForkliftPlanCliTest, UnknownModeIsNamed) {
  const CliRun run = Plan(kPaper + " --mode fastest");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.output, HasSubstr("unknown planner 'fastest'"));
}

TEST(ForkliftPlanCliTest, BadTurnRateIsNamed) {
  const CliRun run = Plan(kPaper + " --turn_rate fast");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.output, HasSubstr("--turn_rate"));
}

TEST(ForkliftPlanCliTest, NegativeSpeedIsNamed) {
  const CliRun run = Plan(kPaper + " --speed=-1");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.output, HasSubstr("max speed"));
}

TEST(ForkliftPlanCliTest, MissingMapFileNamesThePath) {
  const CliRun run = Plan("--map /nonexistent/w.json --tasks t.json");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.output, HasSubstr("/nonexistent/w.json"));
}

TEST(ForkliftPlanCliTest, TooManyAgentsIsAnError) {
  const CliRun run = Plan(kGrid + " --agents 5000");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.output, HasSubstr("has only 409 agents"));
}

TEST(ForkliftPlanCliTest, PaperScenarioDefaultModeIsCompleteAndConflictFree) {
  const std::string out = TempPath("paper.json");
  const CliRun run = Plan(kPaper + " --out " + out);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto s = Summary(run.output);
  EXPECT_EQ(s.at("forklifts"), "6");
  EXPECT_EQ(s.at("planned"), "6");
  EXPECT_EQ(s.at("conflicts"), "0");
  // Re-check the written file independently.
  auto warehouse = map::LoadMapFile(Src("sim/scenarios/paper-warehouse.json"));
  ASSERT_TRUE(warehouse.ok()) << warehouse.status();
  auto plan = plan::LoadPlanJson(out);
  ASSERT_TRUE(plan.ok()) << plan.status();
  EXPECT_EQ(plan->forklifts.size(), 6u);
  const check::CheckReport report = check::CheckPlan(*warehouse, map::MotionModel{}, *plan);
  EXPECT_TRUE(report.ok()) << (report.problems.empty() ? "" : report.problems.front().message);
  std::filesystem::remove(out);
}

TEST(ForkliftPlanCliTest, PaperScenarioShortestModeCollides) {
  const CliRun run = Plan(kPaper + " --mode shortest");
  EXPECT_EQ(run.exit_code, 3) << run.output;
  EXPECT_GT(std::stoi(Summary(run.output).at("conflicts")), 0);
}

TEST(ForkliftPlanCliTest, PaperScenarioManeuversModeTurnsLess) {
  const CliRun tw = Plan(kPaper + " --mode time-windows");
  const CliRun twm = Plan(kPaper);
  ASSERT_EQ(tw.exit_code, 0) << tw.output;
  ASSERT_EQ(twm.exit_code, 0) << twm.output;
  EXPECT_LT(std::stoi(Summary(twm.output).at("turns")), std::stoi(Summary(tw.output).at("turns")));
}

TEST(ForkliftPlanCliTest, GridScenarioIsClassicMapf) {
  const std::string out = TempPath("grid.json");
  // Flag names take hyphens as well as underscores (--turn-rate).
  const CliRun run = Plan(kGrid + " --agents 100 --turn-rate inf --out " + out);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto s = Summary(run.output);
  EXPECT_EQ(s.at("planned"), "100");
  EXPECT_EQ(s.at("conflicts"), "0");
  EXPECT_GE(std::stod(s.at("sum_of_costs")), std::stod(s.at("lower_bound")));
  auto plan = plan::LoadPlanJson(out);
  ASSERT_TRUE(plan.ok()) << plan.status();
  ASSERT_EQ(plan->forklifts.size(), 100u);
  // Scenario order, integer (discrete) times, agents end on their goal cells.
  EXPECT_EQ(plan->forklifts[0].id, "a0");
  EXPECT_EQ(plan->forklifts[99].id, "a99");
  // Agent 0 goes from its start cell to its goal cell (x = column, y = row),
  // as the scenario's first agent line says.
  FILE* scen = fopen(Src("tests/testdata/movingai/random-32-32-20-random-1.scen").c_str(), "r");
  ASSERT_NE(scen, nullptr);
  char header[64];
  ASSERT_NE(fgets(header, sizeof header, scen), nullptr);
  int bucket = 0, width = 0, height = 0, sx = 0, sy = 0, gx = 0, gy = 0;
  char map_name[256];
  ASSERT_EQ(fscanf(scen, "%d %255s %d %d %d %d %d %d", &bucket, map_name, &width, &height, &sx, &sy, &gx, &gy), 8);
  fclose(scen);
  EXPECT_DOUBLE_EQ(plan->forklifts[0].waypoints.front().x, sx);
  EXPECT_DOUBLE_EQ(plan->forklifts[0].waypoints.front().y, sy);
  EXPECT_DOUBLE_EQ(plan->forklifts[0].waypoints.back().x, gx);
  EXPECT_DOUBLE_EQ(plan->forklifts[0].waypoints.back().y, gy);
  for (const auto& f : plan->forklifts) {
    for (const auto& w : f.waypoints) {
      EXPECT_DOUBLE_EQ(w.arrive, static_cast<double>(static_cast<long>(w.arrive))) << f.id;
    }
  }
  std::filesystem::remove(out);
}

}  // namespace
}  // namespace forklane
