#include "sim/localization/landmark_sensor.h"

#include <cmath>
#include <utility>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"

namespace forklane::sim {
namespace {

absl::Status Invalid(absl::string_view field, absl::string_view rule, double value) {
  return absl::InvalidArgumentError(
      absl::StrCat("sensor config: ", field, " must be ", rule, ", got ", value));
}

}  // namespace

absl::Status SensorConfig::Validate() const {
  if (!(max_range_m > 0.0) || !std::isfinite(max_range_m)) {
    return Invalid("max_range_m", "finite and > 0", max_range_m);
  }
  if (!(field_of_view_rad > 0.0) || !(field_of_view_rad <= 2.0 * kPi)) {
    return Invalid("field_of_view_rad", "in (0, 2 pi]", field_of_view_rad);
  }
  if (!(sigma_range_m >= 0.0) || !std::isfinite(sigma_range_m)) {
    return Invalid("sigma_range_m", "finite and >= 0", sigma_range_m);
  }
  if (!(sigma_bearing_rad >= 0.0) || !std::isfinite(sigma_bearing_rad)) {
    return Invalid("sigma_bearing_rad", "finite and >= 0", sigma_bearing_rad);
  }
  return absl::OkStatus();
}

RangeBearing ExpectedMeasurement(const Pose2D& pose, const Landmark& landmark) {
  const double dx = landmark.x - pose.x;
  const double dy = landmark.y - pose.y;
  return {-1, std::hypot(dx, dy), WrapAngle(std::atan2(dy, dx) - pose.theta)};
}

absl::StatusOr<LandmarkSensor> LandmarkSensor::Create(std::vector<Landmark> landmarks,
                                                      const SensorConfig& config, uint64_t seed) {
  if (absl::Status s = config.Validate(); !s.ok()) return s;
  absl::flat_hash_set<std::string> ids;
  for (size_t i = 0; i < landmarks.size(); ++i) {
    const Landmark& l = landmarks[i];
    const std::string where = absl::StrCat("landmarks[", i, "] '", l.id, "'");
    if (l.id.empty()) return absl::InvalidArgumentError(absl::StrCat(where, ": empty id"));
    if (!ids.insert(l.id).second) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": duplicate id"));
    }
    if (!std::isfinite(l.x) || !std::isfinite(l.y)) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": coordinates must be finite, got (", l.x, ", ", l.y, ")"));
    }
  }
  return LandmarkSensor(std::move(landmarks), config, seed);
}

std::vector<RangeBearing> LandmarkSensor::Measure(const Pose2D& truth) {
  std::vector<RangeBearing> out;
  for (size_t i = 0; i < landmarks_.size(); ++i) {
    const RangeBearing exact = ExpectedMeasurement(truth, landmarks_[i]);
    if (exact.range > config_.max_range_m) continue;
    if (std::abs(exact.bearing) > 0.5 * config_.field_of_view_rad) continue;
    const double range = exact.range + config_.sigma_range_m * normal_(rng_);
    const double bearing = WrapAngle(exact.bearing + config_.sigma_bearing_rad * normal_(rng_));
    out.push_back({static_cast<int>(i), range, bearing});
  }
  return out;
}

std::vector<Landmark> DefaultReflectors(const map::WarehouseMap& map) {
  std::vector<Landmark> out;
  for (const map::Node& node : map.nodes()) {
    if (node.kind != map::NodeKind::kIntersection && node.kind != map::NodeKind::kAisle) continue;
    out.push_back(
        {absl::StrCat("R-", node.id), node.x + kReflectorOffsetM, node.y + kReflectorOffsetM});
  }
  return out;
}

}  // namespace forklane::sim
