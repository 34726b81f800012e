// -----------------------------------------------------------------------------
// File: simulated_forklift.h
// -----------------------------------------------------------------------------
//
// Test harness for the localization stack: one forklift whose true state
// follows the kinematics, read by noisy odometry and the reflector sensor,
// tracked by the EKF (predict with every odometry reading, update with every
// measurement), plus plain dead reckoning for comparison. Everything is
// seeded, so a run is reproducible.
#ifndef FORKLANE_TESTS_SIM_LOCALIZATION_SIMULATED_FORKLIFT_H_
#define FORKLANE_TESTS_SIM_LOCALIZATION_SIMULATED_FORKLIFT_H_

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <utility>
#include <vector>

#include "Eigen/Core"
#include "absl/status/statusor.h"
#include "gtest/gtest.h"
#include "sim/localization/ekf.h"
#include "sim/localization/kinematics.h"
#include "sim/localization/landmark_sensor.h"
#include "sim/localization/odometry.h"

namespace forklane::testing {

// The value, or aborts the test program: the harness's inputs are the
// test's own constants, so an error is a bug in the test.
template <typename T>
T OrDie(absl::StatusOr<T> value) {
  if (!value.ok()) {
    std::fprintf(stderr, "%s\n", value.status().ToString().c_str());
    std::abort();
  }
  return *std::move(value);
}

struct SimConfig {
  sim::ForkliftLimits limits;
  sim::OdometryNoise odometry;
  sim::SensorConfig sensor;
  double dt = 0.1;  // seconds per step; the sensor reads once per step
};

class SimulatedForklift {
 public:
  // The true state starts at `truth`, the estimate at `guess` with
  // covariance `covariance`. Odometry and sensor draw from their own
  // generators, seeded from `seed`.
  SimulatedForklift(const sim::ForkliftState& truth, const sim::Pose2D& guess,
                    const Eigen::Matrix3d& covariance, std::vector<sim::Landmark> landmarks,
                    const SimConfig& config, uint64_t seed)
      : config_(config),
        kinematics_(OrDie(sim::Kinematics::Create(config.limits))),
        odometry_(OrDie(sim::Odometry::Create(config.odometry, 2 * seed + 1))),
        sensor_(
            OrDie(sim::LandmarkSensor::Create(std::move(landmarks), config.sensor, 2 * seed + 2))),
        ekf_(OrDie(sim::Ekf::Create(guess, covariance))),
        truth_(truth),
        dead_reckoning_(guess),
        measurement_covariance_(sim::MeasurementCovariance(config.sensor)) {}

  // One step of `dt` toward `command`; returns how many measurements the
  // EKF used.
  int Step(const sim::VelocityCommand& command) {
    const sim::StepResult moved = kinematics_.Step(truth_, command, config_.dt);
    truth_ = moved.state;
    const sim::Motion reading = odometry_.Measure(moved.motion);
    ekf_.Predict(reading, sim::MotionCovariance(reading, config_.odometry));
    dead_reckoning_ = sim::ApplyMotion(dead_reckoning_, reading);
    const std::vector<sim::RangeBearing> seen = sensor_.Measure(truth_.pose);
    for (const sim::RangeBearing& z : seen) {
      const sim::Landmark& l = sensor_.landmarks()[static_cast<size_t>(z.landmark)];
      const absl::Status s = ekf_.Update(z, l, measurement_covariance_);
      if (!s.ok()) ADD_FAILURE() << s;
    }
    return static_cast<int>(seen.size());
  }

  const sim::ForkliftState& truth() const { return truth_; }
  const sim::Ekf& ekf() const { return ekf_; }
  const sim::Pose2D& dead_reckoning() const { return dead_reckoning_; }
  const sim::Kinematics& kinematics() const { return kinematics_; }

 private:
  SimConfig config_;
  sim::Kinematics kinematics_;
  sim::Odometry odometry_;
  sim::LandmarkSensor sensor_;
  sim::Ekf ekf_;
  sim::ForkliftState truth_;
  sim::Pose2D dead_reckoning_;
  Eigen::Matrix2d measurement_covariance_;
};

// Position error of `estimate` against `truth`, metres.
inline double PositionError(const sim::Pose2D& estimate, const sim::Pose2D& truth) {
  return std::hypot(estimate.x - truth.x, estimate.y - truth.y);
}

}  // namespace forklane::testing

#endif  // FORKLANE_TESTS_SIM_LOCALIZATION_SIMULATED_FORKLIFT_H_
