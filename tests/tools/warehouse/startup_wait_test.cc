// The fleet's connect wait: a deadline that runs while forklifts keep connecting.
#include "tools/warehouse/startup_wait.h"

#include "gtest/gtest.h"

namespace forklane::warehouse {
namespace {

const absl::Time kStart = absl::FromUnixSeconds(1000);

TEST(FleetConnectWaitTest, NothingConnectedExpiresAfterTheStall) {
  FleetConnectWait wait(5, absl::Seconds(30), kStart);
  wait.Observe(0, kStart + absl::Seconds(29));
  EXPECT_FALSE(wait.Expired(kStart + absl::Seconds(29)));
  EXPECT_TRUE(wait.Expired(kStart + absl::Seconds(30)));
  EXPECT_FALSE(wait.done());
}

// Issue 13: 200 forklifts took 17.7 s of a fixed 30 s budget. 1,000 that
// connect at the same pace (about 11 a second) need about 90 s: a fixed
// budget fails them, the progress deadline does not.
TEST(FleetConnectWaitTest, AFleetThatKeepsConnectingHasAsLongAsItNeeds) {
  FleetConnectWait wait(1000, absl::Seconds(30), kStart);
  absl::Time now = kStart;
  for (int connected = 0; connected < 1000; connected += 11) {
    now += absl::Seconds(1);
    wait.Observe(connected, now);
    ASSERT_FALSE(wait.Expired(now)) << connected << " connected";
  }
  now += absl::Seconds(1);
  wait.Observe(1000, now);
  EXPECT_TRUE(wait.done());
  EXPECT_FALSE(wait.Expired(now + absl::Hours(1)));
  EXPECT_GT(now - kStart, absl::Seconds(30));
}

TEST(FleetConnectWaitTest, AStalledStartEndsOneStallAfterTheLastProgress) {
  FleetConnectWait wait(10, absl::Seconds(30), kStart);
  wait.Observe(7, kStart + absl::Seconds(20));
  EXPECT_EQ(wait.deadline(), kStart + absl::Seconds(50));
  // One drops and comes back: no progress beyond 7, no new deadline.
  wait.Observe(6, kStart + absl::Seconds(30));
  wait.Observe(7, kStart + absl::Seconds(40));
  EXPECT_EQ(wait.deadline(), kStart + absl::Seconds(50));
  EXPECT_FALSE(wait.Expired(kStart + absl::Seconds(49)));
  EXPECT_TRUE(wait.Expired(kStart + absl::Seconds(50)));
  EXPECT_EQ(wait.most(), 7);
}

TEST(FleetConnectWaitTest, DoneOnlyWhenAllAreConnectedAtOnce) {
  FleetConnectWait wait(3, absl::Seconds(30), kStart);
  wait.Observe(3, kStart + absl::Seconds(1));
  EXPECT_TRUE(wait.done());
  wait.Observe(2, kStart + absl::Seconds(2));
  EXPECT_FALSE(wait.done());
}

}  // namespace
}  // namespace forklane::warehouse
