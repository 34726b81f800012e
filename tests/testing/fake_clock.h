// A hand-driven warehouse clock for tests: time moves only when the test says.
// Safe to read from server threads while the test advances it.
#ifndef FORKLANE_TESTS_TESTING_FAKE_CLOCK_H_
#define FORKLANE_TESTS_TESTING_FAKE_CLOCK_H_

#include <atomic>

#include "core/common/time.h"
#include "core/fleet/clock.h"

namespace forklane::testing {

class FakeClock : public fleet::Clock {
 public:
  explicit FakeClock(Ticks start = 0) : now_(start) {}

  Ticks Now() const override { return now_.load(); }
  void Advance(Ticks delta) { now_ += delta; }
  void AdvanceSeconds(double seconds) { now_ += SecondsToTicks(seconds); }

 private:
  std::atomic<Ticks> now_;
};

}  // namespace forklane::testing

#endif  // FORKLANE_TESTS_TESTING_FAKE_CLOCK_H_
