// The client side of every Forklane process, made one way: channels to a
// peer (keepalive and reconnect settings), call contexts with a deadline, and
// the standard health probe (grpc.health.v1.Health/Check). The server side is
// ServerRunner (server_runner.h), which accepts the pings these channels send.
#ifndef FORKLANE_SERVICES_COMMON_CLIENT_H_
#define FORKLANE_SERVICES_COMMON_CLIENT_H_

#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/channel.h"
#include "grpcpp/client_context.h"
#include "grpcpp/support/channel_arguments.h"

namespace forklane::services {

// How a client channel watches its connection and reconnects. The defaults
// are those of the channels between Forklane services: while a call is open
// and the connection has been quiet for 10 s, ping the peer, and close the
// connection when the ping is not answered within 5 s (so a dead peer shows
// within about 15 s and the channel reconnects). ServerRunner accepts client
// pings every 5 s, so keepalive_time must stay >= 5 s. A zero reconnect field
// keeps gRPC's default; gRPC raises a reconnect value under 0.1 s to 0.1 s.
struct ChannelOptions {
  // Quiet time on the connection before a keepalive ping. Zero or infinite:
  // no pings (gRPC's default for clients). GRPC_ARG_KEEPALIVE_TIME_MS.
  absl::Duration keepalive_time = absl::Seconds(10);
  // How long a ping may go unanswered before the connection is closed.
  // GRPC_ARG_KEEPALIVE_TIMEOUT_MS; unused without keepalive_time.
  absl::Duration keepalive_timeout = absl::Seconds(5);
  // Ping even while no call is open (a long-lived link that must notice a
  // dead peer between streams). GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS.
  bool keepalive_permit_without_calls = false;
  // Pings allowed without a data frame in between: -1 keeps gRPC's default
  // (2; further pings wait until data is sent), 0 means no limit.
  // GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA.
  int max_pings_without_data = -1;
  // Wait after the first failed connection attempt (gRPC: 1 s, then x1.6 with
  // jitter each time). GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS.
  absl::Duration initial_reconnect_backoff = absl::ZeroDuration();
  // Longest wait between connection attempts (gRPC: 120 s).
  // GRPC_ARG_MAX_RECONNECT_BACKOFF_MS.
  absl::Duration max_reconnect_backoff = absl::ZeroDuration();
  // The time one connection attempt is given (gRPC: 20 s). gRPC names this
  // GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, but in gRPC 1.51 it is the minimum
  // connect timeout, not a wait between attempts.
  absl::Duration min_connect_timeout = absl::ZeroDuration();
  // A TCP connection of this channel's own, not shared with other channels
  // of the process to the same target (gRPC shares one by default): a load
  // generator playing many forklifts opens one connection per forklift, as
  // one process per forklift would. GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL.
  bool own_connection = false;
  // gRPC's retry filter (on by default in 1.51). For a long-lived stream it
  // is a leak: until the server's first message commits the call, each
  // batch sent leaves its bookkeeping in the call's arena, which is freed
  // only when the call ends (forklane-load's idle forklifts, never answered,
  // grew by 6 KB/s each at 10 reports/s). Channels that carry a forklift's
  // stream turn it off. GRPC_ARG_ENABLE_RETRIES.
  bool retries = true;
};

// For a client that waits for servers starting on this machine: no
// keepalive, and a refused connection is tried again after 0.1 s (at most
// 0.5 s) instead of gRPC's 1 s and more, with 0.1 s per attempt.
ChannelOptions LocalStartupChannelOptions();

// The gRPC channel arguments of `options` (durations in whole milliseconds,
// clamped to INT_MAX). MakeChannel uses them; tests read them back.
grpc::ChannelArguments ChannelArgumentsFor(const ChannelOptions& options);

// An insecure (plaintext) channel to `target` ("host:port", or any gRPC
// target name). Never fails: the channel connects lazily, and a peer that is
// not there shows as UNAVAILABLE on the calls.
std::shared_ptr<grpc::Channel> MakeChannel(const std::string& target,
                                           const ChannelOptions& options = ChannelOptions());

// A context for one call that gRPC ends with DEADLINE_EXCEEDED `timeout`
// after now, or at `not_after` if that is sooner (the deadline of the call
// being served, so that a forwarded call never outlives it). Infinite timeout
// and not_after: no deadline (for a stream that lives as long as its
// process). The context must outlive the call (and a stream's last Finish).
std::unique_ptr<grpc::ClientContext> DeadlineContext(absl::Duration timeout,
                                                     absl::Time not_after = absl::InfiniteFuture());

// A client of one server's standard health service, over its own channel.
// `service` is a fully qualified service name ("forklane.routing.v1.Routing")
// or "" for the whole server (ServerRunner reports both).
class HealthClient {
 public:
  using ServingStatus = ::grpc::health::v1::HealthCheckResponse::ServingStatus;

  explicit HealthClient(std::string target, const ChannelOptions& options = ChannelOptions());

  const std::string& target() const { return target_; }

  // One Check call with a deadline of `timeout`: the status the server
  // reports (SERVING, NOT_SERVING, UNKNOWN). Errors: the call's, with gRPC's
  // code (UNAVAILABLE when nothing answers, DEADLINE_EXCEEDED, NOT_FOUND for
  // a service name the server does not know) and a message naming the target
  // and the service.
  absl::StatusOr<ServingStatus> Check(absl::string_view service, absl::Duration timeout) const;

  // One Check call: OK when SERVING. kUnavailable otherwise, naming the target
  // and the service, and either the reported status or the failed call's code
  // and message.
  absl::Status Probe(absl::string_view service, absl::Duration timeout) const;

  // Probes until SERVING or until `limit` has passed: each probe has a
  // deadline of the time left, but at least 0.1 s and at most 0.5 s (so the
  // last may end up to 0.1 s after `limit`), and the waits between probes
  // grow from 20 ms to 250 ms. OK once SERVING; kDeadlineExceeded naming the
  // target and the last probe's error otherwise.
  absl::Status WaitUntilServing(absl::string_view service, absl::Duration limit) const;

 private:
  // "<target>" or "<target> service <service>", for messages.
  std::string Describe(absl::string_view service) const;

  std::string target_;
  std::unique_ptr<::grpc::health::v1::Health::Stub> stub_;
};

}  // namespace forklane::services

#endif  // FORKLANE_SERVICES_COMMON_CLIENT_H_
