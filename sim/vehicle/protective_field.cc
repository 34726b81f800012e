#include "sim/vehicle/protective_field.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace forklane::sim {

absl::Status ProtectiveFieldConfig::Validate() const {
  auto bad = [](absl::string_view field, double value, absl::string_view range) {
    return absl::InvalidArgumentError(absl::StrCat("protective field: ", field, " must be ", range, ", got ", value));
  };
  if (!(clearance_m >= 0.0) || !std::isfinite(clearance_m)) return bad("clearance_m", clearance_m, ">= 0");
  if (!(side_margin_m >= 0.0) || !std::isfinite(side_margin_m)) return bad("side_margin_m", side_margin_m, ">= 0");
  if (!(range_m > 0.0) || !std::isfinite(range_m)) return bad("range_m", range_m, "> 0");
  if (!(max_extrapolation_s >= 0.0) || !std::isfinite(max_extrapolation_s)) {
    return bad("max_extrapolation_s", max_extrapolation_s, ">= 0");
  }
  if (forget_after <= 0) return bad("forget_after (ticks)", static_cast<double>(forget_after), "> 0");
  return absl::OkStatus();
}

double ProtectiveSpeedLimit(const Pose2D& pose, const Footprint& footprint, absl::Span<const OtherBody> others,
                            Ticks now, double decel_mps2, double reaction_s, const ProtectiveFieldConfig& config) {
  double limit = std::numeric_limits<double>::infinity();
  if (!config.enabled) return limit;
  const double c = std::cos(pose.theta);
  const double s = std::sin(pose.theta);
  for (const OtherBody& other : others) {
    const double age = std::clamp(TicksToSeconds(now - other.time), 0.0, config.max_extrapolation_s);
    const double run = std::max(0.0, other.speed_mps) * age;
    const double ox = other.pose.x + run * std::cos(other.pose.theta);
    const double oy = other.pose.y + run * std::sin(other.pose.theta);
    const double rx = ox - pose.x;
    const double ry = oy - pose.y;
    if (std::hypot(rx, ry) > config.range_m) continue;
    const double along = rx * c + ry * s;  // ahead of its centre, along its heading
    if (along <= 0.0) continue;            // behind or beside it: not in the way forward
    const double lateral = -rx * s + ry * c;
    // The other body's half extents along and across this one's heading
    // (of its bounding box in this one's frame).
    const double dc = std::abs(std::cos(other.pose.theta - pose.theta));
    const double ds = std::abs(std::sin(other.pose.theta - pose.theta));
    const double half_along = 0.5 * (other.footprint.length_m * dc + other.footprint.width_m * ds);
    const double half_across = 0.5 * (other.footprint.length_m * ds + other.footprint.width_m * dc);
    if (std::abs(lateral) >= 0.5 * footprint.width_m + half_across + config.side_margin_m) continue;
    const double gap = along - half_along - 0.5 * footprint.length_m;  // its front to the other's near side
    const double room = gap - config.clearance_m;
    if (room <= 0.0) return 0.0;
    // v * reaction + v^2 / (2 a) = room, for the largest v >= 0.
    const double a = decel_mps2;
    const double t = std::max(0.0, reaction_s);
    const double v = -a * t + std::sqrt(a * a * t * t + 2.0 * a * room);
    limit = std::min(limit, v);
  }
  return limit;
}

}  // namespace forklane::sim
