// forklanectl health against the real forklane-routing binary.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/free_port.h"

extern char** environ;

namespace {

struct Output {
  int exit_code = -1;
  std::string text;
};

Output Ctl(const std::string& args) {
  Output out;
  FILE* pipe = popen((std::string(FL_FORKLANECTL) + " " + args + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return out;
  char buf[512];
  while (fgets(buf, sizeof buf, pipe) != nullptr) out.text += buf;
  const int status = pclose(pipe);
  out.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

// Starts forklane-routing on a free port; stops it (SIGTERM) on destruction.
class RoutingProcess {
 public:
  RoutingProcess() : addr_(absl::StrCat("127.0.0.1:", forklane::testing::FreePort())) {
    std::vector<std::string> args = {FL_ROUTING_BINARY, "--map",
                                     std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json",
                                     "--listen", addr_, "--metrics_listen", "127.0.0.1:0",
                                     "--log_level", "warn"};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, argv[0], nullptr, nullptr, argv.data(), environ) != 0) pid_ = 0;
  }
  ~RoutingProcess() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      int status = 0;
      waitpid(pid_, &status, 0);
    }
  }
  const std::string& addr() const { return addr_; }
  bool started() const { return pid_ > 0; }

 private:
  std::string addr_;
  pid_t pid_ = 0;
};

TEST(ForklanectlTest, HealthIsServingOnceTheServerIsUp) {
  RoutingProcess routing;
  ASSERT_TRUE(routing.started());
  Output out;
  for (int attempt = 0; attempt < 50; ++attempt) {  // up to 5 s for the server to start
    out = Ctl("health --addr " + routing.addr());
    if (out.exit_code == 0) break;
    absl::SleepFor(absl::Milliseconds(100));
  }
  EXPECT_EQ(out.exit_code, 0) << out.text;
  EXPECT_THAT(out.text, ::testing::HasSubstr("SERVING"));
  const Output named = Ctl("health --addr " + routing.addr() + " --service forklane.routing.v1.Routing");
  EXPECT_EQ(named.exit_code, 0) << named.text;
  const Output unknown = Ctl("health --addr " + routing.addr() + " --service no.such.Service");
  EXPECT_EQ(unknown.exit_code, 1) << unknown.text;
  EXPECT_THAT(unknown.text, ::testing::HasSubstr("code 5"));  // NOT_FOUND
}

TEST(ForklanectlTest, NoServerIsAnError) {
  const Output out = Ctl(absl::StrCat("health --timeout 300ms --addr 127.0.0.1:", forklane::testing::FreePort()));
  EXPECT_EQ(out.exit_code, 1) << out.text;
  EXPECT_THAT(out.text, ::testing::HasSubstr("health check of 127.0.0.1:"));
}

TEST(ForklanectlTest, UnknownCommandIsAnError) {
  const Output out = Ctl("launch");
  EXPECT_EQ(out.exit_code, 1);
  EXPECT_THAT(out.text, ::testing::HasSubstr("unknown command 'launch'"));
  EXPECT_EQ(Ctl("--version").exit_code, 0);
  EXPECT_EQ(Ctl("--help").exit_code, 0);
}

}  // namespace
