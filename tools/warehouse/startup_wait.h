// -----------------------------------------------------------------------------
// File: startup_wait.h
// -----------------------------------------------------------------------------
//
// How long forklane-warehouse waits for its fleet to connect. A fixed budget
// does not scale: connecting 200 forklift processes took 17.7 s of the 30 s
// --startup_timeout on this machine, and 1,000 would not make it. The wait
// here is a progress deadline: it fails only when `stall` (the
// --startup_timeout) passes without one more forklift connecting, so a fleet
// of any size has as long as it keeps connecting, and a stuck start still
// ends within `stall` of its last progress.
#ifndef FORKLANE_TOOLS_WAREHOUSE_STARTUP_WAIT_H_
#define FORKLANE_TOOLS_WAREHOUSE_STARTUP_WAIT_H_

#include "absl/time/time.h"

namespace forklane::warehouse {

class FleetConnectWait {
 public:
  // Waits for `expected` forklifts, from `start`.
  FleetConnectWait(int expected, absl::Duration stall, absl::Time start)
      : expected_(expected), stall_(stall), deadline_(start + stall) {}

  // `connected` forklifts are connected at `now`. More than ever before
  // moves the deadline to now + stall; fewer (one dropped) does not.
  void Observe(int connected, absl::Time now);

  // Every expected forklift connected (at one observation).
  bool done() const { return last_ >= expected_; }
  // Not done, and the deadline has passed.
  bool Expired(absl::Time now) const { return !done() && now >= deadline_; }
  absl::Time deadline() const { return deadline_; }
  // The most forklifts seen connected at once.
  int most() const { return most_; }

 private:
  const int expected_;
  const absl::Duration stall_;
  absl::Time deadline_;
  int last_ = 0;
  int most_ = 0;
};

}  // namespace forklane::warehouse

#endif  // FORKLANE_TOOLS_WAREHOUSE_STARTUP_WAIT_H_
