// Localization on the paper's warehouse (sim/scenarios/paper-warehouse.json,
// Vivaldini et al. 2010 section IV) with the default reflectors and noise:
// one forklift drives a loop along the aisles, steered by its own estimate
// as the on-board navigation would be, and the EKF's position error against
// the true pose is recorded. The figures go to docs/localization.md.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/string_view.h"
#include "core/map/map_json.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "sim/localization/ekf.h"
#include "sim/localization/kinematics.h"
#include "sim/localization/landmark_sensor.h"
#include "tests/sim/localization/simulated_forklift.h"

namespace forklane::sim {
namespace {

using testing::OrDie;
using testing::SimConfig;
using testing::SimulatedForklift;

// Turn on the spot toward the next leg, then drive it by pure pursuit of a
// point 2 m ahead on the leg, braking so as to stop at its end. Each leg is
// a straight run between two corners of the loop. It steers by the EKF's
// estimate and knows its own speed from its wheels.
class LegDriver {
 public:
  LegDriver(std::vector<map::Point> corners, const ForkliftLimits& limits)
      : corners_(std::move(corners)), limits_(limits) {}

  bool done() const { return next_ >= corners_.size(); }

  VelocityCommand Command(const Pose2D& estimate, double wheel_speed) {
    const map::Point& from = corners_[next_ - 1];
    const map::Point& to = corners_[next_];
    const double lx = to.x - from.x;
    const double ly = to.y - from.y;
    const double length = std::hypot(lx, ly);
    const double ux = lx / length;
    const double uy = ly / length;
    const double remaining = (to.x - estimate.x) * ux + (to.y - estimate.y) * uy;
    if (remaining < 0.02 && std::abs(wheel_speed) < 0.05) {
      if (++next_ >= corners_.size()) return {};
      return Command(estimate, wheel_speed);
    }
    const double leg_heading = std::atan2(uy, ux);
    const double heading_error = WrapAngle(leg_heading - estimate.theta);
    if (std::abs(heading_error) > DegToRad(3.0) && remaining > 0.5) {
      // Turn on the spot, slowing so as to stop on the heading.
      const double w =
          std::min(limits_.max_turn_rate_rps,
                   std::sqrt(2.0 * limits_.max_angular_accel_rps2 * std::abs(heading_error)));
      return {0.0, std::copysign(w, heading_error)};
    }
    const double along = length - remaining;
    const double look = std::min(length, along + 2.0);
    const double tx = from.x + look * ux;
    const double ty = from.y + look * uy;
    const double steer = WrapAngle(std::atan2(ty - estimate.y, tx - estimate.x) - estimate.theta);
    const double v = std::min(limits_.max_speed_mps,
                              std::sqrt(2.0 * limits_.max_accel_mps2 * std::max(remaining, 0.0)));
    return {v, std::clamp(2.0 * steer, -limits_.max_turn_rate_rps, limits_.max_turn_rate_rps)};
  }

 private:
  std::vector<map::Point> corners_;
  ForkliftLimits limits_;
  size_t next_ = 1;
};

TEST(PaperWarehouseLocalizationTest, PositionErrorStaysSmallAlongTheAisles) {
  const map::WarehouseMap m =
      OrDie(map::LoadMapJson(FL_SOURCE_DIR "/sim/scenarios/paper-warehouse.json"));
  // East along aisle 1, north up the E cross-aisle, west along aisle 4,
  // south down the W cross-aisle: 116 m and four 90-degree turns, all on
  // lanes of the map.
  const std::vector<std::string> loop = {
      "W-03", "A-01", "A-02", "A-03", "A-04", "M-03", "A-05", "A-06", "A-07", "A-08", "E-03",
      "E-06", "E-09", "E-12", "E-15", "E-18", "E-21", "C-08", "C-07", "C-06", "C-05", "M-21",
      "C-04", "C-03", "C-02", "C-01", "W-21", "W-18", "W-15", "W-12", "W-09", "W-06", "W-03"};
  for (size_t i = 0; i + 1 < loop.size(); ++i) {
    const map::NodeIndex a = *m.FindNode(loop[i]);
    const map::NodeIndex b = *m.FindNode(loop[i + 1]);
    const std::optional<map::ArcIndex> arc = m.FindArc(a, b);
    ASSERT_TRUE(arc.has_value() && m.CanTraverse(*arc, a)) << loop[i] << " -> " << loop[i + 1];
  }
  std::vector<map::Point> corners;
  for (absl::string_view id : {"W-03", "E-03", "E-21", "W-21", "W-03"}) {
    const map::Node& n = m.node(*m.FindNode(id));
    corners.push_back({n.x, n.y});
  }

  SimConfig config;  // default limits, odometry and sensor noise
  config.dt = 0.1;
  const map::Node& start = m.node(*m.FindNode("W-03"));
  const ForkliftState truth{{start.x, start.y, 0.0}, 0.0, 0.0};
  const Eigen::Matrix3d p0 =
      Eigen::Vector3d(0.01 * 0.01, 0.01 * 0.01, DegToRad(0.5) * DegToRad(0.5)).asDiagonal();
  SimulatedForklift f(truth, truth.pose, p0, DefaultReflectors(m), config, 2010);
  LegDriver driver(corners, config.limits);

  double sum2 = 0.0;
  double max_error = 0.0;
  double max_dead_reckoning = 0.0;
  int steps = 0;
  int measurements = 0;
  while (!driver.done() && steps < 5000) {
    measurements += f.Step(driver.Command(f.ekf().mean(), f.truth().v));
    ++steps;
    const double e = testing::PositionError(f.ekf().mean(), f.truth().pose);
    sum2 += e * e;
    max_error = std::max(max_error, e);
    max_dead_reckoning =
        std::max(max_dead_reckoning, testing::PositionError(f.dead_reckoning(), f.truth().pose));
  }
  ASSERT_TRUE(driver.done()) << "the loop took more than 500 s";
  const double rms = std::sqrt(sum2 / steps);
  std::printf(
      "[localization] paper warehouse loop: %.1f s, %d reflector measurements, position "
      "error RMS %.3f m, max %.3f m; dead reckoning max %.3f m\n",
      steps * config.dt, measurements, rms, max_error, max_dead_reckoning);
  // Measured with this seed: RMS 0.009 m, max 0.033 m; over seeds 1..20,
  // RMS 0.009 to 0.010 m and max 0.029 to 0.047 m. The bounds leave a
  // factor of about 2 over the worst of those.
  EXPECT_LT(rms, 0.02);
  EXPECT_LT(max_error, 0.08);
  // It came back to where it started.
  EXPECT_LT(testing::PositionError(f.truth().pose, {start.x, start.y, 0.0}), 0.3);
}

}  // namespace
}  // namespace forklane::sim
