// Every binary the project installs answers --help and --version with exit
// status 0 and names itself (the project's CLI convention). The list of
// binaries comes from the build (FL_BINARIES, ':'-separated), so a new one
// listed in tests/tools/CMakeLists.txt is checked too.
#include <string>
#include <vector>

#include "absl/strings/str_split.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/process.h"

namespace forklane::testing {
namespace {

using ::testing::HasSubstr;

std::vector<std::string> Binaries() { return absl::StrSplit(FL_BINARIES, ':', absl::SkipEmpty()); }

TEST(EveryBinaryTest, AnswersHelpAndVersionWithExitZero) {
  ASSERT_FALSE(Binaries().empty());
  for (const std::string& path : Binaries()) {
    const std::string name = path.substr(path.rfind('/') + 1);
    for (const char* flag : {"--help", "--version"}) {
      const CommandResult r = RunCommand("'" + path + "' " + flag);
      EXPECT_EQ(r.exit_code, 0) << name << " " << flag << ":\n" << r.output;
      EXPECT_THAT(r.output, HasSubstr(name)) << name << " " << flag;
    }
  }
}

}  // namespace
}  // namespace forklane::testing
