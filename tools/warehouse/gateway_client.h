// -----------------------------------------------------------------------------
// File: gateway_client.h
// -----------------------------------------------------------------------------
//
// The REST side of the gateway as forklane-warehouse (and forklane-load) use it (the
// google.api.http bindings of proto/forklane/gateway/v1/gateway_service.proto,
// protobuf's canonical JSON): submit an order, list the orders (page by
// page), count them, read the fleet. Replies are parsed into the gateway's own messages, accepting both
// the lowerCamelCase and the proto field names and ignoring fields this
// build does not know. Plus a plain GET for the services' /metrics pages.
#ifndef FORKLANE_TOOLS_WAREHOUSE_GATEWAY_CLIENT_H_
#define FORKLANE_TOOLS_WAREHOUSE_GATEWAY_CLIENT_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"
#include "forklane/gateway/v1/gateway_service.pb.h"
#include "httplib.h"
#include "tools/warehouse/scenario.h"

namespace forklane::warehouse {

// The absl code of an HTTP status of the gateway (the gRPC code mapping of
// docs/api.md in reverse): 400 kInvalidArgument, 404 kNotFound, 409
// kAlreadyExists, 503 kUnavailable, other 4xx kFailedPrecondition, other 5xx
// kInternal.
absl::StatusCode HttpStatusToCode(int http_status);

// An error reply of the gateway as a Status: the gRPC code of its JSON body
// ({"code", "message", "details"}, docs/api.md) when it has one, else the
// code of the HTTP status; the message "<what>: HTTP <status>: <message of
// the JSON body, or the raw body>".
absl::Status HttpError(absl::string_view what, int http_status, absl::string_view body);

// An HTTP client of the gateway (or of a service's /metrics) as every
// Forklane tool makes one: these timeouts, and TCP_NODELAY (httplib sends a
// request's headers and body in two writes; without it the body waits for
// the server's delayed ACK, up to 40 ms a request).
httplib::Client GatewayHttpClient(const std::string& host, int port, absl::Duration read_timeout,
                                  absl::Duration connect_timeout = absl::Seconds(2));

// The JSON body of POST /v1/orders for `order` (one pallet, the request id
// as idempotency key).
std::string SubmitOrderJson(const OrderSpec& order);

class GatewayClient {
 public:
  GatewayClient(std::string host, int port) : host_(std::move(host)), port_(port) {}

  // POST /v1/orders. kUnavailable when the gateway answers 503 or cannot be
  // reached (the caller may retry: submission is idempotent).
  absl::StatusOr<gateway::v1::Order> SubmitOrder(const OrderSpec& order) const;
  // GET /v1/orders, page after page (AIP-158: page_size, page_token,
  // next_page_token): every order, in submission order; `state` (when not
  // UNSPECIFIED) keeps only the orders in that state.
  absl::StatusOr<std::vector<gateway::v1::Order>> ListOrders(
      allocation::v1::OrderState state = allocation::v1::ORDER_STATE_UNSPECIFIED) const;
  // GET /v1/orders:count: the orders by state, without listing them.
  absl::StatusOr<gateway::v1::OrderCounts> CountOrders() const;
  // GET /v1/fleet, by default in view BASIC (no routes: the launcher needs
  // the states, and a busy large fleet's routes outgrow a reply).
  absl::StatusOr<gateway::v1::Fleet> GetFleet(
      fleet::v1::ForkliftStatusView view = fleet::v1::FORKLIFT_STATUS_VIEW_BASIC) const;
  // POST /v1/faults with `fault_json` (docs/faults.md); the fault injected.
  absl::StatusOr<fleet::v1::Fault> InjectFault(const std::string& fault_json) const;

 private:
  const std::string host_;
  const int port_;
};

// GET http://`host`:`port``path`; the body of a 200 reply.
absl::StatusOr<std::string> HttpGetText(const std::string& host, int port, const std::string& path);

}  // namespace forklane::warehouse

#endif  // FORKLANE_TOOLS_WAREHOUSE_GATEWAY_CLIENT_H_
