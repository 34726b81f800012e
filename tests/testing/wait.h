// Waiting in tests: poll a condition until it holds, up to a deadline that is
// generous on purpose. What takes milliseconds on an idle machine can take
// seconds on a CI machine busy with other builds, so a test never sleeps a
// fixed time and hopes, and never gives a condition only a few seconds; the
// long deadline costs time only when the test fails anyway.
#ifndef FORKLANE_TESTS_TESTING_WAIT_H_
#define FORKLANE_TESTS_TESTING_WAIT_H_

#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace forklane::testing {

// How long a test waits for anything: a server or a process to come up, an
// event to arrive, a state to be reached.
inline constexpr absl::Duration kWaitLimit = absl::Seconds(60);

// Calls `condition` until it returns true (then true), every `poll`, for up
// to `limit` (then false). It is called at least once, and once more after
// the deadline has passed, so a condition that became true during the last
// poll interval is not missed.
template <typename Condition>
bool WaitUntil(Condition&& condition, absl::Duration limit = kWaitLimit,
               absl::Duration poll = absl::Milliseconds(10)) {
  const absl::Time end = absl::Now() + limit;
  while (true) {
    const bool past = absl::Now() >= end;
    if (condition()) return true;
    if (past) return false;
    absl::SleepFor(poll);
  }
}

}  // namespace forklane::testing

#endif  // FORKLANE_TESTS_TESTING_WAIT_H_
