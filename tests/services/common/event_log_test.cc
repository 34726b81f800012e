#include "services/common/event_log.h"

#include <string>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace forklane::services {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;

std::string Named(int64_t seq) { return absl::StrCat("e", seq); }

TEST(EventLogTest, NumbersEventsFromOneAndReturnsThoseAfterASeq) {
  EventLog<std::string> log(10);
  EXPECT_EQ(log.last_seq(), 0);
  EXPECT_EQ(log.Append(Named), 1);
  EXPECT_EQ(log.Append(Named), 2);
  EXPECT_EQ(log.Append(Named), 3);
  const auto batch = log.Wait(1, absl::ZeroDuration());
  EXPECT_THAT(batch.events, ElementsAre("e2", "e3"));
  EXPECT_EQ(batch.last_seq, 3);
  EXPECT_FALSE(batch.stopped);
}

TEST(EventLogTest, KeepsOnlyTheNewestCapacityEvents) {
  EventLog<std::string> log(2);
  for (int i = 0; i < 5; ++i) log.Append(Named);
  // A reader that fell behind gets what is still kept; the gap shows.
  const auto batch = log.Wait(0, absl::ZeroDuration());
  EXPECT_THAT(batch.events, ElementsAre("e4", "e5"));
  EXPECT_EQ(batch.last_seq, 5);
}

TEST(EventLogTest, WaitTimesOutWithNothingNewAndWakesOnAnAppend) {
  EventLog<std::string> log(4);
  log.Append(Named);
  const auto none = log.Wait(1, absl::Milliseconds(20));
  EXPECT_THAT(none.events, IsEmpty());
  EXPECT_EQ(none.last_seq, 1);
  // The append comes while the reader waits (most likely: if it comes
  // first, the reader finds it at once, and the test passes all the same).
  std::thread writer([&log] {
    absl::SleepFor(absl::Milliseconds(50));
    log.Append(Named);
  });
  const auto woken = log.Wait(1, absl::Seconds(60));
  writer.join();
  EXPECT_THAT(woken.events, ElementsAre("e2"));
}

TEST(EventLogTest, ResumePointTreatsZeroAndUnknownSeqsAsNow) {
  EventLog<std::string> log(4);
  for (int i = 0; i < 3; ++i) log.Append(Named);
  EXPECT_EQ(log.ResumePoint(0), 3);
  EXPECT_EQ(log.ResumePoint(2), 2);
  EXPECT_EQ(log.ResumePoint(99), 3);  // from an earlier process
}

TEST(EventLogTest, StopWakesReadersAndRefusesNewEvents) {
  EventLog<std::string> log(4);
  std::thread stopper([&log] {
    absl::SleepFor(absl::Milliseconds(50));  // while the reader waits, most likely (as above)
    log.Stop();
  });
  const absl::Time start = absl::Now();
  const auto batch = log.Wait(0, absl::Seconds(30));
  stopper.join();
  EXPECT_TRUE(batch.stopped);
  EXPECT_LT(absl::Now() - start, absl::Seconds(10));
  EXPECT_EQ(log.Append(Named), 0);
  EXPECT_EQ(log.last_seq(), 0);
}

}  // namespace
}  // namespace forklane::services
