// One spdlog logger per process, named after the service, with the project's
// pattern; the level comes from the --log_level flag.
#ifndef FORKLANE_SERVICES_COMMON_LOGGING_H_
#define FORKLANE_SERVICES_COMMON_LOGGING_H_

#include <string>

#include "absl/status/status.h"

namespace forklane::services {

// kInvalidArgument for an unknown level (trace, debug, info, warn, error,
// critical, off).
absl::Status InitLogging(const std::string& service, const std::string& level);

}  // namespace forklane::services

#endif  // FORKLANE_SERVICES_COMMON_LOGGING_H_
