#include "core/fleet/clock.h"

#include <cmath>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace forklane::fleet {

std::chrono::nanoseconds ScaledSystemClock::SteadyNow() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::steady_clock::now().time_since_epoch());
}

absl::StatusOr<ScaledSystemClock> ScaledSystemClock::Create(double scale, Ticks origin,
                                                            WallSource wall) {
  if (!std::isfinite(scale) || scale <= 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("time scale must be finite and > 0, got ", scale));
  }
  if (!wall) return absl::InvalidArgumentError("time scale clock: no wall time source");
  return ScaledSystemClock(scale, origin, std::move(wall));
}

ScaledSystemClock::ScaledSystemClock(double scale, Ticks origin, WallSource wall)
    : scale_(scale), origin_(origin), wall_(std::move(wall)), wall_start_(wall_()) {}

Ticks ScaledSystemClock::Now() const {
  const auto elapsed_ns = static_cast<long double>((wall_() - wall_start_).count());
  constexpr long double kNanosPerTick = 1e9L / kTicksPerSecond;
  return origin_ + static_cast<Ticks>(std::llround(elapsed_ns * scale_ / kNanosPerTick));
}

}  // namespace forklane::fleet
