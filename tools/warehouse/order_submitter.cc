// Concurrent, windowed order posting (see order_submitter.h).
#include "tools/warehouse/order_submitter.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "google/protobuf/util/json_util.h"
#include "httplib.h"
#include "tools/warehouse/gateway_client.h"

namespace forklane::warehouse {

SubmitFn KeepAliveSubmitter(const std::string& host, int port) {
  auto client = std::make_shared<httplib::Client>(host, port);
  client->set_keep_alive(true);
  client->set_connection_timeout(2, 0);
  client->set_read_timeout(10, 0);
  return [client](const OrderSpec& order) -> absl::StatusOr<gateway::v1::Order> {
    const std::string what = absl::StrCat("POST /v1/orders ", order.request_id);
    const httplib::Result result = client->Post("/v1/orders", SubmitOrderJson(order), "application/json");
    if (!result) {
      return absl::UnavailableError(
          absl::StrCat(what, ": no reply from the gateway (", httplib::to_string(result.error()), ")"));
    }
    if (result->status != 200) return HttpError(what, result->status, result->body);
    gateway::v1::Order reply;
    google::protobuf::util::JsonParseOptions options;
    options.ignore_unknown_fields = true;
    const auto parsed = google::protobuf::util::JsonStringToMessage(result->body, &reply, options);
    if (!parsed.ok()) {
      return absl::InternalError(absl::StrCat(what, ": unreadable reply: ", std::string(parsed.message())));
    }
    return reply;
  };
}

OrderSubmitter::OrderSubmitter(std::vector<OrderSpec> orders, const std::function<SubmitFn()>& connect,
                               SubmitOptions options)
    : orders_(std::move(orders)),
      options_(options),
      done_(orders_.size(), false),
      statuses_(orders_.size(), absl::CancelledError("not sent: submission stopped")) {
  const int workers = std::max(1, std::min(options_.connections, static_cast<int>(orders_.size())));
  for (int w = 0; w < workers; ++w) workers_.emplace_back(&OrderSubmitter::Work, this, connect());
}

OrderSubmitter::~OrderSubmitter() { Cancel(); }

void OrderSubmitter::Cancel() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    cancelled_ = true;
  }
  changed_.notify_all();
  for (std::thread& worker : workers_) {
    if (worker.joinable()) worker.join();
  }
}

bool OrderSubmitter::Wait(absl::Duration timeout) {
  std::unique_lock<std::mutex> lock(mu_);
  return changed_.wait_for(lock, absl::ToChronoNanoseconds(timeout),
                           [this] { return answered_ == orders_.size(); });
}

std::vector<absl::Status> OrderSubmitter::statuses() const {
  std::lock_guard<std::mutex> lock(mu_);
  return statuses_;
}

int OrderSubmitter::submitted() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int>(std::count_if(statuses_.begin(), statuses_.end(), [](const absl::Status& s) { return s.ok(); }));
}

void OrderSubmitter::Work(SubmitFn submit) {
  const size_t window = static_cast<size_t>(std::max(1, options_.connections));
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    changed_.wait(lock, [&] { return cancelled_ || next_ >= orders_.size() || next_ < first_open_ + window; });
    if (cancelled_ || next_ >= orders_.size()) return;
    const size_t i = next_++;
    lock.unlock();
    absl::Status status = SubmitOne(submit, orders_[i]);
    lock.lock();
    statuses_[i] = std::move(status);
    done_[i] = true;
    ++answered_;
    while (first_open_ < orders_.size() && done_[first_open_]) ++first_open_;
    changed_.notify_all();
  }
}

absl::Status OrderSubmitter::SubmitOne(const SubmitFn& submit, const OrderSpec& order) {
  const absl::Time give_up = absl::Now() + options_.retry_for;
  while (true) {
    const absl::StatusOr<gateway::v1::Order> reply = submit(order);
    if (reply.ok()) return absl::OkStatus();
    if (reply.status().code() != absl::StatusCode::kUnavailable || absl::Now() >= give_up) return reply.status();
    std::unique_lock<std::mutex> lock(mu_);
    if (changed_.wait_for(lock, absl::ToChronoNanoseconds(options_.retry_pause), [this] { return cancelled_; })) {
      return reply.status();
    }
  }
}

}  // namespace forklane::warehouse
