#include "services/common/background_task.h"

#include <utility>

#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "spdlog/spdlog.h"

namespace forklane::services {

BackgroundTask::BackgroundTask(absl::AnyInvocable<void(const std::function<bool()>& stopping) &&> task)
    : thread_([this, task = std::move(task)]() mutable {
        std::move(task)([this] { return stopping_.load(); });
      }) {}

BackgroundTask::~BackgroundTask() {
  stopping_ = true;
  thread_.join();
}

std::unique_ptr<BackgroundTask> WarmStationTablesInBackground(WarmTables warm) {
  return std::make_unique<BackgroundTask>([warm = std::move(warm)](const std::function<bool()>& stopping) {
    const absl::Time began = absl::Now();
    const int made = warm(stopping);
    spdlog::info("station tables made goals={} seconds={:.2f}", made, absl::ToDoubleSeconds(absl::Now() - began));
  });
}

}  // namespace forklane::services
