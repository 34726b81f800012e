#include "sim/localization/ekf.h"

#include <algorithm>
#include <cmath>

#include "Eigen/Cholesky"
#include "absl/strings/str_cat.h"

namespace forklane::sim {
namespace {

// Within this distance of the estimate a landmark's bearing is undefined.
constexpr double kMinLandmarkRangeM = 1e-3;

// sinc(u) = sin(u) / u and its derivative, with Taylor series near 0.
double Sinc(double u) {
  if (std::abs(u) < 1e-4) return 1.0 - u * u / 6.0;
  return std::sin(u) / u;
}
double SincDerivative(double u) {
  if (std::abs(u) < 1e-4) return -u / 3.0;
  return (u * std::cos(u) - std::sin(u)) / (u * u);
}

Eigen::Matrix3d Symmetrized(const Eigen::Matrix3d& m) { return 0.5 * (m + m.transpose()); }

}  // namespace

MotionJacobians MotionJacobiansAt(const Pose2D& pose, const Motion& motion) {
  // g: x' = x + d c cos(m), y' = y + d c sin(m), theta' = theta + r with
  // c = sinc(r / 2) and m = theta + r / 2 (ApplyMotion).
  const double d = motion.distance;
  const double half = 0.5 * motion.rotation;
  const double c = Sinc(half);
  const double dc = 0.5 * SincDerivative(half);  // dc / dr
  const double cm = std::cos(pose.theta + half);
  const double sm = std::sin(pose.theta + half);
  MotionJacobians j;
  j.wrt_pose << 1.0, 0.0, -d * c * sm,  //
      0.0, 1.0, d * c * cm,             //
      0.0, 0.0, 1.0;
  j.wrt_motion << c * cm, d * (dc * cm - 0.5 * c * sm),  //
      c * sm, d * (dc * sm + 0.5 * c * cm),              //
      0.0, 1.0;
  return j;
}

Eigen::Matrix<double, 2, 3> MeasurementJacobian(const Pose2D& pose, const Landmark& landmark) {
  const double dx = landmark.x - pose.x;
  const double dy = landmark.y - pose.y;
  const double q = dx * dx + dy * dy;
  const double r = std::sqrt(q);
  Eigen::Matrix<double, 2, 3> h;
  h << -dx / r, -dy / r, 0.0,  //
      dy / q, -dx / q, -1.0;
  return h;
}

Eigen::Matrix2d MeasurementCovariance(const SensorConfig& config) {
  Eigen::Matrix2d r = Eigen::Matrix2d::Zero();
  r(0, 0) = config.sigma_range_m * config.sigma_range_m;
  r(1, 1) = config.sigma_bearing_rad * config.sigma_bearing_rad;
  return r;
}

absl::StatusOr<Ekf> Ekf::Create(const Pose2D& mean, const Eigen::Matrix3d& covariance) {
  const Eigen::Vector3d mu(mean.x, mean.y, WrapAngle(mean.theta));
  if (!mu.allFinite()) {
    return absl::InvalidArgumentError(absl::StrCat("EKF initial mean must be finite, got (", mean.x,
                                                   ", ", mean.y, ", ", mean.theta, ")"));
  }
  const bool symmetric =
      covariance.allFinite() && (covariance - covariance.transpose()).cwiseAbs().maxCoeff() <=
                                    1e-12 * std::max(1.0, covariance.cwiseAbs().maxCoeff());
  if (!symmetric || Eigen::LLT<Eigen::Matrix3d>(covariance).info() != Eigen::Success) {
    return absl::InvalidArgumentError(
        "EKF initial covariance must be finite, symmetric and positive definite");
  }
  return Ekf(mu, Symmetrized(covariance));
}

void Ekf::Predict(const Motion& odometry, const Eigen::Matrix2d& odometry_covariance) {
  const Pose2D before = mean();
  const MotionJacobians j = MotionJacobiansAt(before, odometry);
  const Pose2D after = ApplyMotion(before, odometry);
  mean_ << after.x, after.y, after.theta;
  covariance_ = Symmetrized(j.wrt_pose * covariance_ * j.wrt_pose.transpose() +
                            j.wrt_motion * odometry_covariance * j.wrt_motion.transpose());
}

absl::Status Ekf::Update(const RangeBearing& measurement, const Landmark& landmark,
                         const Eigen::Matrix2d& measurement_covariance) {
  const Pose2D pose = mean();
  const RangeBearing expected = ExpectedMeasurement(pose, landmark);
  if (!(expected.range >= kMinLandmarkRangeM)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "landmark '", landmark.id, "' is at the estimated position: its bearing is undefined"));
  }
  const Eigen::Matrix<double, 2, 3> h = MeasurementJacobian(pose, landmark);
  const Eigen::Matrix2d s = h * covariance_ * h.transpose() + measurement_covariance;
  const Eigen::LLT<Eigen::Matrix2d> s_llt(s);
  if (s_llt.info() != Eigen::Success) {
    return absl::InvalidArgumentError(absl::StrCat(
        "landmark '", landmark.id, "': innovation covariance is not positive definite"));
  }
  // K = P H^T S^-1 = (S^-1 H P)^T, P and S being symmetric.
  const Eigen::Matrix<double, 3, 2> k = s_llt.solve(h * covariance_).transpose();
  const Eigen::Vector2d innovation(measurement.range - expected.range,
                                   WrapAngle(measurement.bearing - expected.bearing));
  mean_ += k * innovation;
  mean_(2) = WrapAngle(mean_(2));
  const Eigen::Matrix3d i_kh = Eigen::Matrix3d::Identity() - k * h;
  covariance_ = Symmetrized(i_kh * covariance_ * i_kh.transpose() +
                            k * measurement_covariance * k.transpose());
  return absl::OkStatus();
}

double Ekf::Nees(const Pose2D& truth) const {
  const Eigen::Vector3d e(mean_(0) - truth.x, mean_(1) - truth.y,
                          WrapAngle(mean_(2) - truth.theta));
  return e.dot(covariance_.llt().solve(e));
}

}  // namespace forklane::sim
