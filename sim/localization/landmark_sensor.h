// -----------------------------------------------------------------------------
// File: landmark_sensor.h
// -----------------------------------------------------------------------------
//
// The forklift's localization sensor (Vivaldini et al. 2010, section I: "based
// on sensor data and an environment map, each robotic forklift
// auto-localization subsystem updates its estimated position"): a rotating
// laser that measures range and bearing to point reflectors at known places.
// The reflectors are coded, so every measurement says which reflector it is
// (known data association).
//
// Model: a reflector is seen when its true range is at most `max_range_m` and
// its true bearing lies within +-field_of_view_rad / 2 of the heading; the
// measurement is the true (range, bearing) plus independent zero-mean
// Gaussian noise (sigma_range_m, sigma_bearing_rad), the bearing wrapped to
// [-pi, pi]. The scanner sits at the pose's reference point. Nothing occludes
// a reflector: the map carries no geometry of racks or walls yet.
//
// Deterministic: each LandmarkSensor owns a std::mt19937_64 seeded explicitly.
#ifndef FORKLANE_SIM_LOCALIZATION_LANDMARK_SENSOR_H_
#define FORKLANE_SIM_LOCALIZATION_LANDMARK_SENSOR_H_

#include <cstdint>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/map/warehouse_map.h"
#include "sim/localization/kinematics.h"

namespace forklane::sim {

// A reflector at a known position.
struct Landmark {
  std::string id;
  double x = 0.0;  // metres
  double y = 0.0;  // metres
};

// Defaults: a 270-degree reflector scanner reaching 20 m, 5 cm and 1 degree
// of noise (1 sigma).
struct SensorConfig {
  double max_range_m = 20.0;
  double field_of_view_rad = DegToRad(270.0);  // (0, 2 pi]
  double sigma_range_m = 0.05;
  double sigma_bearing_rad = DegToRad(1.0);
  // kInvalidArgument naming the field: range finite and > 0, field of view
  // in (0, 2 pi], sigmas finite and >= 0.
  absl::Status Validate() const;
};

struct RangeBearing {
  int landmark = -1;     // index into LandmarkSensor::landmarks()
  double range = 0.0;    // metres
  double bearing = 0.0;  // radians from the heading, counter-clockwise, in [-pi, pi]
};

// The noise-free measurement of `landmark` from `pose` (`landmark` field -1).
RangeBearing ExpectedMeasurement(const Pose2D& pose, const Landmark& landmark);

class LandmarkSensor {
 public:
  // kInvalidArgument when the config does not validate, or naming the first
  // landmark ("landmarks[3] 'R-W-03': ...") with an empty or duplicate id or
  // a non-finite coordinate.
  static absl::StatusOr<LandmarkSensor> Create(std::vector<Landmark> landmarks,
                                               const SensorConfig& config, uint64_t seed);

  // One noisy measurement of every landmark visible from the true pose, in
  // the order of landmarks().
  std::vector<RangeBearing> Measure(const Pose2D& truth);

  const std::vector<Landmark>& landmarks() const { return landmarks_; }
  const SensorConfig& config() const { return config_; }

 private:
  LandmarkSensor(std::vector<Landmark> landmarks, const SensorConfig& config, uint64_t seed)
      : landmarks_(std::move(landmarks)), config_(config), rng_(seed) {}

  std::vector<Landmark> landmarks_;
  SensorConfig config_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

// Offset of a default reflector from its node, along +x and along +y.
inline constexpr double kReflectorOffsetM = 1.0;

// Reflectors for a map that has none (the map format does not carry them
// yet): one per node of kind intersection or aisle, id "R-<node id>", at
// (x + 1 m, y + 1 m). The diagonal offset keeps a reflector 1 m off the
// centre line of every lane along x or y through the node (clear of the
// default body's 0.6 m half-width) and 1.41 m from the node (clear of the
// 1.17 m radius the default body sweeps turning on the spot there).
std::vector<Landmark> DefaultReflectors(const map::WarehouseMap& map);

}  // namespace forklane::sim

#endif  // FORKLANE_SIM_LOCALIZATION_LANDMARK_SENSOR_H_
