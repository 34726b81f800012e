// -----------------------------------------------------------------------------
// File: ekf.h
// -----------------------------------------------------------------------------
//
// The forklift's auto-localization (Vivaldini et al. 2010, sections I and IV:
// "applies the Extended Kalman Filter (EKF) algorithm for the
// auto-localization for each robotic forklift"): an EKF over the pose
// (x, y, theta), in the form of Thrun, Burgard and Fox, Probabilistic
// Robotics (2005), tables 3.3 and 7.2, with odometry as the control.
//
//   Predict(u, M):  mu  <- g(mu, u)                 (ApplyMotion: the arc of u)
//                   P   <- G P G^T + V M V^T        (G = dg/dmu, V = dg/du)
//   Update(z, l, R): S  = H P H^T + R,  K = P H^T S^-1   (H = dh/dmu at mu)
//                   mu  <- mu + K (z - h(mu, l)),   bearing innovation wrapped
//                   P   <- (I - K H) P (I - K H)^T + K R K^T   (Joseph form)
// Both steps end by symmetrizing P, so it stays symmetric positive definite
// in floating point. The heading is kept in [-pi, pi]. Units: metres and
// radians.
#ifndef FORKLANE_SIM_LOCALIZATION_EKF_H_
#define FORKLANE_SIM_LOCALIZATION_EKF_H_

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "sim/localization/kinematics.h"
#include "sim/localization/landmark_sensor.h"

namespace forklane::sim {

// The Jacobians of the motion g(pose, motion) = ApplyMotion(pose, motion).
struct MotionJacobians {
  Eigen::Matrix3d wrt_pose;                // G: d(x', y', theta') / d(x, y, theta)
  Eigen::Matrix<double, 3, 2> wrt_motion;  // V: d(x', y', theta') / d(distance, rotation)
};
MotionJacobians MotionJacobiansAt(const Pose2D& pose, const Motion& motion);

// H: d(range, bearing) / d(x, y, theta) of ExpectedMeasurement(pose, landmark).
// Undefined (division by zero) when the landmark is at the pose.
Eigen::Matrix<double, 2, 3> MeasurementJacobian(const Pose2D& pose, const Landmark& landmark);

// diag(sigma_range^2, sigma_bearing^2): the covariance of one measurement.
Eigen::Matrix2d MeasurementCovariance(const SensorConfig& config);

class Ekf {
 public:
  // kInvalidArgument unless the mean is finite and the covariance finite,
  // symmetric and positive definite.
  static absl::StatusOr<Ekf> Create(const Pose2D& mean, const Eigen::Matrix3d& covariance);

  // Moves the estimate by an odometry reading whose (distance, rotation)
  // covariance is `odometry_covariance` (e.g. MotionCovariance).
  void Predict(const Motion& odometry, const Eigen::Matrix2d& odometry_covariance);

  // Corrects the estimate with a range-bearing measurement of `landmark`
  // (its `landmark` index is not used: the caller resolved it). Errors,
  // leaving the estimate unchanged, kInvalidArgument naming the landmark:
  // the landmark is within 1 mm of the estimated position (bearing
  // undefined), or the innovation covariance is not positive definite.
  absl::Status Update(const RangeBearing& measurement, const Landmark& landmark,
                      const Eigen::Matrix2d& measurement_covariance);

  Pose2D mean() const { return {mean_(0), mean_(1), mean_(2)}; }
  const Eigen::Matrix3d& covariance() const { return covariance_; }

  // The normalized estimation error squared e^T P^-1 e of the estimate
  // against the true pose (heading error wrapped): chi-square with 3 degrees
  // of freedom when the filter is consistent.
  double Nees(const Pose2D& truth) const;

 private:
  Ekf(const Eigen::Vector3d& mean, const Eigen::Matrix3d& covariance)
      : mean_(mean), covariance_(covariance) {}

  Eigen::Vector3d mean_;        // (x, y, theta)
  Eigen::Matrix3d covariance_;  // of (x, y, theta)
};

}  // namespace forklane::sim

#endif  // FORKLANE_SIM_LOCALIZATION_EKF_H_
