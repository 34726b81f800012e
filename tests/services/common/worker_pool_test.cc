// The worker pool (services/common/worker_pool.h): tasks run in the order
// they were posted (one thread: strictly one after the other), several
// threads run them at once, and the destructor runs what is still queued
// before it returns (the fleet monitor's links rely on it to finish).
#include "services/common/worker_pool.h"

#include <atomic>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "absl/time/time.h"
#include "gtest/gtest.h"

namespace forklane::services {
namespace {

TEST(WorkerPoolTest, OneThreadRunsTasksInTheOrderPosted) {
  absl::Mutex mu;
  std::vector<int> ran;
  {
    WorkerPool pool(1);
    for (int i = 0; i < 100; ++i) {
      pool.Post([&, i] {
        absl::MutexLock lock(&mu);
        ran.push_back(i);
      });
    }
  }  // the destructor runs what is queued
  std::vector<int> expected;
  for (int i = 0; i < 100; ++i) expected.push_back(i);
  EXPECT_EQ(ran, expected);
}

TEST(WorkerPoolTest, DestructorRunsWhatIsStillQueued) {
  std::atomic<int> ran{0};
  absl::Notification release;
  {
    WorkerPool pool(1);
    pool.Post([&] { release.WaitForNotificationWithTimeout(absl::Seconds(30)); });  // holds the thread
    for (int i = 0; i < 10; ++i) pool.Post([&] { ++ran; });
    EXPECT_EQ(ran.load(), 0);
    release.Notify();
  }
  EXPECT_EQ(ran.load(), 10);
}

TEST(WorkerPoolTest, ThreadsRunTasksAtOnce) {
  // Two tasks that each wait for the other: they finish only if both run at once.
  absl::Notification a_started, b_started;
  std::atomic<int> both{0};
  {
    WorkerPool pool(2);
    pool.Post([&] {
      a_started.Notify();
      if (b_started.WaitForNotificationWithTimeout(absl::Seconds(30))) ++both;
    });
    pool.Post([&] {
      b_started.Notify();
      if (a_started.WaitForNotificationWithTimeout(absl::Seconds(30))) ++both;
    });
  }
  EXPECT_EQ(both.load(), 2);
}

TEST(WorkerPoolTest, FewerThanOneThreadStartsOne) {
  std::atomic<bool> ran{false};
  {
    WorkerPool pool(0);
    pool.Post([&] { ran = true; });
  }
  EXPECT_TRUE(ran.load());
}

}  // namespace
}  // namespace forklane::services
