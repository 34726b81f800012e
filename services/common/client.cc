#include "services/common/client.h"

#include <algorithm>
#include <climits>
#include <cstdint>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"

namespace forklane::services {
namespace {

// The deadline of each probe of WaitUntilServing (the time left, within
// these bounds), and its waits between probes (doubling from the first to the
// last). The floor keeps the last probe, made when little time is left, from
// failing on its own deadline instead of telling what the server said.
constexpr absl::Duration kWaitProbeTimeout = absl::Milliseconds(500);
constexpr absl::Duration kWaitProbeFloor = absl::Milliseconds(100);
constexpr absl::Duration kFirstPollWait = absl::Milliseconds(20);
constexpr absl::Duration kLastPollWait = absl::Milliseconds(250);

// Whole milliseconds for a channel argument, in [0, INT_MAX].
int Millis(absl::Duration d) {
  return static_cast<int>(std::clamp<int64_t>(absl::ToInt64Milliseconds(d), 0, INT_MAX));
}

bool IsSet(absl::Duration d) { return d > absl::ZeroDuration() && d != absl::InfiniteDuration(); }

}  // namespace

ChannelOptions LocalStartupChannelOptions() {
  ChannelOptions options;
  options.keepalive_time = absl::ZeroDuration();
  options.initial_reconnect_backoff = absl::Milliseconds(100);
  options.max_reconnect_backoff = absl::Milliseconds(500);
  options.min_connect_timeout = absl::Milliseconds(100);
  return options;
}

grpc::ChannelArguments ChannelArgumentsFor(const ChannelOptions& options) {
  grpc::ChannelArguments args;
  if (IsSet(options.keepalive_time)) {
    args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, Millis(options.keepalive_time));
    args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, Millis(options.keepalive_timeout));
    if (options.keepalive_permit_without_calls) args.SetInt(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  }
  if (options.max_pings_without_data >= 0) {
    args.SetInt(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, options.max_pings_without_data);
  }
  if (IsSet(options.initial_reconnect_backoff)) {
    args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, Millis(options.initial_reconnect_backoff));
  }
  if (IsSet(options.max_reconnect_backoff)) {
    args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, Millis(options.max_reconnect_backoff));
  }
  if (IsSet(options.min_connect_timeout)) {
    args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, Millis(options.min_connect_timeout));
  }
  if (options.own_connection) args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  if (!options.retries) args.SetInt(GRPC_ARG_ENABLE_RETRIES, 0);
  return args;
}

std::shared_ptr<grpc::Channel> MakeChannel(const std::string& target, const ChannelOptions& options) {
  return grpc::CreateCustomChannel(target, grpc::InsecureChannelCredentials(), ChannelArgumentsFor(options));
}

std::unique_ptr<grpc::ClientContext> DeadlineContext(absl::Duration timeout, absl::Time not_after) {
  auto context = std::make_unique<grpc::ClientContext>();
  const absl::Time deadline = std::min(absl::Now() + timeout, not_after);
  // No deadline is gRPC's default; ToChronoTime(InfiniteFuture()) would say
  // the same as time_point::max().
  if (deadline != absl::InfiniteFuture()) context->set_deadline(absl::ToChronoTime(deadline));
  return context;
}

HealthClient::HealthClient(std::string target, const ChannelOptions& options)
    : target_(std::move(target)), stub_(::grpc::health::v1::Health::NewStub(MakeChannel(target_, options))) {}

std::string HealthClient::Describe(absl::string_view service) const {
  return service.empty() ? target_ : absl::StrCat(target_, " service ", service);
}

absl::StatusOr<HealthClient::ServingStatus> HealthClient::Check(absl::string_view service,
                                                                absl::Duration timeout) const {
  ::grpc::health::v1::HealthCheckRequest request;
  request.set_service(std::string(service));
  ::grpc::health::v1::HealthCheckResponse response;
  const std::unique_ptr<grpc::ClientContext> context = DeadlineContext(timeout);
  const grpc::Status status = stub_->Check(context.get(), request, &response);
  if (!status.ok()) {
    return absl::Status(static_cast<absl::StatusCode>(status.error_code()),
                        absl::StrCat("health check of ", Describe(service), " failed: ", status.error_message()));
  }
  return response.status();
}

absl::Status HealthClient::Probe(absl::string_view service, absl::Duration timeout) const {
  const absl::StatusOr<ServingStatus> status = Check(service, timeout);
  if (!status.ok()) {
    return absl::UnavailableError(
        absl::StrCat(status.status().message(), " (", absl::StatusCodeToString(status.status().code()), ")"));
  }
  if (*status != ::grpc::health::v1::HealthCheckResponse::SERVING) {
    return absl::UnavailableError(absl::StrCat(
        Describe(service), " is ", ::grpc::health::v1::HealthCheckResponse::ServingStatus_Name(*status)));
  }
  return absl::OkStatus();
}

absl::Status HealthClient::WaitUntilServing(absl::string_view service, absl::Duration limit) const {
  const absl::Time end = absl::Now() + limit;
  absl::Duration wait = kFirstPollWait;
  while (true) {
    const absl::Duration budget = std::clamp(end - absl::Now(), kWaitProbeFloor, kWaitProbeTimeout);
    const absl::Status probe = Probe(service, budget);
    if (probe.ok()) return probe;
    const absl::Duration left = end - absl::Now();
    if (left <= absl::ZeroDuration()) {
      return absl::DeadlineExceededError(absl::StrCat(Describe(service), " not SERVING within ",
                                                      absl::FormatDuration(limit), ": ", probe.message()));
    }
    absl::SleepFor(std::min(wait, left));
    wait = std::min(2 * wait, kLastPollWait);
  }
}

}  // namespace forklane::services
