// -----------------------------------------------------------------------------
// File: order_submitter.h
// -----------------------------------------------------------------------------
//
// Posting a scenario's orders to the gateway over a few connections at once.
// One at a time, the launcher posted about 22 orders per second: each POST
// waited for the previous reply, on a new connection. Here `connections`
// workers post at the same time, each on its own keep-alive connection, in a
// sliding window over the scenario's order: order i is sent only after every
// order up to i - connections has its answer. So the gateway receives them
// in file order up to the window (exactly in file order with one
// connection), and a slow or retried order holds the window, not the run.
//
// Retries are per order, as before: while the gateway answers 503 or cannot
// be reached (kUnavailable) the order is posted again after `retry_pause`,
// for up to `retry_for`; any other error ends that order's attempts at once.
// Submission is idempotent on the request id, so a retry never makes a
// second order.
#ifndef FORKLANE_TOOLS_WAREHOUSE_ORDER_SUBMITTER_H_
#define FORKLANE_TOOLS_WAREHOUSE_ORDER_SUBMITTER_H_

#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "forklane/gateway/v1/gateway_service.pb.h"
#include "tools/warehouse/scenario.h"

namespace forklane::warehouse {

struct SubmitOptions {
  int connections = 4;  // >= 1: workers, each with its own connection
  absl::Duration retry_for = absl::Seconds(30);
  absl::Duration retry_pause = absl::Milliseconds(200);
};

// Posts one order; kUnavailable when it may be retried. One per worker, used
// by that worker only (it may keep its connection between calls).
using SubmitFn = std::function<absl::StatusOr<gateway::v1::Order>(const OrderSpec&)>;

// POST /v1/orders on one keep-alive connection to `host`:`port`, with the
// replies of GatewayClient::SubmitOrder (gateway_client.h).
SubmitFn KeepAliveSubmitter(const std::string& host, int port);

class OrderSubmitter {
 public:
  // Starts posting `orders` at once; `connect` makes each worker's SubmitFn.
  OrderSubmitter(std::vector<OrderSpec> orders, const std::function<SubmitFn()>& connect,
                 SubmitOptions options);
  // Cancels what is left and joins the workers.
  ~OrderSubmitter();
  OrderSubmitter(const OrderSubmitter&) = delete;
  OrderSubmitter& operator=(const OrderSubmitter&) = delete;

  // Waits up to `timeout` for every order to have its answer; true then.
  bool Wait(absl::Duration timeout);
  // Sends no further order and stops retrying; the orders not answered get
  // kCancelled. Returns when the workers have stopped.
  void Cancel();

  // After Wait returned true, or after Cancel: per order, in the order given,
  // OK when the gateway accepted it, else the last error.
  std::vector<absl::Status> statuses() const;
  int submitted() const;

 private:
  void Work(SubmitFn submit);
  absl::Status SubmitOne(const SubmitFn& submit, const OrderSpec& order);

  const std::vector<OrderSpec> orders_;
  const SubmitOptions options_;
  mutable std::mutex mu_;
  std::condition_variable changed_;
  size_t next_ = 0;        // the next order to take
  size_t first_open_ = 0;  // every order before it has its answer
  size_t answered_ = 0;
  bool cancelled_ = false;
  std::vector<bool> done_;
  std::vector<absl::Status> statuses_;
  std::vector<std::thread> workers_;
};

}  // namespace forklane::warehouse

#endif  // FORKLANE_TOOLS_WAREHOUSE_ORDER_SUBMITTER_H_
