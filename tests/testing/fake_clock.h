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

  // With RunOnEveryRead, every reading finds the clock `step` later than
  // the one before (work that takes long in warehouse time).
  Ticks Now() const override { return now_.fetch_add(step_.load()) + step_.load(); }
  void Advance(Ticks delta) { now_ += delta; }
  void AdvanceSeconds(double seconds) { now_ += SecondsToTicks(seconds); }
  void RunOnEveryRead(Ticks step) { step_ = step; }
  // The time now, without moving it.
  Ticks Peek() const { return now_.load(); }

 private:
  mutable std::atomic<Ticks> now_;
  std::atomic<Ticks> step_{0};
};

}  // namespace forklane::testing

#endif  // FORKLANE_TESTS_TESTING_FAKE_CLOCK_H_
