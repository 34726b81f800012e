#include "sim/localization/odometry.h"

#include <cmath>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/sim/localization/simulated_forklift.h"
#include "tests/testing/status_matchers.h"

namespace forklane::sim {
namespace {

using ::testing::HasSubstr;
using testing::OrDie;
using testing::StatusIs;

// Mean and variance of a sample.
struct Moments {
  double mean = 0.0;
  double variance = 0.0;
};

Moments MomentsOf(const std::vector<double>& xs) {
  const double n = static_cast<double>(xs.size());
  double sum = 0.0;
  for (double x : xs) sum += x;
  const double mean = sum / n;
  double sum2 = 0.0;
  for (double x : xs) sum2 += (x - mean) * (x - mean);
  return {mean, sum2 / (n - 1.0)};
}

TEST(OdometryTest, SameSeedGivesTheSameReadings) {
  Odometry a = OrDie(Odometry::Create(OdometryNoise{}, 42));
  Odometry b = OrDie(Odometry::Create(OdometryNoise{}, 42));
  Odometry c = OrDie(Odometry::Create(OdometryNoise{}, 43));
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const Motion truth{0.1, 0.01 * (i % 3)};
    const Motion ra = a.Measure(truth);
    const Motion rb = b.Measure(truth);
    const Motion rc = c.Measure(truth);
    ASSERT_EQ(ra.distance, rb.distance);
    ASSERT_EQ(ra.rotation, rb.rotation);
    differs = differs || rc.distance != ra.distance;
  }
  EXPECT_TRUE(differs);
}

TEST(OdometryTest, StandingStillReadsExactlyZero) {
  Odometry odometry = OrDie(Odometry::Create(OdometryNoise{}, 1));
  for (int i = 0; i < 10; ++i) {
    const Motion r = odometry.Measure({0.0, 0.0});
    ASSERT_EQ(r.distance, 0.0);
    ASSERT_EQ(r.rotation, 0.0);
  }
}

TEST(OdometryTest, CovarianceFollowsTheAlphas) {
  const OdometryNoise noise{0.1, 0.2, 0.3, 0.4};
  const Eigen::Matrix2d cov = MotionCovariance({-2.0, 0.5}, noise);
  EXPECT_DOUBLE_EQ(cov(0, 0), 0.3 * 2.0 + 0.4 * 0.5);  // alpha3 |d| + alpha4 |r|
  EXPECT_DOUBLE_EQ(cov(1, 1), 0.1 * 0.5 + 0.2 * 2.0);  // alpha1 |r| + alpha2 |d|
  EXPECT_EQ(cov(0, 1), 0.0);
  EXPECT_EQ(cov(1, 0), 0.0);
}

TEST(OdometryTest, NoiseStatisticsMatchTheModel) {
  // 40000 readings of the same increment. With n samples the mean's
  // standard error is sigma / sqrt(n) (0.5 % of sigma) and the variance's
  // relative standard error sqrt(2 / n) (0.7 %): the bounds below are 6 and
  // 7 standard errors wide, and the run is seeded.
  const int n = 40000;
  const Motion truth{0.1, 0.02};
  const OdometryNoise noise;
  const Eigen::Matrix2d cov = MotionCovariance(truth, noise);
  Odometry odometry = OrDie(Odometry::Create(noise, 7));
  std::vector<double> distances;
  std::vector<double> rotations;
  for (int i = 0; i < n; ++i) {
    const Motion m = odometry.Measure(truth);
    distances.push_back(m.distance);
    rotations.push_back(m.rotation);
  }
  const Moments d = MomentsOf(distances);
  const Moments r = MomentsOf(rotations);
  EXPECT_NEAR(d.mean, truth.distance, 6.0 * std::sqrt(cov(0, 0) / n));
  EXPECT_NEAR(r.mean, truth.rotation, 6.0 * std::sqrt(cov(1, 1) / n));
  EXPECT_NEAR(d.variance / cov(0, 0), 1.0, 0.05);
  EXPECT_NEAR(r.variance / cov(1, 1), 1.0, 0.05);
  // And the two noises are uncorrelated.
  double cross = 0.0;
  for (int i = 0; i < n; ++i) {
    cross +=
        (distances[static_cast<size_t>(i)] - d.mean) * (rotations[static_cast<size_t>(i)] - r.mean);
  }
  const double correlation = cross / (n - 1) / std::sqrt(d.variance * r.variance);
  EXPECT_LT(std::abs(correlation), 6.0 / std::sqrt(n));
}

TEST(OdometryTest, AccumulatedNoiseDoesNotDependOnTheStepSize) {
  // 1 m driven in 1 step or in 100: the summed variance is the same.
  const OdometryNoise noise;
  const double one = MotionCovariance({1.0, 0.0}, noise)(0, 0);
  double many = 0.0;
  for (int i = 0; i < 100; ++i) many += MotionCovariance({0.01, 0.0}, noise)(0, 0);
  EXPECT_NEAR(many, one, 1e-15);
  EXPECT_DOUBLE_EQ(one, 4e-4);  // 2 cm per metre (1 sigma), the default
}

TEST(OdometryTest, RejectsANegativeAlpha) {
  OdometryNoise noise;
  noise.alpha2 = -1.0;
  EXPECT_THAT(Odometry::Create(noise, 1),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("alpha2")));
}

}  // namespace
}  // namespace forklane::sim
