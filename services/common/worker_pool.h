// A fixed set of threads that run posted tasks in the order they were posted,
// for work that must not run on gRPC's callback threads because it blocks
// (calls to other services, a lock held by a slow caller): a callback reactor
// posts its handling here and carries on when the task is done.
//
// Thread-safe. The destructor runs what is queued, then joins the threads:
// whatever a task refers to must outlive the pool, and nothing may post once
// the destructor has started.
#ifndef FORKLANE_SERVICES_COMMON_WORKER_POOL_H_
#define FORKLANE_SERVICES_COMMON_WORKER_POOL_H_

#include <deque>
#include <thread>
#include <vector>

#include "absl/functional/any_invocable.h"
#include "absl/synchronization/mutex.h"

namespace forklane::services {

class WorkerPool {
 public:
  // Starts `threads` threads (at least one).
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  void Post(absl::AnyInvocable<void() &&> task);

 private:
  void Run();

  absl::Mutex mu_;
  std::deque<absl::AnyInvocable<void() &&>> tasks_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;
};

}  // namespace forklane::services

#endif  // FORKLANE_SERVICES_COMMON_WORKER_POOL_H_
