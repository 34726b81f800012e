// BackgroundTask: the task runs beside the caller, and the destructor tells
// it to stop and waits for it.
#include "services/common/background_task.h"

#include <atomic>
#include <functional>
#include <thread>

#include "gtest/gtest.h"
#include "tests/testing/wait.h"

namespace forklane::services {
namespace {

TEST(BackgroundTaskTest, RunsBesideTheCallerUntilItGoes) {
  std::atomic<bool> started{false};
  std::atomic<bool> stopped{false};
  {
    BackgroundTask task([&](const std::function<bool()>& stopping) {
      started = true;
      while (!stopping()) std::this_thread::yield();
      stopped = true;
    });
    ASSERT_TRUE(testing::WaitUntil([&] { return started.load(); }));
    EXPECT_FALSE(stopped) << "told to stop before it went";
  }
  EXPECT_TRUE(stopped) << "the destructor returned before the task ended";
}

TEST(BackgroundTaskTest, WarmingStopsWhenItGoes) {
  std::atomic<int> calls{0};
  std::atomic<bool> told{false};
  {
    auto warm = WarmStationTablesInBackground([&](const std::function<bool()>& stop) {
      ++calls;
      while (!stop()) std::this_thread::yield();
      told = true;
      return 0;
    });
    ASSERT_TRUE(testing::WaitUntil([&] { return calls.load() == 1; }));
  }
  EXPECT_TRUE(told);
  EXPECT_EQ(calls, 1);
}

}  // namespace
}  // namespace forklane::services
