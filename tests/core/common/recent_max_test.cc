#include "core/common/recent_max.h"

#include "gtest/gtest.h"

namespace forklane {
namespace {

TEST(RecentMaxTest, IsTheLargestOfTheLastValues) {
  RecentMax recent(3);
  EXPECT_EQ(recent.Max(), 0);
  EXPECT_EQ(recent.Max(-1), -1);
  recent.Add(5);
  recent.Add(9);
  recent.Add(2);
  EXPECT_EQ(recent.Max(), 9);
}

TEST(RecentMaxTest, ForgetsASpikeOnceTheWindowHasPassedIt) {
  RecentMax recent(3);
  recent.Add(100);
  recent.Add(1);
  recent.Add(2);
  EXPECT_EQ(recent.Max(), 100);
  recent.Add(3);  // 100 is out of the last three
  EXPECT_EQ(recent.Max(), 3);
  recent.Add(1);
  recent.Add(1);
  EXPECT_EQ(recent.Max(), 3);
  recent.Add(1);
  EXPECT_EQ(recent.Max(), 1);
}

TEST(RecentMaxTest, AWindowOfZeroKeepsTheLastValue) {
  RecentMax recent(0);
  recent.Add(7);
  recent.Add(4);
  EXPECT_EQ(recent.Max(), 4);
}

}  // namespace
}  // namespace forklane
