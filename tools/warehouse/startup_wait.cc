// The fleet's connect wait (see startup_wait.h).
#include "tools/warehouse/startup_wait.h"

namespace forklane::warehouse {

void FleetConnectWait::Observe(int connected, absl::Time now) {
  last_ = connected;
  if (connected > most_) {
    most_ = connected;
    deadline_ = now + stall_;
  }
}

}  // namespace forklane::warehouse
