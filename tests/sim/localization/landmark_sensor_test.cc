#include "sim/localization/landmark_sensor.h"

#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/map/map_json.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/sim/localization/simulated_forklift.h"
#include "tests/testing/status_matchers.h"

namespace forklane::sim {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using testing::OrDie;
using testing::StatusIs;

constexpr double kExact = 1e-12;

SensorConfig Noiseless() {
  SensorConfig config;
  config.sigma_range_m = 0.0;
  config.sigma_bearing_rad = 0.0;
  return config;
}

std::vector<int> SeenIndices(const std::vector<RangeBearing>& seen) {
  std::vector<int> out;
  for (const RangeBearing& z : seen) out.push_back(z.landmark);
  return out;
}

TEST(LandmarkSensorTest, SeesLandmarksWithinMaxRangeOnly) {
  // Default range 20 m, straight ahead of a forklift at the origin facing +x.
  LandmarkSensor sensor = OrDie(LandmarkSensor::Create(
      {{"near", 19.9, 0.0}, {"far", 20.1, 0.0}, {"edge", 20.0, 0.0}}, Noiseless(), 1));
  EXPECT_THAT(SeenIndices(sensor.Measure({0.0, 0.0, 0.0})), ElementsAre(0, 2));
}

TEST(LandmarkSensorTest, SeesLandmarksWithinFieldOfViewOnly) {
  // 270 degrees: bearings within +-135 degrees of the heading.
  const auto at = [](double bearing_deg) {
    return Landmark{absl::StrCat("b", bearing_deg), 5.0 * std::cos(DegToRad(bearing_deg)),
                    5.0 * std::sin(DegToRad(bearing_deg))};
  };
  LandmarkSensor sensor = OrDie(LandmarkSensor::Create(
      {at(0.0), at(130.0), at(140.0), at(180.0), at(-130.0), at(-140.0)}, Noiseless(), 1));
  EXPECT_THAT(SeenIndices(sensor.Measure({0.0, 0.0, 0.0})), ElementsAre(0, 1, 4));
  // Facing -x, the one at 180 degrees is straight ahead and 0 behind.
  EXPECT_THAT(SeenIndices(sensor.Measure({0.0, 0.0, kPi})), ElementsAre(1, 2, 3, 4, 5));
}

TEST(LandmarkSensorTest, NoiselessMeasurementIsTheGeometry) {
  LandmarkSensor sensor =
      OrDie(LandmarkSensor::Create({{"a", 0.0, 1.0}, {"b", 4.0, 5.0}}, Noiseless(), 1));
  // At (1, 1) facing +y: a is 1 m to the left, b 3 m right and 4 m ahead.
  const std::vector<RangeBearing> seen = sensor.Measure({1.0, 1.0, kPi / 2.0});
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0].landmark, 0);
  EXPECT_NEAR(seen[0].range, 1.0, kExact);
  EXPECT_NEAR(seen[0].bearing, kPi / 2.0, kExact);
  EXPECT_EQ(seen[1].landmark, 1);
  EXPECT_NEAR(seen[1].range, 5.0, kExact);
  EXPECT_NEAR(seen[1].bearing, -std::atan2(3.0, 4.0), kExact);
}

TEST(LandmarkSensorTest, NoiseStatisticsMatchTheSigmas) {
  // 20000 readings of one landmark 10 m ahead: standard error of the mean
  // 0.7 % of sigma, of the variance 1 %; the bounds are 6 standard errors,
  // and the run is seeded.
  const SensorConfig config;  // 5 cm, 1 degree
  LandmarkSensor sensor = OrDie(LandmarkSensor::Create({{"r", 10.0, 0.0}}, config, 9));
  const int n = 20000;
  double sr = 0.0, sr2 = 0.0, sb = 0.0, sb2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const std::vector<RangeBearing> seen = sensor.Measure({0.0, 0.0, 0.0});
    ASSERT_EQ(seen.size(), 1u);
    const double er = seen[0].range - 10.0;
    const double eb = seen[0].bearing;
    sr += er;
    sr2 += er * er;
    sb += eb;
    sb2 += eb * eb;
  }
  EXPECT_NEAR(sr / n, 0.0, 6.0 * config.sigma_range_m / std::sqrt(n));
  EXPECT_NEAR(sb / n, 0.0, 6.0 * config.sigma_bearing_rad / std::sqrt(n));
  const double var_r = sr2 / n - (sr / n) * (sr / n);
  const double var_b = sb2 / n - (sb / n) * (sb / n);
  EXPECT_NEAR(var_r / (config.sigma_range_m * config.sigma_range_m), 1.0, 0.06);
  EXPECT_NEAR(var_b / (config.sigma_bearing_rad * config.sigma_bearing_rad), 1.0, 0.06);
}

TEST(LandmarkSensorTest, SameSeedGivesTheSameReadings) {
  const std::vector<Landmark> landmarks = {{"a", 3.0, 1.0}, {"b", -2.0, 4.0}};
  LandmarkSensor a = OrDie(LandmarkSensor::Create(landmarks, SensorConfig{}, 5));
  LandmarkSensor b = OrDie(LandmarkSensor::Create(landmarks, SensorConfig{}, 5));
  LandmarkSensor c = OrDie(LandmarkSensor::Create(landmarks, SensorConfig{}, 6));
  const std::vector<RangeBearing> ra = a.Measure({0.0, 0.0, 0.3});
  const std::vector<RangeBearing> rb = b.Measure({0.0, 0.0, 0.3});
  const std::vector<RangeBearing> rc = c.Measure({0.0, 0.0, 0.3});
  ASSERT_EQ(ra.size(), 2u);
  ASSERT_EQ(rb.size(), 2u);
  for (size_t i = 0; i < ra.size(); ++i) {
    EXPECT_EQ(ra[i].range, rb[i].range);
    EXPECT_EQ(ra[i].bearing, rb[i].bearing);
  }
  EXPECT_NE(ra[0].range, rc[0].range);
}

TEST(LandmarkSensorTest, BearingWrapsBehindTheForklift) {
  SensorConfig config = Noiseless();
  config.field_of_view_rad = 2.0 * kPi;
  LandmarkSensor sensor = OrDie(LandmarkSensor::Create({{"back", -5.0, -1e-9}}, config, 1));
  const std::vector<RangeBearing> seen = sensor.Measure({0.0, 0.0, 0.0});
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_GE(seen[0].bearing, -kPi);
  EXPECT_LE(seen[0].bearing, kPi);
  EXPECT_NEAR(std::abs(seen[0].bearing), kPi, 1e-6);
}

TEST(LandmarkSensorTest, RejectsADuplicateIdNamingIt) {
  EXPECT_THAT(
      LandmarkSensor::Create({{"a", 0.0, 0.0}, {"b", 1.0, 0.0}, {"a", 2.0, 0.0}}, SensorConfig{},
                             1),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("landmarks[2] 'a': duplicate id")));
}

TEST(LandmarkSensorTest, RejectsANonFiniteCoordinateNamingTheLandmark) {
  EXPECT_THAT(LandmarkSensor::Create({{"a", 0.0, std::numeric_limits<double>::quiet_NaN()}},
                                     SensorConfig{}, 1),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("landmarks[0] 'a': coordinates must be finite")));
}

TEST(LandmarkSensorTest, RejectsAFieldOfViewBeyondAFullTurn) {
  SensorConfig config;
  config.field_of_view_rad = 7.0;
  EXPECT_THAT(LandmarkSensor::Create({}, config, 1),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("field_of_view_rad")));
}

TEST(DefaultReflectorsTest, OnePerIntersectionAndAisleNodeOffsetDiagonally) {
  const map::WarehouseMap m =
      OrDie(map::WarehouseMap::Create("t",
                                      {{"X", 0.0, 0.0, map::NodeKind::kIntersection},
                                       {"S", 4.0, 0.0, map::NodeKind::kShelf},
                                       {"A", 8.0, 0.0, map::NodeKind::kAisle},
                                       {"D", 8.0, 3.0, map::NodeKind::kDepot}},
                                      {{"X", "S", std::nullopt, true, std::nullopt},
                                       {"S", "A", std::nullopt, true, std::nullopt},
                                       {"A", "D", std::nullopt, true, std::nullopt}},
                                      {}));
  const std::vector<Landmark> r = DefaultReflectors(m);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].id, "R-X");
  EXPECT_EQ(r[0].x, 1.0);
  EXPECT_EQ(r[0].y, 1.0);
  EXPECT_EQ(r[1].id, "R-A");
  EXPECT_EQ(r[1].x, 9.0);
  EXPECT_EQ(r[1].y, 1.0);
}

TEST(DefaultReflectorsTest, PaperWarehouseGetsThirtyFiveValidReflectors) {
  // 15 intersections (3 cross-aisles x 5 aisles), 8 nodes of aisle 3 and 12
  // mid-points of the cross-aisles.
  const map::WarehouseMap m =
      OrDie(map::LoadMapJson(FL_SOURCE_DIR "/sim/scenarios/paper-warehouse.json"));
  const std::vector<Landmark> r = DefaultReflectors(m);
  EXPECT_EQ(r.size(), 35u);
  EXPECT_THAT(LandmarkSensor::Create(r, SensorConfig{}, 1), testing::IsOk());
}

}  // namespace
}  // namespace forklane::sim
