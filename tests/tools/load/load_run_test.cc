// A short real load run: a generated warehouse of 50 forklifts, its services
// started by `forklane-warehouse --external_forklifts`, and forklane-load
// playing every forklift for 20 wall seconds while it submits orders. The
// tool's counts must equal the services' own metrics over the run, and
// nothing may fail: no dropped stream, no false alert, no conflict between
// the executed trajectories, no refused order.
#include <filesystem>
#include <fstream>
#include <string>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "tests/testing/free_port.h"
#include "tests/testing/process.h"
#include "tests/testing/wait.h"

namespace forklane {
namespace {

using nlohmann::json;

TEST(LoadRunTest, FiftyForkliftsForTwentySecondsCountAsTheServicesDoAndNothingFails) {
  const std::string dir = absl::StrCat(FL_BINARY_DIR, "/load-run-test-", getpid());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const testing::CommandResult generated =
      testing::RunCommand(absl::StrCat("python3 ", FL_SOURCE_DIR, "/sim/scenarios/generate_warehouse.py --forklifts 50 "
                                       "--seed 3 --out ", dir, "/scenario"));
  ASSERT_EQ(generated.exit_code, 0) << generated.output;
  const int http_port = testing::FreePort();
  int grpc_port = testing::FreePort();
  while (grpc_port == http_port) grpc_port = testing::FreePort();
  testing::ChildProcess warehouse(
      {FL_WAREHOUSE_BINARY, "--map", dir + "/scenario/warehouse-n50-s3.json", "--scenario",
       dir + "/scenario/orders-n50-s3.json", "--external_forklifts", "--out_dir", dir + "/run", "--http_port",
       absl::StrCat(http_port), "--grpc_port", absl::StrCat(grpc_port), "--time_scale", "10", "--motion", "ideal",
       "--startup_timeout", "120", "--log_level", "warn"},
      dir + "/warehouse.log");
  ASSERT_TRUE(warehouse.started());
  ASSERT_TRUE(testing::WaitUntil([&] { return std::filesystem::exists(dir + "/run/warehouse.json") || warehouse.Exited(); },
                                 absl::Seconds(180)))
      << "the warehouse did not start; see " << dir << "/warehouse.log";
  ASSERT_TRUE(std::filesystem::exists(dir + "/run/warehouse.json")) << "see " << dir << "/warehouse.log";

  const testing::CommandResult load = testing::RunCommand(
      absl::StrCat(FL_LOAD_BINARY, " --warehouse ", dir, "/run/warehouse.json --duration_s 20 --orders_per_s 2 ",
                   "--report ", dir, "/report.json"));
  EXPECT_EQ(load.exit_code, 0) << load.output;
  std::ifstream in(dir + "/report.json");
  ASSERT_TRUE(in) << load.output;
  const json r = json::parse(in, nullptr, false);
  ASSERT_TRUE(r.is_object()) << load.output;
  for (const char* key : {"forklifts", "report_handling_p99_ms", "false_alerts", "dropped_streams", "conflicts",
                          "orders_submitted", "orders_done", "submit_p99_ms", "route_delivery_p99_ms",
                          "fault_to_route_p99_ms", "orders_per_hour", "services"}) {
    EXPECT_TRUE(r.contains(key)) << key;
  }
  EXPECT_TRUE(std::filesystem::exists(dir + "/report.svg"));
  EXPECT_EQ(r["forklifts"], 50);
  EXPECT_EQ(r["dropped_streams"], 0);
  EXPECT_EQ(r["false_alerts"], 0);
  EXPECT_EQ(r["conflicts"], 0);
  EXPECT_EQ(r["orders_refused"], 0);
  EXPECT_GE(r["orders_submitted"].get<double>(), 35);  // 40 due in 20 s
  EXPECT_GT(r["report_handling_count"].get<double>(), 0);
  EXPECT_GT(r["route_delivery_count"].get<double>(), 0);
  // The tool's counts are the services' counts.
  const json& s = r["services_counted"];
  EXPECT_EQ(r["orders_submitted"], s["allocation_orders_submitted"]);
  EXPECT_EQ(r["orders_submitted"], s["gateway_order_posts_200"]);
  EXPECT_EQ(r["reports_sent"], s["fleet_progress_reports"]);
  EXPECT_EQ(r["orders_done"], s["allocation_orders_completed"]);
  EXPECT_EQ(s["fleet_alerts"], 0);
  for (const char* service : {"routing", "allocation", "fleet-monitor", "gateway"}) {
    ASSERT_TRUE(r["services"].contains(service)) << service;
    EXPECT_GT(r["services"][service]["rss_mb_peak"].get<double>(), 0) << service;
  }
  EXPECT_EQ(warehouse.Stop(SIGTERM), 0);
  if (!HasFailure()) std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace forklane
