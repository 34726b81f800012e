// The warehouse clock of a service process: warehouse seconds elapse `scale`
// times faster than wall seconds, counted from the wall-clock instant `epoch`
// (Unix seconds). Processes given the same epoch and scale share one
// warehouse clock (to within the hosts' clock agreement); epoch 0 means "the
// start of this process".
#ifndef FORKLANE_SERVICES_COMMON_WAREHOUSE_CLOCK_H_
#define FORKLANE_SERVICES_COMMON_WAREHOUSE_CLOCK_H_

#include "absl/status/statusor.h"
#include "core/fleet/clock.h"

namespace forklane::services {

// kInvalidArgument for a scale that is not finite and > 0, or an epoch in the
// future or negative.
absl::StatusOr<fleet::ScaledSystemClock> MakeWarehouseClock(double scale, double epoch_unix_s);

}  // namespace forklane::services

#endif  // FORKLANE_SERVICES_COMMON_WAREHOUSE_CLOCK_H_
