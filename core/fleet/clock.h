// -----------------------------------------------------------------------------
// File: clock.h
// -----------------------------------------------------------------------------
//
// The warehouse clock of the fleet monitor. Everything that needs "now" takes
// a Clock, so that tests drive time by hand (tests/testing/fake_clock.h) and
// the services run on a scaled wall clock: the design brief's shared
// warehouse clock, where a time scale of 20 makes one wall second twenty
// warehouse seconds (demos and tests run faster than real time with the same
// logic).
#ifndef FORKLANE_CORE_FLEET_CLOCK_H_
#define FORKLANE_CORE_FLEET_CLOCK_H_

#include <chrono>
#include <functional>

#include "absl/status/statusor.h"
#include "core/common/time.h"

namespace forklane::fleet {

class Clock {
 public:
  virtual ~Clock() = default;
  // Warehouse time, in ticks (ms). Never decreases.
  virtual Ticks Now() const = 0;
};

// Warehouse time = origin + scale * (wall time elapsed since construction).
class ScaledSystemClock : public Clock {
 public:
  // A monotonic wall time: nanoseconds since an arbitrary fixed instant.
  using WallSource = std::function<std::chrono::nanoseconds()>;

  // std::chrono::steady_clock, the default wall source.
  static std::chrono::nanoseconds SteadyNow();

  // Reads `wall` once now: this instant is warehouse time `origin`.
  // Errors: kInvalidArgument when `scale` is not finite and > 0.
  static absl::StatusOr<ScaledSystemClock> Create(double scale, Ticks origin = 0,
                                                  WallSource wall = SteadyNow);

  double scale() const { return scale_; }
  // Rounded to the nearest tick.
  Ticks Now() const override;

 private:
  ScaledSystemClock(double scale, Ticks origin, WallSource wall);

  double scale_;
  Ticks origin_;
  WallSource wall_;
  std::chrono::nanoseconds wall_start_;
};

}  // namespace forklane::fleet

#endif  // FORKLANE_CORE_FLEET_CLOCK_H_
