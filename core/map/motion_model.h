// -----------------------------------------------------------------------------
// File: motion_model.h
// -----------------------------------------------------------------------------
//
// How fast a forklift moves, turns and handles pallets (Vivaldini et al. 2010,
// section IV: 1 m/s and 5 deg/s, so a 90-degree turn costs 18 s). Plain data
// shared by the planner and, independently, by the conflict checker.
#ifndef FORKLANE_CORE_MAP_MOTION_MODEL_H_
#define FORKLANE_CORE_MAP_MOTION_MODEL_H_

#include <cmath>
#include <limits>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"

namespace forklane::map {

struct MotionModel {
  double max_speed_mps = 1.0;     // > 0, finite
  double turn_rate_dps = 5.0;     // > 0; +infinity: turning takes no time
  double load_seconds = 20.0;     // >= 0: time at a loading station
  double unload_seconds = 20.0;   // >= 0: time at an unloading station
  // >= 0: a node or arc stays held this long after a forklift leaves it, so
  // the next forklift may enter only `safety_margin_seconds` later.
  double safety_margin_seconds = 0.0;

  // kInvalidArgument naming the bad field.
  absl::Status Validate() const {
    if (!(max_speed_mps > 0.0) || !std::isfinite(max_speed_mps)) {
      return absl::InvalidArgumentError(
          absl::StrCat("motion model: max speed must be a finite number > 0 m/s, got ",
                       max_speed_mps));
    }
    if (!(turn_rate_dps > 0.0)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "motion model: turn rate must be > 0 deg/s (or inf), got ", turn_rate_dps));
    }
    if (!(load_seconds >= 0.0) || !std::isfinite(load_seconds)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "motion model: load time must be a finite number >= 0 s, got ", load_seconds));
    }
    if (!(unload_seconds >= 0.0) || !std::isfinite(unload_seconds)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "motion model: unload time must be a finite number >= 0 s, got ", unload_seconds));
    }
    if (!(safety_margin_seconds >= 0.0) || !std::isfinite(safety_margin_seconds)) {
      return absl::InvalidArgumentError(
          absl::StrCat("motion model: safety margin must be a finite number >= 0 s, got ",
                       safety_margin_seconds));
    }
    return absl::OkStatus();
  }

  bool turns_are_free() const { return std::isinf(turn_rate_dps); }
};

// Parses a turn rate as given on a command line: a number > 0 (deg/s), or
// "inf" / "infinity" (turning takes no time). kInvalidArgument otherwise; the
// caller prefixes the message with the flag or field it came from.
inline absl::StatusOr<double> ParseTurnRate(absl::string_view text) {
  if (text == "inf" || text == "infinity") return std::numeric_limits<double>::infinity();
  double v = 0.0;
  if (!absl::SimpleAtod(text, &v) || !(v > 0.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("expected a turn rate > 0 (deg/s) or 'inf', got '", text, "'"));
  }
  return v;
}

}  // namespace forklane::map

#endif  // FORKLANE_CORE_MAP_MOTION_MODEL_H_
