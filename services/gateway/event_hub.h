// The gateway's event hub: one background subscription to task allocation's
// WatchOrders and one to the fleet monitor's WatchFleet, fanned into a single
// bounded ring of gateway Events numbered by a gateway-wide increasing seq
// (1, 2, ...). Readers (the gRPC WatchEvents stream, the REST SSE stream)
// wait on it and resume from any seq still kept.
//
// Each subscription reconnects with exponential backoff when its stream ends
// or the service behind it is not up yet. Allocation's stream is resumed
// after the last order update seen (its after_seq), so a dropped link loses
// no order change that allocation still keeps; the fleet monitor's stream
// has no resume, so fleet events while it is down are lost.
#ifndef FORKLANE_SERVICES_GATEWAY_EVENT_HUB_H_
#define FORKLANE_SERVICES_GATEWAY_EVENT_HUB_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "forklane/allocation/v1/allocation_service.grpc.pb.h"
#include "forklane/fleet/v1/fleet_monitor_service.grpc.pb.h"
#include "forklane/gateway/v1/gateway_service.pb.h"
#include "grpcpp/client_context.h"
#include "services/common/event_log.h"

namespace forklane::services::gateway {

struct EventHubOptions {
  size_t capacity = 4096;  // events kept for late readers and resumes
  absl::Duration initial_backoff = absl::Milliseconds(100);
  absl::Duration max_backoff = absl::Seconds(5);
};

class EventHub {
 public:
  // Either stub may be null: that source is then not subscribed.
  EventHub(std::shared_ptr<::forklane::allocation::v1::TaskAllocation::StubInterface> allocation,
           std::shared_ptr<::forklane::fleet::v1::FleetMonitor::StubInterface> fleet,
           EventHubOptions options = {});
  ~EventHub();  // Stop()
  EventHub(const EventHub&) = delete;
  EventHub& operator=(const EventHub&) = delete;

  // Starts both subscriptions (once).
  void Start() ABSL_LOCKS_EXCLUDED(mu_);
  // Ends the subscriptions and wakes every reader for good. Idempotent.
  void Stop() ABSL_LOCKS_EXCLUDED(mu_);

  // Numbers `event` (its seq) and keeps it, dropping the oldest beyond the
  // capacity. Ignored once stopped.
  void Publish(::forklane::gateway::v1::Event event);

  // The seq of the newest event, 0 before the first.
  int64_t last_seq() const { return events_.last_seq(); }
  // Where a reader asking for the events after `after_seq` starts: 0 means
  // "only new events" (the newest seq now), as does a seq not issued yet (a
  // client resuming with an id from an earlier gateway process).
  int64_t ResumePoint(int64_t after_seq) const { return events_.ResumePoint(after_seq); }

  using Batch = EventLog<::forklane::gateway::v1::Event>::Batch;
  // The kept events with seq > `after_seq`; when there are none, waits up to
  // `timeout` for one. Events dropped from the ring before they were read are
  // skipped (the seq of the first event returned shows the gap).
  Batch Wait(int64_t after_seq, absl::Duration timeout) const { return events_.Wait(after_seq, timeout); }

 private:
  template <typename Update>
  using OpenFn = std::function<std::unique_ptr<grpc::ClientReaderInterface<Update>>(grpc::ClientContext*)>;

  // The subscription threads, each running Subscribe until Stop().
  void WatchOrders();
  void WatchFleet();
  // Opens the stream, hands every update to `on_update` until it ends, then
  // reconnects after a backoff; returns once stopped. `name` is for logs.
  template <typename Update>
  void Subscribe(absl::string_view name, const OpenFn<Update>& open,
                 const std::function<void(const Update&)>& on_update);
  // Registers the context of the next stream so that Stop() can cancel it;
  // false once stopped.
  bool BeginStream(grpc::ClientContext* context) ABSL_LOCKS_EXCLUDED(mu_);
  void EndStream(grpc::ClientContext* context) ABSL_LOCKS_EXCLUDED(mu_);
  // Sleeps `backoff` (or until Stop()), then doubles it up to the maximum;
  // false once stopped.
  bool Backoff(absl::Duration& backoff) ABSL_LOCKS_EXCLUDED(mu_);

  std::shared_ptr<::forklane::allocation::v1::TaskAllocation::StubInterface> allocation_;
  std::shared_ptr<::forklane::fleet::v1::FleetMonitor::StubInterface> fleet_;
  const EventHubOptions options_;

  EventLog<::forklane::gateway::v1::Event> events_;

  mutable absl::Mutex mu_;  // the subscriptions
  bool started_ ABSL_GUARDED_BY(mu_) = false;
  bool stopped_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<grpc::ClientContext*> streams_ ABSL_GUARDED_BY(mu_);  // live subscription calls
  std::vector<std::thread> threads_ ABSL_GUARDED_BY(mu_);  // joined by Stop, outside mu_
};

}  // namespace forklane::services::gateway

#endif  // FORKLANE_SERVICES_GATEWAY_EVENT_HUB_H_
