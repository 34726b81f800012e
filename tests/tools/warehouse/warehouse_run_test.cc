// The whole warehouse end to end: forklane-warehouse runs the paper's
// scenario with the real service binaries (built next to it) and must finish
// every order without a conflict between the executed trajectories.
// Select it with: ctest -R WarehouseRunTest
#include <filesystem>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/plan/plan_json.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/free_port.h"
#include "tests/testing/process.h"

namespace forklane {
namespace {

using ::testing::HasSubstr;

std::string Src(const std::string& rel) { return std::string(FL_SOURCE_DIR) + "/" + rel; }

TEST(WarehouseRunTest, PaperScenarioCompletes) {
  const std::string out =
      (std::filesystem::temp_directory_path() / absl::StrCat("forklane_warehouse_run_", getpid())).string();
  const ::forklane::testing::CommandResult run = ::forklane::testing::RunCommand(absl::StrCat(
      FL_WAREHOUSE_BINARY, " --map ", Src("sim/scenarios/paper-warehouse.json"), " --scenario ",
      Src("sim/scenarios/paper-orders.json"), " --exit_when_done --time_scale 50 --timeout 300 --out_dir ", out,
      " --http_port ", ::forklane::testing::FreePort(), " --grpc_port ", ::forklane::testing::FreePort(),
      " --log_level warn"));
  EXPECT_EQ(run.exit_code, 0) << run.output;
  EXPECT_THAT(run.output, HasSubstr("orders=12 submitted=12 done=12/12 failed=0 cancelled=0"));
  EXPECT_THAT(run.output, HasSubstr("conflicts=0"));
  const absl::StatusOr<plan::Plan> executed = plan::LoadPlanJson(out + "/executed-plan.json");
  ASSERT_TRUE(executed.ok()) << executed.status() << "\n" << run.output;
  EXPECT_EQ(executed->forklifts.size(), 6u);
  EXPECT_TRUE(std::filesystem::exists(out + "/executed-plan.svg"));
  if (run.exit_code == 0) std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace forklane
