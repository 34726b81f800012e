// -----------------------------------------------------------------------------
// File: time.h
// -----------------------------------------------------------------------------
//
// Warehouse time inside the core is an integer count of milliseconds ("ticks")
// from the warehouse clock's origin. Integer time makes the closed/open
// interval rules of the reservation table exact: no epsilon comparisons, and
// sums of durations never drift. Files and APIs speak seconds (double); the
// conversion happens only at the edges (SecondsToTicks / TicksToSeconds).
#ifndef FORKLANE_CORE_COMMON_TIME_H_
#define FORKLANE_CORE_COMMON_TIME_H_

#include <cmath>
#include <cstdint>
#include <limits>

namespace forklane {

using Ticks = int64_t;

inline constexpr Ticks kTicksPerSecond = 1000;
// "Forever": the end of a parked forklift's hold on its last node. Far enough
// from INT64_MAX that adding durations to it never overflows.
inline constexpr Ticks kForever = std::numeric_limits<int64_t>::max() / 4;

// Rounds up, so that a duration derived from physics is never shorter than the
// physics allows (a plan may be slower than the motion model, never faster).
inline Ticks DurationToTicksCeil(double seconds) {
  if (!std::isfinite(seconds)) return kForever;
  return static_cast<Ticks>(std::ceil(seconds * kTicksPerSecond - 1e-9));
}

// Nearest tick, for instants read from files.
inline Ticks SecondsToTicks(double seconds) {
  if (!std::isfinite(seconds) || seconds >= static_cast<double>(kForever) / kTicksPerSecond) {
    return kForever;
  }
  return static_cast<Ticks>(std::llround(seconds * kTicksPerSecond));
}

inline double TicksToSeconds(Ticks ticks) {
  return static_cast<double>(ticks) / kTicksPerSecond;
}

}  // namespace forklane

#endif  // FORKLANE_CORE_COMMON_TIME_H_
