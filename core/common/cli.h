// Command-line handling shared by every Forklane binary (absl flags):
//   * flag names take '-' for '_' (--turn-rate is --turn_rate);
//   * --help (or -h) prints the usage and this binary's own flags, exit 0;
//   * --version prints "<program> <version>", exit 0;
//   * a bad flag prints absl's message naming it, exit 1.
#ifndef FORKLANE_CORE_COMMON_CLI_H_
#define FORKLANE_CORE_COMMON_CLI_H_

#include <string>
#include <vector>

namespace forklane::cli {

// `flags_dir` selects the flags listed by --help: those defined in source
// files whose path contains it ("tools/plan", "services/routing").
// Returns the positional arguments (argv[0] first).
std::vector<std::string> ParseFlags(int argc, char** argv, const std::string& program,
                                    const std::string& usage, const std::string& flags_dir);

}  // namespace forklane::cli

#endif  // FORKLANE_CORE_COMMON_CLI_H_
