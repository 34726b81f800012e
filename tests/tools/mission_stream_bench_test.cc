// mission_stream_bench and its driver (bench/mission_stream.py) as commands,
// on a small generated warehouse: both searches plan every mission, no
// planned mission is shorter than its turn-free lower bound, the figures
// agree with the samples they are made of, the picture is written, and a bad
// flag is refused with a message naming it.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "tests/testing/process.h"

namespace forklane {
namespace {

using ::forklane::testing::CommandResult;
using ::forklane::testing::RunCommand;
using ::testing::HasSubstr;

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string TempDir() {
  const auto dir = std::filesystem::temp_directory_path() / "forklane_mission_stream_bench_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

TEST(MissionStreamBenchTest, BothSearchesPlanEveryMissionAndTheFiguresAgree) {
  const std::string dir = TempDir();
  const CommandResult run = RunCommand(absl::StrCat(FL_PYTHON, " ", FL_SOURCE_DIR, "/bench/mission_stream.py --bench ",
                                                    FL_BENCH_BINARY, " --out ", dir, " --sizes 30 --missions 40"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const nlohmann::json results = nlohmann::json::parse(ReadFile(dir + "/results.json"), nullptr, false);
  ASSERT_FALSE(results.is_discarded());
  ASSERT_EQ(results["runs"].size(), 2u);
  for (const nlohmann::json& r : results["runs"]) {
    SCOPED_TRACE(r["legs_in_turn"].dump());
    EXPECT_EQ(r["forklifts"], 30);
    EXPECT_EQ(r["missions"], 40);
    ASSERT_EQ(r["samples"].size(), 40u);
    double worst = 0.0;
    for (const nlohmann::json& s : r["samples"]) {
      const double wall_ms = s[1];
      const double mission_s = s[5];
      const double lower_bound_s = s[6];
      worst = std::max(worst, wall_ms);
      if (mission_s >= 0) {
        EXPECT_GE(mission_s + 1e-6, lower_bound_s) << s.dump();
      }
    }
    EXPECT_DOUBLE_EQ(r["plan_ms_max"].get<double>(), worst);
    EXPECT_LE(r["plan_ms_p50"].get<double>(), r["plan_ms_p99"].get<double>());
  }
  EXPECT_NE(results["runs"][0]["legs_in_turn"], results["runs"][1]["legs_in_turn"]);
  const std::string svg = ReadFile(dir + "/results.svg");
  EXPECT_THAT(svg, HasSubstr("<svg"));
  EXPECT_THAT(svg, HasSubstr("whole mission: p50"));
  EXPECT_THAT(svg, HasSubstr("legs in turn: p50"));
  EXPECT_THAT(ReadFile(dir + "/results.md"), HasSubstr("| 30 | legs in turn | 40 |"));
  std::filesystem::remove_all(dir);
}

TEST(MissionStreamBenchTest, BadFlagsAreRefusedByName) {
  const CommandResult no_map = RunCommand(absl::StrCat(FL_BENCH_BINARY, " --missions 5"));
  EXPECT_EQ(no_map.exit_code, 1);
  EXPECT_THAT(no_map.output, HasSubstr("--map and --tasks are required"));
  const CommandResult zero = RunCommand(absl::StrCat(FL_BENCH_BINARY, " --map m.json --tasks t.json --missions 0"));
  EXPECT_EQ(zero.exit_code, 1);
  EXPECT_THAT(zero.output, HasSubstr("--missions must be > 0"));
  const CommandResult mode = RunCommand(absl::StrCat(FL_BENCH_BINARY, " --map m.json --tasks t.json --mode shortest"));
  EXPECT_EQ(mode.exit_code, 1);
  EXPECT_THAT(mode.output, HasSubstr("--mode: 'shortest'"));
}

}  // namespace
}  // namespace forklane
