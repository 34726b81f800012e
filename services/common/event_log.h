// A bounded, numbered log of events that readers wait on: what every event
// stream of the services serves (task allocation's WatchOrders, the fleet
// monitor's WatchFleet, the gateway's WatchEvents and /v1/events).
//
// Events get the sequence numbers 1, 2, ... in the order they are appended;
// the newest `capacity` are kept, so a reader that fell behind, or resumes
// after a reconnection, gets every event it missed that is still kept. A
// reader waits (with a timeout, so that it can notice a cancelled call) until
// there is something after the last seq it has seen. Stop() wakes every
// reader for good. Thread-safe.
#ifndef FORKLANE_SERVICES_COMMON_EVENT_LOG_H_
#define FORKLANE_SERVICES_COMMON_EVENT_LOG_H_

#include <algorithm>
#include <cstdint>
#include <deque>
#include <utility>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace forklane::services {

template <typename T>
class EventLog {
 public:
  explicit EventLog(size_t capacity) : capacity_(std::max<size_t>(capacity, 1)) {}

  // Appends `make(seq)` under its new seq and returns the seq; after Stop()
  // nothing is appended and 0 is returned. `make` runs under the log's lock:
  // keep it to building the event.
  template <typename Make>
  int64_t Append(Make make) ABSL_LOCKS_EXCLUDED(mu_) {
    absl::MutexLock lock(&mu_);
    if (stopped_) return 0;
    const int64_t seq = ++last_seq_;
    events_.push_back(make(seq));
    if (events_.size() > capacity_) events_.pop_front();
    return seq;
  }

  // The seq of the newest event, 0 before the first.
  int64_t last_seq() const ABSL_LOCKS_EXCLUDED(mu_) {
    absl::MutexLock lock(&mu_);
    return last_seq_;
  }

  // Where a reader that asks for the events after `after_seq` starts: 0, or
  // a seq not issued yet (a client resuming with a seq of an earlier
  // process), mean "only new events": the newest seq now.
  int64_t ResumePoint(int64_t after_seq) const ABSL_LOCKS_EXCLUDED(mu_) {
    absl::MutexLock lock(&mu_);
    return after_seq <= 0 || after_seq > last_seq_ ? last_seq_ : after_seq;
  }

  struct Batch {
    std::vector<T> events;  // oldest first
    int64_t last_seq = 0;   // the seq of the last event returned (or `after_seq` when none)
    bool stopped = false;   // the log is stopped: stop reading
  };
  // The kept events with seq > `after_seq`; when there are none, waits up to
  // `timeout` for one. Events dropped before they were read are skipped.
  Batch Wait(int64_t after_seq, absl::Duration timeout) const ABSL_LOCKS_EXCLUDED(mu_) {
    absl::MutexLock lock(&mu_);
    auto ready = [this, after_seq]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopped_ || last_seq_ > after_seq; };
    mu_.AwaitWithTimeout(absl::Condition(&ready), timeout);
    Batch batch;
    batch.stopped = stopped_;
    batch.last_seq = std::max(after_seq, last_seq_);
    if (stopped_) return batch;
    const int64_t first = last_seq_ - static_cast<int64_t>(events_.size()) + 1;  // seq of events_.front()
    for (int64_t seq = std::max(after_seq + 1, first); seq <= last_seq_; ++seq) {
      batch.events.push_back(events_[static_cast<size_t>(seq - first)]);
    }
    return batch;
  }

  void Stop() ABSL_LOCKS_EXCLUDED(mu_) {
    absl::MutexLock lock(&mu_);
    stopped_ = true;
  }

 private:
  const size_t capacity_;
  mutable absl::Mutex mu_;
  std::deque<T> events_ ABSL_GUARDED_BY(mu_);  // seqs last_seq_ - size + 1 .. last_seq_
  int64_t last_seq_ ABSL_GUARDED_BY(mu_) = 0;
  bool stopped_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace forklane::services

#endif  // FORKLANE_SERVICES_COMMON_EVENT_LOG_H_
