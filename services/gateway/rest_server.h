// The gateway's REST front door (docs/api.md), on cpp-httplib. The route
// table is built at start-up from the google.api.http annotations of
// forklane.gateway.v1.Gateway in the compiled descriptors, so the .proto is
// the single source of truth for both APIs (the way Envoy's gRPC-JSON
// transcoder works; ../shared/ECOSYSTEM.md 2.1, 2.4):
//   * path templates with {field} variables and a ":verb" suffix;
//   * body "*": the JSON body is the request (protobuf's canonical JSON
//     mapping, unknown fields rejected); otherwise query parameters fill the
//     request's scalar fields by reflection (proto or JSON names; enums by
//     name; repeated fields by repeating the parameter);
//   * path variables set their fields last.
// Each request calls the GatewayService handler in-process and prints the
// reply as JSON (lowerCamelCase names, enums as names, defaults omitted).
// Errors carry the HTTP code of the gRPC status (ECOSYSTEM 1.5) and the body
// {"code": <gRPC code>, "message": "...", "details": []}; an unknown path is
// 404, a known path with another method 405. POST /v1/orders without a
// request_id takes the Idempotency-Key header, else a fresh id.
//
// The server-streaming WatchEvents is served as Server-Sent Events (ECOSYSTEM
// 2.3): frames "id: <seq>", "event: order|fleet|alert", "data: <Event JSON>",
// a ": keepalive" comment when idle, resumption from Last-Event-ID (or
// ?after_seq=).
//
// Metrics (besides the RPC metrics):
//   forklane_gateway_http_requests_total{route,method,code}      counter
//   forklane_gateway_http_request_duration_seconds{route,method} histogram
//   forklane_gateway_sse_clients                                 gauge
// where route is the path template ("/v1/orders/{id}", "unmatched" for an
// unknown path) and code the HTTP status.
#ifndef FORKLANE_SERVICES_GATEWAY_REST_SERVER_H_
#define FORKLANE_SERVICES_GATEWAY_REST_SERVER_H_

#include <cstddef>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "services/common/metrics.h"
#include "services/gateway/event_hub.h"
#include "services/gateway/gateway_service.h"

namespace forklane::services::gateway {

struct RestOptions {
  std::string listen = "127.0.0.1:0";  // host:port; port 0 picks a free one
  size_t max_body_bytes = 64 * 1024;   // larger bodies: 413
  int threads = 64;                    // each open SSE stream holds one
  int max_sse_clients = 48;            // beyond: 429, leaving threads for REST calls
  absl::Duration sse_keepalive = absl::Seconds(15);
  // How long a request's header and body may take to arrive (httplib's
  // default); a request that declares no body is served without waiting.
  absl::Duration read_timeout = absl::Seconds(5);
};

class RestServer {
 public:
  // Builds the route table, binds `options.listen` and starts serving.
  // kInternal for a google.api.http annotation it cannot serve (the message
  // names the method); kInvalidArgument for a malformed address;
  // kUnavailable when it cannot be bound. `service`, `hub` and `metrics`
  // must outlive the server.
  static absl::StatusOr<std::unique_ptr<RestServer>> Start(const RestOptions& options, GatewayService& service,
                                                           const EventHub& hub, Metrics& metrics);
  ~RestServer();  // Stop()
  RestServer(const RestServer&) = delete;
  RestServer& operator=(const RestServer&) = delete;

  int port() const { return port_; }
  // Ends every SSE stream (within a fraction of a second), stops taking
  // connections and joins the server's threads. Idempotent; callable from
  // any thread.
  void Stop();

 private:
  struct Impl;
  explicit RestServer(std::unique_ptr<Impl> impl);

  std::unique_ptr<Impl> impl_;
  int port_ = 0;
};

}  // namespace forklane::services::gateway

#endif  // FORKLANE_SERVICES_GATEWAY_REST_SERVER_H_
