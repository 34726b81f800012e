#include "sim/localization/ekf.h"

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "Eigen/Cholesky"
#include "Eigen/Eigenvalues"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/sim/localization/simulated_forklift.h"
#include "tests/testing/status_matchers.h"

namespace forklane::sim {
namespace {

using ::testing::HasSubstr;
using testing::IsOk;
using testing::OrDie;
using testing::SimConfig;
using testing::SimulatedForklift;
using testing::StatusIs;

Eigen::Matrix3d Diagonal(double sx, double sy, double st) {
  return Eigen::Vector3d(sx * sx, sy * sy, st * st).asDiagonal();
}

Eigen::Vector3d AsVector(const Pose2D& p) { return {p.x, p.y, p.theta}; }
Pose2D AsPose(const Eigen::Vector3d& v) { return {v(0), v(1), v(2)}; }

// The loop of the consistency tests: 1 m/s on a circle of radius 12.7 m
// around the origin, one lap in 80 s (4.5 deg/s), among six reflectors on a
// circle of radius 18 m; the 20 m, 270-degree sensor sees 2 to 4 of them.
constexpr double kLoopOmega = 2.0 * kPi / 80.0;
constexpr double kLoopRadius = 1.0 / kLoopOmega;

std::vector<Landmark> LoopReflectors() {
  std::vector<Landmark> out;
  for (int i = 0; i < 6; ++i) {
    const double a = 2.0 * kPi * i / 6.0 + 0.3;
    out.push_back({absl::StrCat("L", i), 18.0 * std::cos(a), 18.0 * std::sin(a)});
  }
  return out;
}

// On the loop at (r, 0), heading +y, already at speed.
ForkliftState LoopStart() { return {{kLoopRadius, 0.0, kPi / 2.0}, 1.0, kLoopOmega}; }

TEST(EkfTest, MotionJacobiansMatchNumericalDerivatives) {
  const Pose2D pose{3.0, -2.0, 0.7};
  for (const Motion& motion : {Motion{0.8, 0.3}, Motion{-0.5, -1.2}, Motion{1.0, 0.0}}) {
    const MotionJacobians j = MotionJacobiansAt(pose, motion);
    const double h = 1e-6;
    for (int c = 0; c < 3; ++c) {
      Eigen::Vector3d plus = AsVector(pose), minus = AsVector(pose);
      plus(c) += h;
      minus(c) -= h;
      const Eigen::Vector3d diff = (AsVector(ApplyMotion(AsPose(plus), motion)) -
                                    AsVector(ApplyMotion(AsPose(minus), motion))) /
                                   (2.0 * h);
      for (int r = 0; r < 3; ++r) EXPECT_NEAR(j.wrt_pose(r, c), diff(r), 1e-6) << r << "," << c;
    }
    for (int c = 0; c < 2; ++c) {
      Motion plus = motion, minus = motion;
      (c == 0 ? plus.distance : plus.rotation) += h;
      (c == 0 ? minus.distance : minus.rotation) -= h;
      const Eigen::Vector3d diff =
          (AsVector(ApplyMotion(pose, plus)) - AsVector(ApplyMotion(pose, minus))) / (2.0 * h);
      for (int r = 0; r < 3; ++r) EXPECT_NEAR(j.wrt_motion(r, c), diff(r), 1e-6) << r << "," << c;
    }
  }
}

TEST(EkfTest, MeasurementJacobianMatchesNumericalDerivatives) {
  const Pose2D pose{1.0, 2.0, -0.4};
  const Landmark landmark{"L", 6.0, -1.0};
  const Eigen::Matrix<double, 2, 3> jac = MeasurementJacobian(pose, landmark);
  const double h = 1e-6;
  for (int c = 0; c < 3; ++c) {
    Eigen::Vector3d plus = AsVector(pose), minus = AsVector(pose);
    plus(c) += h;
    minus(c) -= h;
    const RangeBearing zp = ExpectedMeasurement(AsPose(plus), landmark);
    const RangeBearing zm = ExpectedMeasurement(AsPose(minus), landmark);
    EXPECT_NEAR(jac(0, c), (zp.range - zm.range) / (2.0 * h), 1e-6);
    EXPECT_NEAR(jac(1, c), WrapAngle(zp.bearing - zm.bearing) / (2.0 * h), 1e-6);
  }
}

TEST(EkfTest, PredictTurnsHeadingUncertaintyIntoLateralUncertainty) {
  // Sure of the position, 0.1 rad unsure of the heading, 10 m straight on
  // along +x with perfect odometry: the lateral variance grows by
  // (10 m x 0.1 rad)^2, correlated with the heading.
  Ekf ekf = OrDie(Ekf::Create({0.0, 0.0, 0.0}, Diagonal(1e-3, 1e-3, 0.1)));
  ekf.Predict({10.0, 0.0}, Eigen::Matrix2d::Zero());
  EXPECT_NEAR(ekf.mean().x, 10.0, 1e-12);
  EXPECT_NEAR(ekf.mean().y, 0.0, 1e-12);
  const Eigen::Matrix3d& p = ekf.covariance();
  EXPECT_NEAR(p(0, 0), 1e-6, 1e-12);
  EXPECT_NEAR(p(1, 1), 1e-6 + 1.0, 1e-12);
  EXPECT_NEAR(p(1, 2), 0.1, 1e-12);
  EXPECT_NEAR(p(2, 2), 0.01, 1e-12);
}

TEST(EkfTest, PredictAddsTheOdometryNoise) {
  // From certainty, 2 m straight on: V M V^T with V = [1 0; 0 d/2; 0 1].
  Ekf ekf = OrDie(Ekf::Create({0.0, 0.0, 0.0}, Diagonal(1e-9, 1e-9, 1e-9)));
  Eigen::Matrix2d m = Eigen::Vector2d(0.01, 0.04).asDiagonal();
  ekf.Predict({2.0, 0.0}, m);
  const Eigen::Matrix3d& p = ekf.covariance();
  EXPECT_NEAR(p(0, 0), 0.01, 1e-9);
  EXPECT_NEAR(p(1, 1), 0.04, 1e-9);  // (d / 2)^2 x 0.04
  EXPECT_NEAR(p(1, 2), 0.04, 1e-9);  // d / 2 x 0.04
  EXPECT_NEAR(p(2, 2), 0.04, 1e-9);
}

TEST(EkfTest, UpdateWrapsTheBearingInnovation) {
  // A landmark straight behind: predicted bearing +pi, measured just past
  // -pi. The innovation is +0.01 rad, not -2 pi + 0.01.
  Ekf ekf = OrDie(Ekf::Create({0.0, 0.0, 0.0}, Diagonal(0.1, 0.1, 0.1)));
  const Landmark behind{"B", -10.0, 0.0};
  RangeBearing z{0, 10.0, -kPi + 0.01};
  ASSERT_THAT(ekf.Update(z, behind, MeasurementCovariance(SensorConfig{})), IsOk());
  // The heading moves toward -0.01 (bearing = direction - heading), a little.
  EXPECT_LT(ekf.mean().theta, 0.0);
  EXPECT_GT(ekf.mean().theta, -0.011);
  EXPECT_LT(std::hypot(ekf.mean().x, ekf.mean().y), 0.11);
}

TEST(EkfTest, UpdateShrinksTheUncertaintyAlongTheMeasuredRange) {
  Ekf ekf = OrDie(Ekf::Create({0.0, 0.0, 0.0}, Diagonal(1.0, 1.0, 0.1)));
  const Landmark ahead{"A", 10.0, 0.0};
  ASSERT_THAT(ekf.Update({0, 10.2, 0.0}, ahead, MeasurementCovariance(SensorConfig{})), IsOk());
  // Range says x is 0.2 m short of the landmark's distance: x moves to
  // about -0.2, its variance to about sigma_range^2.
  EXPECT_NEAR(ekf.mean().x, -0.2 / (1.0 + 0.0025), 1e-9);
  EXPECT_NEAR(ekf.covariance()(0, 0), 0.0025 / (1.0 + 0.0025), 1e-9);
  EXPECT_GT(ekf.covariance()(1, 1), 0.1);  // y is hardly seen by one bearing
}

TEST(EkfTest, ConvergesFromAWrongInitialGuess) {
  // 1.5 m and 1 m off, 10 degrees off, and unsure of it; 40 s on the loop.
  const ForkliftState start = LoopStart();
  const Pose2D guess{start.pose.x + 1.5, start.pose.y - 1.0, start.pose.theta + DegToRad(10.0)};
  SimConfig config;
  config.dt = 0.4;
  SimulatedForklift f(start, guess, Diagonal(2.0, 2.0, DegToRad(15.0)), LoopReflectors(), config,
                      11);
  for (int i = 0; i < 100; ++i) f.Step({1.0, kLoopOmega});
  const Pose2D est = f.ekf().mean();
  EXPECT_LT(testing::PositionError(est, f.truth().pose), 0.1);
  EXPECT_LT(std::abs(WrapAngle(est.theta - f.truth().pose.theta)), DegToRad(1.0));
  EXPECT_LT(f.ekf().covariance().trace(), 0.02);
  // Dead reckoning from the same guess keeps its initial error.
  EXPECT_GT(testing::PositionError(f.dead_reckoning(), f.truth().pose), 1.0);
}

TEST(EkfTest, CovarianceStaysSymmetricPositiveDefinite) {
  SimConfig config;
  config.dt = 0.4;
  const ForkliftState start = LoopStart();
  SimulatedForklift f(start, start.pose, Diagonal(0.1, 0.1, 0.05), LoopReflectors(), config, 12);
  for (int i = 0; i < 1000; ++i) {
    f.Step({1.0, kLoopOmega});
    const Eigen::Matrix3d& p = f.ekf().covariance();
    ASSERT_TRUE(p == p.transpose()) << "step " << i;
    ASSERT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(p).eigenvalues().minCoeff(), 0.0)
        << "step " << i;
  }
}

// Two-sided 95 % bounds of a chi-square variable with `dof` degrees of
// freedom (Wilson-Hilferty approximation, within 0.1 % for dof >= 30).
struct Bounds {
  double lower = 0.0;
  double upper = 0.0;
};
Bounds ChiSquare95(double dof) {
  const double z = 1.959963985;  // the standard normal's 97.5 % quantile
  const double s = std::sqrt(2.0 / (9.0 * dof));
  const double m = 1.0 - 2.0 / (9.0 * dof);
  return {dof * std::pow(m - z * s, 3.0), dof * std::pow(m + z * s, 3.0)};
}

TEST(EkfTest, NeesIsConsistentWithTheReportedCovariance) {
  // Bar-Shalom's Monte-Carlo test: N = 50 seeded runs of K = 200 steps of
  // 0.4 s (one lap of the loop), each starting from a guess drawn from its
  // initial covariance. At every step the NEES averaged over the runs, times
  // N, is chi-square with 3 N = 150 degrees of freedom when the filter is
  // consistent, so its average lies in [117.98, 185.80] / 50 = [2.36, 3.72]
  // with 95 % probability.
  const int runs = 50;
  const int steps = 200;
  const Bounds b = ChiSquare95(3.0 * runs);
  ASSERT_NEAR(b.lower, 117.98, 0.05);  // the tables' values
  ASSERT_NEAR(b.upper, 185.80, 0.05);
  const double lower = b.lower / runs;
  const double upper = b.upper / runs;

  SimConfig config;
  config.dt = 0.4;
  const Eigen::Matrix3d p0 = Diagonal(0.2, 0.2, DegToRad(2.0));
  std::vector<double> nees(static_cast<size_t>(steps), 0.0);
  std::mt19937_64 draw_guess(2024);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int run = 0; run < runs; ++run) {
    const ForkliftState start = LoopStart();
    const Pose2D guess{start.pose.x + 0.2 * normal(draw_guess),
                       start.pose.y + 0.2 * normal(draw_guess),
                       start.pose.theta + DegToRad(2.0) * normal(draw_guess)};
    SimulatedForklift f(start, guess, p0, LoopReflectors(), config,
                        100 + static_cast<uint64_t>(run));
    for (int k = 0; k < steps; ++k) {
      f.Step({1.0, kLoopOmega});
      nees[static_cast<size_t>(k)] += f.ekf().Nees(f.truth().pose) / runs;
    }
  }
  double mean = 0.0;
  int inside = 0;
  for (double e : nees) {
    mean += e / steps;
    if (e >= lower && e <= upper) ++inside;
  }
  const double fraction = static_cast<double>(inside) / steps;
  std::printf(
      "[localization] NEES over %d runs x %d steps: average %.3f, %.1f%% of steps in "
      "the 95%% band [%.3f, %.3f]\n",
      runs, steps, mean, 100.0 * fraction, lower, upper);
  EXPECT_GE(mean, lower);
  EXPECT_LE(mean, upper);
  // Expected 95 %; the per-step averages are correlated in time, so allow
  // some slack (the run is seeded: this figure does not vary).
  EXPECT_GE(fraction, 0.85);
}

TEST(EkfTest, RejectsACovarianceThatIsNotPositiveDefinite) {
  Eigen::Matrix3d p = Eigen::Vector3d(1.0, -1.0, 1.0).asDiagonal();
  EXPECT_THAT(Ekf::Create({0.0, 0.0, 0.0}, p),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("positive definite")));
  p = Eigen::Matrix3d::Identity();
  p(0, 1) = 0.5;  // not symmetric
  EXPECT_THAT(Ekf::Create({0.0, 0.0, 0.0}, p),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("symmetric")));
}

TEST(EkfTest, RejectsALandmarkAtTheEstimatedPosition) {
  Ekf ekf = OrDie(Ekf::Create({2.0, 3.0, 0.0}, Diagonal(0.1, 0.1, 0.1)));
  EXPECT_THAT(
      ekf.Update({0, 0.5, 0.0}, {"R-W-03", 2.0, 3.0}, MeasurementCovariance(SensorConfig{})),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'R-W-03'")));
  EXPECT_EQ(ekf.mean().x, 2.0);
  EXPECT_EQ(ekf.covariance()(0, 0), 0.1 * 0.1);
}

}  // namespace
}  // namespace forklane::sim
