#include "sim/localization/odometry.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace forklane::sim {

absl::Status OdometryNoise::Validate() const {
  const double alphas[] = {alpha1, alpha2, alpha3, alpha4};
  for (int i = 0; i < 4; ++i) {
    if (!(alphas[i] >= 0.0) || !std::isfinite(alphas[i])) {
      return absl::InvalidArgumentError(absl::StrCat("odometry noise: alpha", i + 1,
                                                     " must be finite and >= 0, got ", alphas[i]));
    }
  }
  return absl::OkStatus();
}

Eigen::Matrix2d MotionCovariance(const Motion& motion, const OdometryNoise& noise) {
  const double d = std::abs(motion.distance);
  const double r = std::abs(motion.rotation);
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  cov(0, 0) = noise.alpha3 * d + noise.alpha4 * r;
  cov(1, 1) = noise.alpha1 * r + noise.alpha2 * d;
  return cov;
}

absl::StatusOr<Odometry> Odometry::Create(const OdometryNoise& noise, uint64_t seed) {
  if (absl::Status s = noise.Validate(); !s.ok()) return s;
  return Odometry(noise, seed);
}

Motion Odometry::Measure(const Motion& truth) {
  const Eigen::Matrix2d cov = MotionCovariance(truth, noise_);
  // Always two draws, so the stream stays aligned whatever the motion.
  const double nd = normal_(rng_);
  const double nr = normal_(rng_);
  return {truth.distance + std::sqrt(cov(0, 0)) * nd, truth.rotation + std::sqrt(cov(1, 1)) * nr};
}

}  // namespace forklane::sim
