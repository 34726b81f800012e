// Child processes: logs, exit reports, process-group stops, log tails.
#include "tools/warehouse/process_supervisor.h"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"
#include "tests/testing/wait.h"

namespace forklane::warehouse {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::HasSubstr;

std::string TempLog(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          absl::StrCat("forklane_supervisor_test_", getpid(), "_", name, ".log"))
      .string();
}

ChildSpec Shell(const std::string& name, const std::string& script) {
  return ChildSpec{name, "/bin/sh", {"-c", script}, TempLog(name)};
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Waits (up to kWaitLimit) for ReapExited to report something.
std::vector<ChildExit> WaitForExits(ProcessSupervisor& supervisor) {
  std::vector<ChildExit> exits;
  ::forklane::testing::WaitUntil([&] {
    exits = supervisor.ReapExited();
    return !exits.empty();
  });
  return exits;
}

// Whether process `pid` is gone (or only a zombie no one reaped yet).
bool Gone(pid_t pid) {
  std::ifstream stat(absl::StrCat("/proc/", pid, "/stat"));
  std::string line;
  if (!std::getline(stat, line)) return true;
  const size_t paren = line.rfind(')');
  return paren != std::string::npos && paren + 2 < line.size() && line[paren + 2] == 'Z';
}

TEST(ProcessSupervisorTest, OutputGoesToTheLogAndTheExitIsReported) {
  ProcessSupervisor supervisor;
  ASSERT_THAT(supervisor.Start(Shell("talker", "echo out; echo err >&2; exit 3")), IsOk());
  const std::vector<ChildExit> exits = WaitForExits(supervisor);
  ASSERT_EQ(exits.size(), 1u);
  EXPECT_EQ(exits[0].name, "talker");
  EXPECT_EQ(exits[0].how, "exited with status 3");
  EXPECT_EQ(ReadFile(TempLog("talker")), "out\nerr\n");
  EXPECT_FALSE(supervisor.Running("talker"));
  std::remove(TempLog("talker").c_str());
}

TEST(ProcessSupervisorTest, MissingExecutableExitsWith127) {
  ProcessSupervisor supervisor;
  ASSERT_THAT(supervisor.Start({"ghost", "/nonexistent/forklane-ghost", {}, TempLog("ghost")}), IsOk());
  const std::vector<ChildExit> exits = WaitForExits(supervisor);
  ASSERT_EQ(exits.size(), 1u);
  EXPECT_EQ(exits[0].how, "exited with status 127");
  EXPECT_THAT(ReadFile(TempLog("ghost")), HasSubstr("cannot execute /nonexistent/forklane-ghost"));
  std::remove(TempLog("ghost").c_str());
}

TEST(ProcessSupervisorTest, UnwritableLogIsNamed) {
  ProcessSupervisor supervisor;
  EXPECT_THAT(supervisor.Start({"x", "/bin/true", {}, "/nonexistent/dir/x.log"}),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("/nonexistent/dir/x.log")));
}

TEST(ProcessSupervisorTest, StopAllEndsTheWholeProcessGroup) {
  ProcessSupervisor supervisor;
  // The shell starts a grandchild and reports its pid.
  ASSERT_THAT(supervisor.Start(Shell("parent", "sleep 30 & echo $!; wait")), IsOk());
  ASSERT_TRUE(supervisor.Running("parent"));
  std::string log;
  ::forklane::testing::WaitUntil([&] {
    log = ReadFile(TempLog("parent"));
    return log.find('\n') != std::string::npos;
  });
  int grandchild = 0;
  ASSERT_TRUE(absl::SimpleAtoi(absl::StripAsciiWhitespace(log), &grandchild)) << log;
  // SIGTERM ends the group at once: well before the grace would (60 s).
  const absl::Time start = absl::Now();
  supervisor.StopAll(absl::Seconds(60));
  EXPECT_LT(absl::Now() - start, absl::Seconds(30));
  EXPECT_FALSE(supervisor.Running("parent"));
  EXPECT_TRUE(::forklane::testing::WaitUntil([&] { return Gone(grandchild); }))
      << "grandchild " << grandchild << " survived";
  std::remove(TempLog("parent").c_str());
}

TEST(ProcessSupervisorTest, ChildIgnoringSigtermIsKilledAfterTheGrace) {
  ProcessSupervisor supervisor;
  ASSERT_THAT(supervisor.Start(Shell("stubborn", "trap '' TERM; echo trapped; while :; do sleep 0.05; done")),
              IsOk());
  // The shell says when its trap is in place.
  ASSERT_TRUE(::forklane::testing::WaitUntil([] { return ReadFile(TempLog("stubborn")) == "trapped\n"; }));
  const absl::Time start = absl::Now();
  supervisor.StopAll(absl::Milliseconds(300));
  EXPECT_GE(absl::Now() - start, absl::Milliseconds(300));  // it waited out the grace
  EXPECT_FALSE(supervisor.Running("stubborn"));
  std::remove(TempLog("stubborn").c_str());
}

TEST(ProcessSupervisorTest, WaitStatusesAreDescribed) {
  EXPECT_EQ(DescribeWaitStatus(2 << 8), "exited with status 2");
  EXPECT_THAT(DescribeWaitStatus(SIGKILL), HasSubstr("was killed by signal 9"));
}

TEST(ProcessSupervisorTest, LogTailKeepsTheLastLines) {
  const std::string path = TempLog("tail");
  {
    std::ofstream out(path);
    for (int i = 1; i <= 30; ++i) out << "line " << i << "\n";
  }
  EXPECT_EQ(LogTail(path, 3), "line 28\nline 29\nline 30");
  EXPECT_EQ(LogTail("/nonexistent/log", 3), "");
  std::remove(path.c_str());
}

// Blocks the launcher's signals and drops any pending one (SIGCHLD of
// children of earlier tests in this process).
void BlockAndDrainSignals() {
  BlockSignals();
  while (WaitForSignal(absl::ZeroDuration()) != 0) {
  }
}

TEST(ProcessSupervisorTest, WaitForSignalTimesOutWithoutOne) {
  BlockAndDrainSignals();
  const absl::Time start = absl::Now();
  EXPECT_EQ(WaitForSignal(absl::Milliseconds(50)), 0);
  EXPECT_GE(absl::Now() - start, absl::Milliseconds(40));
}

TEST(ProcessSupervisorTest, WaitForSignalReceivesATermination) {
  BlockAndDrainSignals();
  pthread_kill(pthread_self(), SIGTERM);
  EXPECT_EQ(WaitForSignal(absl::Seconds(5)), SIGTERM);
}

}  // namespace
}  // namespace forklane::warehouse
