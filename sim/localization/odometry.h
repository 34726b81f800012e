// -----------------------------------------------------------------------------
// File: odometry.h
// -----------------------------------------------------------------------------
//
// Noisy wheel odometry, the prediction input of the forklift's EKF
// (Vivaldini et al. 2010, section IV: auto-localization by EKF).
//
// Model: the odometry motion model of Thrun, Burgard and Fox, Probabilistic
// Robotics (2005), section 5.4, with its four coefficients alpha1..alpha4,
// applied to the arc increment (distance d, rotation r) of each step. The
// reading is the true increment plus independent zero-mean Gaussian noise
// whose variance grows linearly with the motion:
//     var(r) = alpha1 |r| + alpha2 |d|      (rotation from rotation, from distance)
//     var(d) = alpha3 |d| + alpha4 |r|      (distance from distance, from rotation)
// Unlike the book, which scales the standard deviation with the motion, the
// variance is proportional to it (a random walk per metre and per radian,
// as wheel slip accumulates): the noise gathered over a path then does not
// depend on how finely it is cut into steps. A standing forklift reads
// exactly zero.
//
// Deterministic: each Odometry owns a std::mt19937_64 seeded explicitly.
#ifndef FORKLANE_SIM_LOCALIZATION_ODOMETRY_H_
#define FORKLANE_SIM_LOCALIZATION_ODOMETRY_H_

#include <cstdint>
#include <random>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "sim/localization/kinematics.h"

namespace forklane::sim {

// Defaults: 2 cm (1 sigma) of distance error and 0.6 deg of heading drift
// per metre driven, 1.1 deg per radian turned, 1 cm per radian turned.
struct OdometryNoise {
  double alpha1 = 4e-4;  // rad^2 per rad turned
  double alpha2 = 1e-4;  // rad^2 per metre driven
  double alpha3 = 4e-4;  // m^2 per metre driven
  double alpha4 = 1e-4;  // m^2 per rad turned
  // kInvalidArgument naming the coefficient unless all are finite and >= 0.
  absl::Status Validate() const;
};

// The covariance of a reading of (distance, rotation) for the increment
// `motion` (diagonal: the two noises are independent).
Eigen::Matrix2d MotionCovariance(const Motion& motion, const OdometryNoise& noise);

class Odometry {
 public:
  // kInvalidArgument when the noise does not validate.
  static absl::StatusOr<Odometry> Create(const OdometryNoise& noise, uint64_t seed);

  // The reading for the true increment `truth`.
  Motion Measure(const Motion& truth);

  const OdometryNoise& noise() const { return noise_; }

 private:
  Odometry(const OdometryNoise& noise, uint64_t seed) : noise_(noise), rng_(seed) {}

  OdometryNoise noise_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace forklane::sim

#endif  // FORKLANE_SIM_LOCALIZATION_ODOMETRY_H_
