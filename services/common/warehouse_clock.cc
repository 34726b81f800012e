#include "services/common/warehouse_clock.h"

#include <chrono>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace forklane::services {

absl::StatusOr<fleet::ScaledSystemClock> MakeWarehouseClock(double scale, double epoch_unix_s) {
  auto wall = [] {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
        std::chrono::system_clock::now().time_since_epoch());
  };
  const double now_s = std::chrono::duration<double>(wall()).count();
  if (!std::isfinite(epoch_unix_s) || epoch_unix_s < 0 || epoch_unix_s > now_s + 1.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("clock epoch must be a Unix time in the past (or 0), got ", epoch_unix_s));
  }
  const double elapsed_s = epoch_unix_s == 0 ? 0.0 : now_s - epoch_unix_s;
  if (!std::isfinite(scale) || scale <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("time scale must be finite and > 0, got ", scale));
  }
  return fleet::ScaledSystemClock::Create(scale, SecondsToTicks(elapsed_s * scale), wall);
}

}  // namespace forklane::services
