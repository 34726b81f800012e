// forklanectl health against the real forklane-routing binary.
#include <signal.h>
#include <sys/wait.h>

#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/free_port.h"
#include "tests/testing/process.h"
#include "tests/testing/wait.h"


namespace {

using Output = ::forklane::testing::CommandResult;

Output Ctl(const std::string& args) {
  return ::forklane::testing::RunCommand(std::string(FL_FORKLANECTL) + " " + args);
}

// Starts forklane-routing on a free port; stops it (SIGTERM) on destruction.
class RoutingProcess {
 public:
  RoutingProcess()
      : addr_(absl::StrCat("127.0.0.1:", forklane::testing::FreePort())),
        process_({FL_ROUTING_BINARY, "--map", std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json",
                  "--listen", addr_, "--metrics_listen", "127.0.0.1:0", "--log_level", "warn"}) {}
  const std::string& addr() const { return addr_; }
  bool started() const { return process_.started(); }

 private:
  std::string addr_;
  forklane::testing::ChildProcess process_;
};

TEST(ForklanectlTest, HealthIsServingOnceTheServerIsUp) {
  RoutingProcess routing;
  ASSERT_TRUE(routing.started());
  Output out;
  forklane::testing::WaitUntil(  // for the server to start (slowly on a loaded machine)
      [&] {
        out = Ctl("health --addr " + routing.addr());
        return out.exit_code == 0;
      },
      forklane::testing::kWaitLimit, absl::Milliseconds(100));
  EXPECT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, ::testing::HasSubstr("SERVING"));
  const Output named = Ctl("health --addr " + routing.addr() + " --service forklane.routing.v1.Routing");
  EXPECT_EQ(named.exit_code, 0) << named.output;
  const Output unknown = Ctl("health --addr " + routing.addr() + " --service no.such.Service");
  EXPECT_EQ(unknown.exit_code, 1) << unknown.output;
  EXPECT_THAT(unknown.output, ::testing::HasSubstr("code 5"));  // NOT_FOUND
}

TEST(ForklanectlTest, NoServerIsAnError) {
  const Output out = Ctl(absl::StrCat("health --timeout 300ms --addr 127.0.0.1:", forklane::testing::FreePort()));
  EXPECT_EQ(out.exit_code, 1) << out.output;
  EXPECT_THAT(out.output, ::testing::HasSubstr("health check of 127.0.0.1:"));
}

TEST(ForklanectlTest, UnknownCommandIsAnError) {
  const Output out = Ctl("launch");
  EXPECT_EQ(out.exit_code, 1);
  EXPECT_THAT(out.output, ::testing::HasSubstr("unknown command 'launch'"));
  EXPECT_EQ(Ctl("--version").exit_code, 0);
  EXPECT_EQ(Ctl("--help").exit_code, 0);
}

}  // namespace
