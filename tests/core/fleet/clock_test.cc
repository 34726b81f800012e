#include "core/fleet/clock.h"

#include <chrono>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/fake_clock.h"
#include "tests/testing/status_matchers.h"

namespace forklane::fleet {
namespace {

using ::forklane::testing::FakeClock;
using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::HasSubstr;
using namespace std::chrono_literals;

TEST(ScaledSystemClockTest, AdvancesTwentyTimesFasterAtScaleTwenty) {
  std::chrono::nanoseconds wall = 1000s;
  absl::StatusOr<ScaledSystemClock> clock =
      ScaledSystemClock::Create(20.0, /*origin=*/0, [&wall] { return wall; });
  ASSERT_THAT(clock, IsOk());
  EXPECT_EQ(clock->Now(), 0);
  wall += 1500ms;
  EXPECT_EQ(clock->Now(), 30 * kTicksPerSecond);
  wall += 1ms;
  EXPECT_EQ(clock->Now(), 30 * kTicksPerSecond + 20);
}

TEST(ScaledSystemClockTest, StartsAtTheOrigin) {
  std::chrono::nanoseconds wall = 5s;
  absl::StatusOr<ScaledSystemClock> clock =
      ScaledSystemClock::Create(1.0, /*origin=*/7000, [&wall] { return wall; });
  ASSERT_THAT(clock, IsOk());
  wall += 250ms;
  EXPECT_EQ(clock->Now(), 7250);
}

TEST(ScaledSystemClockTest, RoundsToTheNearestTick) {
  std::chrono::nanoseconds wall = 0ns;
  absl::StatusOr<ScaledSystemClock> clock =
      ScaledSystemClock::Create(2.0, /*origin=*/0, [&wall] { return wall; });
  ASSERT_THAT(clock, IsOk());
  wall = 200us;  // 0.4 ms of warehouse time
  EXPECT_EQ(clock->Now(), 0);
  wall = 300us;  // 0.6 ms
  EXPECT_EQ(clock->Now(), 1);
}

TEST(ScaledSystemClockTest, RejectsNonPositiveScale) {
  EXPECT_THAT(ScaledSystemClock::Create(0.0),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("got 0")));
  EXPECT_THAT(ScaledSystemClock::Create(-2.0),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("got -2")));
}

TEST(ScaledSystemClockTest, RejectsMissingWallSource) {
  EXPECT_THAT(ScaledSystemClock::Create(1.0, 0, nullptr),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no wall time source")));
}

TEST(FakeClockTest, MovesOnlyWhenAdvanced) {
  FakeClock clock(100);
  EXPECT_EQ(clock.Now(), 100);
  clock.Advance(50);
  clock.AdvanceSeconds(1.5);
  EXPECT_EQ(clock.Now(), 1650);
}

}  // namespace
}  // namespace forklane::fleet
