// A task that runs in a thread of its own beside a service's work, told to
// stop and joined when the object goes: work a service does at its start
// without holding up its first requests (the station tables of routing and
// allocation).
#ifndef FORKLANE_SERVICES_COMMON_BACKGROUND_TASK_H_
#define FORKLANE_SERVICES_COMMON_BACKGROUND_TASK_H_

#include <atomic>
#include <functional>
#include <memory>
#include <thread>

#include "absl/functional/any_invocable.h"

namespace forklane::services {

class BackgroundTask {
 public:
  // Starts `task` at once; it is given a function that says when to stop,
  // and should return soon after it does.
  explicit BackgroundTask(absl::AnyInvocable<void(const std::function<bool()>& stopping) &&> task);
  // Tells the task to stop and waits for it.
  ~BackgroundTask();
  BackgroundTask(const BackgroundTask&) = delete;
  BackgroundTask& operator=(const BackgroundTask&) = delete;

 private:
  std::atomic<bool> stopping_{false};
  std::thread thread_;
};

// The service's WarmStationTables (`warm`) in the background; logs how many
// goals it made and how long it took.
using WarmTables = std::function<int(const std::function<bool()>& stop)>;
std::unique_ptr<BackgroundTask> WarmStationTablesInBackground(WarmTables warm);

}  // namespace forklane::services

#endif  // FORKLANE_SERVICES_COMMON_BACKGROUND_TASK_H_
