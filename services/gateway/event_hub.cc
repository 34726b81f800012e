#include "services/gateway/event_hub.h"

#include <algorithm>
#include <string>
#include <utility>

#include "services/gateway/convert.h"
#include "spdlog/spdlog.h"

namespace forklane::services::gateway {
namespace {

// A stream that lasted this long was up: the next reconnect starts again
// from the initial backoff.
constexpr absl::Duration kHealthyStream = absl::Seconds(1);

}  // namespace

EventHub::EventHub(std::shared_ptr<allocation_v1::TaskAllocation::StubInterface> allocation,
                   std::shared_ptr<fleet_v1::FleetMonitor::StubInterface> fleet, EventHubOptions options)
    : allocation_(std::move(allocation)), fleet_(std::move(fleet)), options_(options), events_(options.capacity) {}

EventHub::~EventHub() { Stop(); }

void EventHub::Start() {
  absl::MutexLock lock(&mu_);
  if (started_ || stopped_) return;
  started_ = true;
  if (allocation_ != nullptr) threads_.emplace_back([this] { WatchOrders(); });
  if (fleet_ != nullptr) threads_.emplace_back([this] { WatchFleet(); });
}

void EventHub::Stop() {
  events_.Stop();
  std::vector<std::thread> threads;
  {
    absl::MutexLock lock(&mu_);
    stopped_ = true;
    for (grpc::ClientContext* context : streams_) context->TryCancel();
    threads.swap(threads_);
  }
  for (std::thread& t : threads) t.join();
}

void EventHub::Publish(gateway_v1::Event event) {
  events_.Append([&event](int64_t seq) {
    event.set_seq(seq);
    return std::move(event);
  });
}

bool EventHub::BeginStream(grpc::ClientContext* context) {
  absl::MutexLock lock(&mu_);
  if (stopped_) return false;
  streams_.push_back(context);
  return true;
}

void EventHub::EndStream(grpc::ClientContext* context) {
  absl::MutexLock lock(&mu_);
  streams_.erase(std::remove(streams_.begin(), streams_.end(), context), streams_.end());
}

bool EventHub::Backoff(absl::Duration& backoff) {
  absl::MutexLock lock(&mu_);
  auto stopped = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopped_; };
  mu_.AwaitWithTimeout(absl::Condition(&stopped), backoff);
  backoff = std::min(backoff * 2, options_.max_backoff);
  return !stopped_;
}

template <typename Update>
void EventHub::Subscribe(absl::string_view name, const OpenFn<Update>& open,
                         const std::function<void(const Update&)>& on_update) {
  absl::Duration backoff = options_.initial_backoff;
  do {
    grpc::ClientContext context;
    if (!BeginStream(&context)) return;
    const absl::Time start = absl::Now();
    std::unique_ptr<grpc::ClientReaderInterface<Update>> reader = open(&context);
    Update update;
    bool received = false;
    while (reader->Read(&update)) {
      received = true;
      on_update(update);
    }
    const grpc::Status status = reader->Finish();
    EndStream(&context);
    spdlog::debug("subscription ended stream={} code={} message=\"{}\"", std::string(name),
                  static_cast<int>(status.error_code()), status.error_message());
    if (received || absl::Now() - start >= kHealthyStream) backoff = options_.initial_backoff;
  } while (Backoff(backoff));
}

void EventHub::WatchOrders() {
  int64_t after_seq = 0;  // allocation's seq of the last update received
  Subscribe<allocation_v1::OrderUpdate>(
      "allocation.WatchOrders",
      [this, &after_seq](grpc::ClientContext* context) {
        allocation_v1::WatchOrdersRequest request;
        request.set_after_seq(after_seq);
        return allocation_->WatchOrders(context, request);
      },
      [this, &after_seq](const allocation_v1::OrderUpdate& update) {
        after_seq = update.seq();
        Publish(EventFromOrder(update.order()));
      });
}

void EventHub::WatchFleet() {
  Subscribe<fleet_v1::FleetEvent>(
      "fleet.WatchFleet",
      [this](grpc::ClientContext* context) { return fleet_->WatchFleet(context, fleet_v1::WatchFleetRequest()); },
      [this](const fleet_v1::FleetEvent& event) { Publish(EventFromFleet(event)); });
}

}  // namespace forklane::services::gateway
