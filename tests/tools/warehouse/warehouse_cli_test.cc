// forklane-warehouse as a command: flags, bad inputs, taken ports, and
// failed starts, which must stop every child it started. The services are
// stood in for by shell scripts in a scratch --bin_dir (one that never
// serves, one that exits at once), so these tests need no working service.
#include <signal.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/match.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_replace.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/free_port.h"
#include "tests/testing/process.h"
#include "tests/testing/wait.h"

namespace forklane {
namespace {

using ::testing::HasSubstr;
using ::testing::IsEmpty;
using CliRun = ::forklane::testing::CommandResult;

const char* const kBinaries[] = {"forklane-routing", "forklane-allocation", "forklane-fleet-monitor",
                                 "forklane-gateway", "forklane-forklift"};
constexpr char kNeverServes[] = "#!/bin/sh\n# stands in for a service that never serves\nwhile :; do sleep 0.1; done\n";

std::string Src(const std::string& rel) { return std::string(FL_SOURCE_DIR) + "/" + rel; }
const std::string kPaper = "--map " + Src("sim/scenarios/paper-warehouse.json") + " --scenario " +
                           Src("sim/scenarios/paper-orders.json");

// A fresh scratch directory, removed with the object.
class ScratchDir {
 public:
  ScratchDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "forklane_warehouse_cli_XXXXXX").string();
    path_ = mkdtemp(pattern.data()) != nullptr ? pattern : "";
  }
  ~ScratchDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// A --bin_dir of scripts named like the real binaries: each never serves,
// unless `scripts` gives it another body.
class FakeBinDir {
 public:
  explicit FakeBinDir(const std::map<std::string, std::string>& scripts = {}) {
    std::filesystem::create_directories(path());
    for (const char* name : kBinaries) {
      const std::string file = path() + "/" + name;
      const auto it = scripts.find(name);
      std::ofstream(file) << (it == scripts.end() ? kNeverServes : it->second);
      chmod(file.c_str(), 0755);
    }
  }
  std::string path() const { return scratch_.path() + "/bin"; }
  // What every child's command line holds (argv[0]), and the launcher's does not.
  std::string marker() const { return path() + "/forklane-"; }

 private:
  ScratchDir scratch_;
};

// "pid: command line" of every process whose command line contains `marker`.
std::vector<std::string> ProcessesMentioning(const std::string& marker) {
  std::vector<std::string> found;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string pid = entry.path().filename().string();
    if (pid.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(entry.path() / "cmdline");
    std::string cmdline((std::istreambuf_iterator<char>(in)), {});
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    if (cmdline.find(marker) != std::string::npos) found.push_back(pid + ": " + cmdline);
  }
  return found;
}

// Runs forklane-warehouse with `args`, gateway ports free and a scratch out_dir.
class WarehouseCliTest : public ::testing::Test {
 protected:
  CliRun Warehouse(const std::string& args) {
    return ::forklane::testing::RunCommand(absl::StrCat(FL_WAREHOUSE_BINARY, " --out_dir ", out_.path(),
                                                        " --http_port ", ::forklane::testing::FreePort(),
                                                        " --grpc_port ", ::forklane::testing::FreePort(), " ",
                                                        args));
  }
  ScratchDir out_;
};

TEST_F(WarehouseCliTest, HelpExitsZeroAndListsTheFlags) {
  const CliRun help = Warehouse("--help");
  EXPECT_EQ(help.exit_code, 0) << help.output;
  EXPECT_THAT(help.output, HasSubstr("--scenario"));
  EXPECT_THAT(help.output, HasSubstr("--exit_when_done"));
  EXPECT_THAT(help.output, HasSubstr("--http_port"));
}

TEST_F(WarehouseCliTest, VersionExitsZero) {
  const CliRun version = Warehouse("--version");
  EXPECT_EQ(version.exit_code, 0) << version.output;
  EXPECT_THAT(version.output, HasSubstr("forklane-warehouse 0."));
}

TEST_F(WarehouseCliTest, MissingScenarioFlagIsBadUsage) {
  const CliRun run = Warehouse("--map " + Src("sim/scenarios/paper-warehouse.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.output, HasSubstr("--scenario is required"));
}

TEST_F(WarehouseCliTest, UnreadableMapIsNamed) {
  const CliRun run = Warehouse("--map /nonexistent/warehouse-map.json --scenario " + Src("sim/scenarios/paper-orders.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.output, HasSubstr("/nonexistent/warehouse-map.json: cannot open file"));
}

TEST_F(WarehouseCliTest, InvalidScenarioIsNamedWithTheItem) {
  const std::string scenario = out_.path() + "/bad-orders.json";
  std::ofstream(scenario) << R"({"forklifts": [{"id": "F1", "start": "NOWHERE"}]})";
  const CliRun run = Warehouse("--map " + Src("sim/scenarios/paper-warehouse.json") + " --scenario " + scenario);
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.output, HasSubstr(scenario + ": forklifts[0].start: node 'NOWHERE'"));
}

TEST_F(WarehouseCliTest, MissingBinaryIsNamed) {
  ScratchDir empty;
  const CliRun run = Warehouse(kPaper + " --bin_dir " + empty.path());
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.output, HasSubstr(empty.path() + "/forklane-forklift: no such executable"));
}

TEST_F(WarehouseCliTest, TakenHttpPortIsNamedAndNothingIsStarted) {
  const FakeBinDir bin;
  const int taken = ::forklane::testing::FreePort();
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(taken));
  ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ASSERT_EQ(listen(fd, 1), 0);
  // The later --http_port wins over the one Warehouse() puts first.
  const CliRun run = Warehouse(absl::StrCat(kPaper, " --bin_dir ", bin.path(), " --http_port ", taken));
  close(fd);
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.output, HasSubstr(absl::StrCat("--http_port: 127.0.0.1:", taken, " is already in use")));
  EXPECT_THAT(ProcessesMentioning(bin.marker()), IsEmpty());
}

TEST_F(WarehouseCliTest, ServiceThatExitsIsReportedAndTheRestStopped) {
  const FakeBinDir bin(std::map<std::string, std::string>{
      {"forklane-allocation", "#!/bin/sh\necho 'fake allocation: cannot open the database' >&2\nexit 4\n"}});
  const CliRun run = Warehouse(kPaper + " --bin_dir " + bin.path());
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.output, HasSubstr("allocation exited with status 4"));
  EXPECT_THAT(run.output, HasSubstr("fake allocation: cannot open the database"));
  EXPECT_THAT(ProcessesMentioning(bin.marker()), IsEmpty());
}

TEST_F(WarehouseCliTest, ServiceThatNeverServesTimesOutAndIsStopped) {
  const FakeBinDir bin;
  const CliRun run = Warehouse(kPaper + " --bin_dir " + bin.path() + " --startup_timeout 1");
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.output, HasSubstr("routing did not report SERVING within 1s"));
  EXPECT_THAT(run.output, HasSubstr("gateway did not report SERVING within 1s"));
  EXPECT_THAT(ProcessesMentioning(bin.marker()), IsEmpty());
}

TEST_F(WarehouseCliTest, ChildrenDieWithTheLauncher) {
  const FakeBinDir bin;
  ::forklane::testing::ChildProcess launcher(
      {FL_WAREHOUSE_BINARY, "--map", Src("sim/scenarios/paper-warehouse.json"), "--scenario",
       Src("sim/scenarios/paper-orders.json"), "--bin_dir", bin.path(), "--out_dir", out_.path(),
       "--http_port", absl::StrCat(::forklane::testing::FreePort()), "--grpc_port",
       absl::StrCat(::forklane::testing::FreePort()), "--startup_timeout", "60"});
  ASSERT_TRUE(launcher.started());
  // The four services, each counted once: a fake service's shell may show
  // twice for a moment while it forks its `sleep`.
  const auto services_up = [](const std::vector<std::string>& processes) {
    std::set<std::string> names;
    for (const std::string& p : processes) {
      for (const char* name : {"forklane-routing ", "forklane-allocation ", "forklane-fleet-monitor ",
                               "forklane-gateway "}) {
        if (absl::StrContains(p, name)) names.insert(name);
      }
    }
    return names.size();
  };
  // Four processes starting on a loaded machine: a generous deadline.
  std::vector<std::string> children;
  ::forklane::testing::WaitUntil([&] {
    children = ProcessesMentioning(bin.marker());
    return services_up(children) == 4;
  });
  ASSERT_EQ(services_up(children), 4u) << absl::StrJoin(children, "\n");
  launcher.Stop(SIGKILL);  // no chance to clean up: PR_SET_PDEATHSIG must do it
  ::forklane::testing::WaitUntil([&] {
    children = ProcessesMentioning(bin.marker());
    return children.empty();
  });
  EXPECT_THAT(children, IsEmpty());
}

// The launcher checks a run whole at its end, so its fleet monitor keeps
// every visit of the trajectories; for external forklifts (a load test, a
// site's vehicles) the monitor keeps its bounded default.
TEST_F(WarehouseCliTest, FleetMonitorKeepsEveryVisitOnlyWhenTheLauncherChecksTheRun) {
  for (const bool external : {false, true}) {
    const FakeBinDir bin;
    std::vector<std::string> args = {FL_WAREHOUSE_BINARY, "--map", Src("sim/scenarios/paper-warehouse.json"),
                                     "--scenario", Src("sim/scenarios/paper-orders.json"), "--bin_dir", bin.path(),
                                     "--out_dir", out_.path(), "--http_port",
                                     absl::StrCat(::forklane::testing::FreePort()), "--grpc_port",
                                     absl::StrCat(::forklane::testing::FreePort()), "--startup_timeout", "60"};
    if (external) args.push_back("--external_forklifts");
    ::forklane::testing::ChildProcess launcher(args);
    ASSERT_TRUE(launcher.started());
    std::string monitor;
    ::forklane::testing::WaitUntil([&] {
      for (const std::string& p : ProcessesMentioning(bin.marker())) {
        if (absl::StrContains(p, "forklane-fleet-monitor ")) monitor = p;
      }
      return !monitor.empty();
    });
    ASSERT_FALSE(monitor.empty()) << "external=" << external;
    if (external) {
      EXPECT_THAT(monitor, Not(HasSubstr("--trajectory_retention_s"))) << monitor;
    } else {
      EXPECT_THAT(monitor, HasSubstr("--trajectory_retention_s 0")) << monitor;
    }
    launcher.Stop(SIGTERM);
    ::forklane::testing::WaitUntil([&] { return ProcessesMentioning(bin.marker()).empty(); });
  }
}

}  // namespace
}  // namespace forklane
