#include "core/common/cli.h"

#include <algorithm>
#include <iostream>

#include "absl/flags/internal/program_name.h"
#include "absl/flags/internal/usage.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/flags/usage_config.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "core/common/version.h"

namespace forklane::cli {

std::vector<std::string> ParseFlags(int argc, char** argv, const std::string& program,
                                    const std::string& usage, const std::string& flags_dir) {
  // Debian's Abseil is built with the Mutex deadlock detector on (a debug
  // aid that updates a lock graph on every contended lock: 2% of the fleet
  // monitor's CPU at 300 forklifts). Forklane's binaries are release builds;
  // the tests, which do not come through here, keep it.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  absl::SetProgramUsageMessage(usage);
  absl::FlagsUsageConfig config;
  config.version_string = [program] { return absl::StrCat(program, " ", Version(), "\n"); };
  config.normalize_filename = [](absl::string_view f) { return std::string(f); };
  absl::SetFlagsUsageConfig(config);
  absl::flags_internal::SetProgramInvocationName(program);

  std::vector<std::string> normalized(argv, argv + argc);
  for (size_t i = 1; i < normalized.size(); ++i) {
    std::string& arg = normalized[i];
    if (arg == "--") break;
    if (arg == "--help" || arg == "-help" || arg == "-h") {
      absl::flags_internal::FlagsHelp(std::cout, flags_dir,
                                      absl::flags_internal::HelpFormat::kHumanReadable,
                                      absl::ProgramUsageMessage());
      std::exit(0);
    }
    if (arg.size() > 2 && arg[0] == '-') {
      const size_t begin = arg[1] == '-' ? 2 : 1;
      const size_t end = std::min(arg.find('='), arg.size());
      std::replace(arg.begin() + static_cast<std::ptrdiff_t>(begin),
                   arg.begin() + static_cast<std::ptrdiff_t>(end), '-', '_');
    }
  }
  std::vector<char*> args;
  for (std::string& arg : normalized) args.push_back(arg.data());
  std::vector<char*> rest = absl::ParseCommandLine(static_cast<int>(args.size()), args.data());
  return std::vector<std::string>(rest.begin(), rest.end());
}

}  // namespace forklane::cli
