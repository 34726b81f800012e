// The forklift's executed trace (sim/vehicle/trace.h): the CSV format and its
// reader's errors, interpolation, and the minimum body distance on
// hand-made traces with known answers.
#include "sim/vehicle/trace.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace forklane::sim {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::HasSubstr;

// Writes `text` to a file of the test's temporary directory; returns its path.
std::string WriteFile(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

// A body driving along y = `y` from x = `x0` at `speed` m/s, sampled every
// 100 ms from `start` for `seconds`.
std::vector<TraceSample> Straight(double x0, double y, double theta, double speed, Ticks start,
                                  double seconds) {
  std::vector<TraceSample> out;
  for (Ticks t = 0; t <= DurationToTicksCeil(seconds); t += 100) {
    const double d = speed * TicksToSeconds(t);
    out.push_back({start + t, {x0 + d * std::cos(theta), y + d * std::sin(theta), theta}});
  }
  return out;
}

TEST(TraceCsvTest, RoundTripsThroughAFile) {
  const std::vector<TraceSample> trace = {{0, {5.0, 3.0, 0.0}},
                                          {50, {5.0312345, 3.0000012, -0.0012345}},
                                          {1234567, {48.5, 27.25, 3.14159}}};
  std::string text = TraceCsvHeader();
  for (const TraceSample& s : trace) text += TraceCsvLine(s);
  absl::StatusOr<std::vector<TraceSample>> read = ReadTraceCsv(WriteFile("round_trip.csv", text));
  ASSERT_THAT(read, IsOk());
  ASSERT_EQ(read->size(), trace.size());
  for (size_t i = 0; i < trace.size(); ++i) {
    EXPECT_EQ((*read)[i].time, trace[i].time);
    EXPECT_NEAR((*read)[i].pose.x, trace[i].pose.x, 5e-7);
    EXPECT_NEAR((*read)[i].pose.y, trace[i].pose.y, 5e-7);
    EXPECT_NEAR((*read)[i].pose.theta, trace[i].pose.theta, 5e-7);
  }
}

TEST(TraceCsvTest, WritesTheDocumentedLine) {
  EXPECT_EQ(TraceCsvHeader(), "time_s,x,y,theta\n");
  EXPECT_EQ(TraceCsvLine({12350, {5.0, 3.25, 1.5707963}}), "12.350,5.000000,3.250000,1.570796\n");
}

TEST(TraceCsvTest, AMissingFileIsNotFoundNamingIt) {
  const std::string path = ::testing::TempDir() + "no_such_trace.csv";
  EXPECT_THAT(ReadTraceCsv(path), StatusIs(absl::StatusCode::kNotFound, HasSubstr(path)));
}

TEST(TraceCsvTest, RejectsAFileWithoutTheHeaderNamingLineOne) {
  const std::string path = WriteFile("no_header.csv", "0.000,1,2,0\n");
  EXPECT_THAT(ReadTraceCsv(path), StatusIs(absl::StatusCode::kInvalidArgument,
                                           HasSubstr(absl::StrCat(path, ":1: expected"))));
}

TEST(TraceCsvTest, RejectsABadNumberNamingTheLineAndTheField) {
  const std::string path =
      WriteFile("bad_number.csv", "time_s,x,y,theta\n0.000,1,2,0\n0.050,abc,2,0\n");
  EXPECT_THAT(ReadTraceCsv(path),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr(absl::StrCat(path, ":3: x 'abc' is not a finite number"))));
}

TEST(TraceCsvTest, RejectsALineWithTooFewFieldsNamingIt) {
  const std::string path = WriteFile("short_line.csv", "time_s,x,y,theta\n0.000,1,2\n");
  EXPECT_THAT(ReadTraceCsv(path), StatusIs(absl::StatusCode::kInvalidArgument,
                                           HasSubstr(absl::StrCat(path, ":2: expected 4 fields"))));
}

TEST(TraceCsvTest, RejectsATimeNotAfterThePreviousLine) {
  const std::string path =
      WriteFile("time_back.csv", "time_s,x,y,theta\n1.000,1,2,0\n1.000,1,2,0\n");
  EXPECT_THAT(ReadTraceCsv(path),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr(absl::StrCat(path, ":3: time 1.000 s is not after"))));
}

TEST(PoseAtTest, InterpolatesTheHeadingTheShortWayRound) {
  const std::vector<TraceSample> trace = {{0, {0.0, 0.0, DegToRad(170.0)}},
                                          {1000, {2.0, 0.0, DegToRad(-170.0)}}};
  const Pose2D mid = PoseAt(trace, 500);
  EXPECT_NEAR(mid.x, 1.0, 1e-12);
  EXPECT_NEAR(std::abs(mid.theta), kPi, 1e-12);
  EXPECT_EQ(PoseAt(trace, 5000).x, 2.0);   // held at its last pose
  EXPECT_EQ(PoseAt(trace, -5000).x, 0.0);  // its first pose before it starts
}

TEST(MinBodyDistanceTest, TwoBodiesSideBySideKeepTheirGap) {
  // 2.0 x 1.2 m bodies driving east 2 m apart, centre to centre: 0.8 m gap.
  const std::vector<std::vector<TraceSample>> traces = {Straight(0.0, 0.0, 0.0, 1.0, 0, 10.0),
                                                        Straight(0.0, 2.0, 0.0, 1.0, 0, 10.0)};
  const BodyDistance d = MinBodyDistance(traces, Footprint{}, 100, 10 * kTicksPerSecond);
  EXPECT_NEAR(d.distance_m, 0.8, 1e-9);
  EXPECT_EQ(d.a, 0u);
  EXPECT_EQ(d.b, 1u);
  EXPECT_EQ(d.time, 0);
}

TEST(MinBodyDistanceTest, ACrossingThatTouchesGivesZeroAtTheCrossing) {
  // One drives east through the origin at 5 s, the other north through it
  // at 5 s, sampled once a second: they overlap there.
  const std::vector<std::vector<TraceSample>> traces = {Straight(-5.0, 0.0, 0.0, 1.0, 0, 10.0),
                                                        Straight(0.0, -5.0, kPi / 2, 1.0, 0, 10.0)};
  const BodyDistance d = MinBodyDistance(traces, Footprint{}, 1000, 10 * kTicksPerSecond);
  EXPECT_EQ(d.distance_m, 0.0);
  EXPECT_GE(d.time, 3 * kTicksPerSecond);
  EXPECT_LE(d.time, 5 * kTicksPerSecond);
}

TEST(MinBodyDistanceTest, ATraceThatEndsIsHeldAtItsLastPose) {
  // A dead forklift stopped at (10, 0) after 1 s; another passes it 2 m to
  // the north at 10 s, driving east from x = 0.
  const std::vector<std::vector<TraceSample>> traces = {
      {{0, {9.0, 0.0, 0.0}}, {1000, {10.0, 0.0, 0.0}}}, Straight(0.0, 2.0, 0.0, 1.0, 0, 20.0)};
  const BodyDistance d = MinBodyDistance(traces, Footprint{}, 100, 20 * kTicksPerSecond);
  EXPECT_NEAR(d.distance_m, 0.8, 1e-9);
  // From x = 8 to x = 12 the bodies are abreast, 0.8 m apart.
  EXPECT_GE(d.time, 8 * kTicksPerSecond);
  EXPECT_LE(d.time, 12 * kTicksPerSecond);
}

TEST(MinBodyDistanceTest, SkipsEmptyTracesAndNeedsTwo) {
  const std::vector<std::vector<TraceSample>> one = {{}, Straight(0.0, 0.0, 0.0, 1.0, 0, 1.0)};
  EXPECT_EQ(MinBodyDistance(one, Footprint{}, 100, 1000).distance_m,
            std::numeric_limits<double>::infinity());
  const std::vector<std::vector<TraceSample>> two = {
      Straight(0.0, 0.0, 0.0, 0.0, 0, 1.0), {}, Straight(0.0, 3.0, 0.0, 0.0, 0, 1.0)};
  const BodyDistance d = MinBodyDistance(two, Footprint{}, 100, 1000);
  EXPECT_NEAR(d.distance_m, 1.8, 1e-9);
  EXPECT_EQ(d.b, 2u);
}

}  // namespace
}  // namespace forklane::sim
