#include "services/common/client.h"

#include <chrono>
#include <future>
#include <map>
#include <memory>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "gtest/gtest.h"
#include "services/common/server_runner.h"
#include "tests/testing/free_port.h"
#include "tests/testing/status_matchers.h"

namespace forklane::services {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::IsOkAndHolds;
using ::forklane::testing::StatusIs;
using ::grpc::health::v1::HealthCheckResponse;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::Pair;
using ::testing::UnorderedElementsAre;

constexpr char kName[] = "forklane.test.v1.Thing";

// The integer arguments of `options`' channel, by key (the user agent, a
// string gRPC always adds, left out).
std::map<std::string, int> IntArgs(const ChannelOptions& options) {
  const grpc::ChannelArguments args = ChannelArgumentsFor(options);
  grpc_channel_args c_args;
  args.SetChannelArgs(&c_args);
  std::map<std::string, int> ints;
  for (size_t i = 0; i < c_args.num_args; ++i) {
    if (c_args.args[i].type == GRPC_ARG_INTEGER) ints[c_args.args[i].key] = c_args.args[i].value.integer;
  }
  return ints;
}

// A server of nothing but the standard health service (ServerRunner's),
// NOT_SERVING until a test says otherwise.
class ClientTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<std::unique_ptr<ServerRunner>> server = ServerRunner::Start({"127.0.0.1:0", {kName}}, {});
    ASSERT_THAT(server, IsOk());
    server_ = *std::move(server);
  }

  std::unique_ptr<ServerRunner> server_;
};

TEST(ChannelOptionsTest, DefaultsAreTheServicesKeepalive) {
  EXPECT_THAT(IntArgs(ChannelOptions()),
              UnorderedElementsAre(Pair(GRPC_ARG_KEEPALIVE_TIME_MS, 10000), Pair(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 5000)));
}

TEST(ChannelOptionsTest, SetsEveryFieldGiven) {
  ChannelOptions options;
  options.keepalive_time = absl::Seconds(20);
  options.keepalive_timeout = absl::Milliseconds(2500);
  options.keepalive_permit_without_calls = true;
  options.max_pings_without_data = 0;
  options.initial_reconnect_backoff = absl::Milliseconds(200);
  options.max_reconnect_backoff = absl::Seconds(5);
  options.min_connect_timeout = absl::Milliseconds(300);
  options.own_connection = true;
  EXPECT_THAT(IntArgs(options), UnorderedElementsAre(Pair(GRPC_ARG_KEEPALIVE_TIME_MS, 20000),
                                                     Pair(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 2500),
                                                     Pair(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1),
                                                     Pair(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0),
                                                     Pair(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 200),
                                                     Pair(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 5000),
                                                     Pair(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 300),
                                                     Pair(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1)));
}

TEST(ChannelOptionsTest, NoKeepaliveTimeMeansNoKeepaliveArguments) {
  ChannelOptions options;
  options.keepalive_permit_without_calls = true;  // meaningless without pings
  options.keepalive_time = absl::ZeroDuration();
  EXPECT_THAT(IntArgs(options), IsEmpty());
  options.keepalive_time = absl::InfiniteDuration();
  EXPECT_THAT(IntArgs(options), IsEmpty());
}

TEST(ChannelOptionsTest, LocalStartupReconnectsQuicklyWithoutKeepalive) {
  EXPECT_THAT(IntArgs(LocalStartupChannelOptions()),
              UnorderedElementsAre(Pair(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100),
                                   Pair(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 500),
                                   Pair(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 100)));
}

TEST_F(ClientTest, AChannelWithKeepaliveCarriesACall) {
  ChannelOptions options;  // the forklift's: pings even between calls, unlimited
  options.keepalive_permit_without_calls = true;
  options.max_pings_without_data = 0;
  server_->SetServing(true);
  auto stub = grpc::health::v1::Health::NewStub(MakeChannel(server_->target(), options));
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(kName);
  HealthCheckResponse response;
  const grpc::Status status = stub->Check(DeadlineContext(absl::Seconds(10)).get(), request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(response.status(), HealthCheckResponse::SERVING);
}

TEST(DeadlineContextTest, DeadlineIsTheTimeoutFromNow) {
  const absl::Time before = absl::Now();
  const std::unique_ptr<grpc::ClientContext> context = DeadlineContext(absl::Seconds(7));
  const absl::Time after = absl::Now();
  const absl::Time deadline = absl::FromChrono(context->deadline());
  EXPECT_GE(deadline, before + absl::Seconds(7));
  EXPECT_LE(deadline, after + absl::Seconds(7));
}

TEST(DeadlineContextTest, AnEarlierNotAfterWins) {
  const absl::Time not_after = absl::Now() + absl::Seconds(2);
  EXPECT_EQ(absl::FromChrono(DeadlineContext(absl::Seconds(30), not_after)->deadline()),
            absl::FromChrono(absl::ToChronoTime(not_after)));
  // A later one changes nothing.
  const absl::Time before = absl::Now();
  const absl::Time deadline =
      absl::FromChrono(DeadlineContext(absl::Seconds(1), absl::Now() + absl::Hours(1))->deadline());
  EXPECT_GE(deadline, before + absl::Seconds(1));
  EXPECT_LT(deadline, before + absl::Seconds(30));
}

TEST(DeadlineContextTest, InfiniteTimeoutIsNoDeadline) {
  EXPECT_EQ(DeadlineContext(absl::InfiniteDuration())->deadline(), std::chrono::system_clock::time_point::max());
}

TEST_F(ClientTest, ProbeIsOkWhenServing) {
  server_->SetServing(true);
  const HealthClient health(server_->target());
  EXPECT_THAT(health.Probe("", absl::Seconds(10)), IsOk());
  EXPECT_THAT(health.Probe(kName, absl::Seconds(10)), IsOk());
  EXPECT_THAT(health.Check(kName, absl::Seconds(10)), IsOkAndHolds(HealthCheckResponse::SERVING));
}

TEST_F(ClientTest, ProbeIsUnavailableWhenNotServing) {
  server_->SetServing(true);
  server_->SetServing(false);
  const HealthClient health(server_->target());
  EXPECT_THAT(health.Check(kName, absl::Seconds(10)), IsOkAndHolds(HealthCheckResponse::NOT_SERVING));
  EXPECT_THAT(health.Probe(kName, absl::Seconds(10)),
              StatusIs(absl::StatusCode::kUnavailable,
                       AllOf(HasSubstr(server_->target()), HasSubstr(kName), HasSubstr("NOT_SERVING"))));
  EXPECT_THAT(health.Probe("", absl::Seconds(10)),
              StatusIs(absl::StatusCode::kUnavailable, AllOf(HasSubstr(server_->target()), HasSubstr("NOT_SERVING"))));
}

TEST_F(ClientTest, AnUnknownServiceNameIsNotFoundAndNotServing) {
  server_->SetServing(true);
  const HealthClient health(server_->target());
  EXPECT_THAT(health.Check("no.such.Service", absl::Seconds(10)),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("no.such.Service")));
  EXPECT_THAT(health.Probe("no.such.Service", absl::Seconds(10)),
              StatusIs(absl::StatusCode::kUnavailable, AllOf(HasSubstr("no.such.Service"), HasSubstr("NOT_FOUND"))));
}

TEST(HealthClientTest, NobodyListeningIsUnavailableAtOnce) {
  const std::string target = absl::StrCat("127.0.0.1:", forklane::testing::FreePort());
  const HealthClient health(target);
  const absl::Time start = absl::Now();
  // A refused connection fails the call long before its deadline.
  EXPECT_THAT(health.Check("", absl::Seconds(30)),
              StatusIs(absl::StatusCode::kUnavailable, HasSubstr("health check of " + target)));
  EXPECT_THAT(health.Probe("", absl::Seconds(30)), StatusIs(absl::StatusCode::kUnavailable, HasSubstr(target)));
  EXPECT_LT(absl::Now() - start, absl::Seconds(10));
}

TEST(HealthClientTest, WaitUntilServingGivesUpAtItsLimit) {
  const std::string target = absl::StrCat("127.0.0.1:", forklane::testing::FreePort());
  const HealthClient health(target, LocalStartupChannelOptions());
  const absl::Time start = absl::Now();
  EXPECT_THAT(health.WaitUntilServing("", absl::Milliseconds(300)),
              StatusIs(absl::StatusCode::kDeadlineExceeded, AllOf(HasSubstr(target), HasSubstr("UNAVAILABLE"))));
  EXPECT_GE(absl::Now() - start, absl::Milliseconds(300));
  EXPECT_LT(absl::Now() - start, absl::Seconds(10));
}

TEST_F(ClientTest, WaitUntilServingReturnsOnceTheServerServes) {
  const HealthClient health(server_->target());
  EXPECT_THAT(health.WaitUntilServing(kName, absl::Milliseconds(300)),
              StatusIs(absl::StatusCode::kDeadlineExceeded, HasSubstr("NOT_SERVING")));
  std::future<absl::Status> waited =
      std::async(std::launch::async, [&health] { return health.WaitUntilServing(kName, absl::Seconds(30)); });
  // Still waiting while the server does not serve...
  EXPECT_EQ(waited.wait_for(std::chrono::milliseconds(200)), std::future_status::timeout);
  server_->SetServing(true);
  // ... and done soon after it does.
  ASSERT_EQ(waited.wait_for(std::chrono::seconds(30)), std::future_status::ready);
  EXPECT_THAT(waited.get(), IsOk());
}

}  // namespace
}  // namespace forklane::services
