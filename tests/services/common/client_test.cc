#include "services/common/client.h"

#include <malloc.h>

#include <chrono>
#include <future>
#include <map>
#include <memory>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/generic/async_generic_service.h"
#include "grpcpp/generic/generic_stub.h"
#include "grpcpp/security/server_credentials.h"
#include "grpcpp/server_builder.h"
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
  options.retries = false;
  EXPECT_THAT(IntArgs(options), UnorderedElementsAre(Pair(GRPC_ARG_KEEPALIVE_TIME_MS, 20000),
                                                     Pair(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 2500),
                                                     Pair(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1),
                                                     Pair(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0),
                                                     Pair(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 200),
                                                     Pair(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 5000),
                                                     Pair(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 300),
                                                     Pair(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1),
                                                     Pair(GRPC_ARG_ENABLE_RETRIES, 0)));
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


// --- A long-lived stream --------------------------------------------------

// Takes every message of any bidi stream and never answers: the fleet
// monitor and an idle forklift's reports.
class Sink final : public grpc::CallbackGenericService {
  grpc::ServerGenericBidiReactor* CreateReactor(grpc::GenericCallbackServerContext*) override {
    class Reactor final : public grpc::ServerGenericBidiReactor {
     public:
      Reactor() { StartRead(&in_); }
      void OnReadDone(bool ok) override {
        if (ok) {
          StartRead(&in_);
        } else {
          Finish(grpc::Status::OK);
        }
      }
      void OnDone() override { delete this; }

     private:
      grpc::ByteBuffer in_;
    };
    return new Reactor;
  }
};

// One client stream whose writes the test makes one at a time. However the
// test ends, the call is over before the reactor goes.
class Writer final : public grpc::ClientBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer> {
 public:
  Writer(grpc::GenericStub& stub, const std::string& method) : finished_(done_.get_future().share()) {
    stub.PrepareBidiStreamingCall(&context_, method, grpc::StubOptions(), this);
    StartRead(&in_);  // as a forklift, always ready for what the monitor sends
    StartCall();
  }
  ~Writer() override {
    context_.TryCancel();  // nothing if it has ended already
    finished_.wait();
  }
  bool Write(const grpc::ByteBuffer& message) {
    written_ = std::promise<bool>();
    std::future<bool> ok = written_.get_future();
    out_ = message;
    StartWrite(&out_);
    return ok.get();
  }
  grpc::Status End() {
    StartWritesDone();
    return finished_.get();
  }
  void OnWriteDone(bool ok) override { written_.set_value(ok); }
  void OnWritesDoneDone(bool) override {}
  void OnReadDone(bool ok) override {
    if (ok) StartRead(&in_);
  }
  void OnDone(const grpc::Status& status) override { done_.set_value(status); }

 private:
  grpc::ClientContext context_;
  grpc::ByteBuffer out_;
  grpc::ByteBuffer in_;
  std::promise<bool> written_;
  std::promise<grpc::Status> done_;
  std::shared_future<grpc::Status> finished_;
};

// The heap this process has in use (every malloc arena).
size_t HeapInUse() { return mallinfo2().uordblks; }

// A report's worth of bytes, serialized afresh each time as a report is.
grpc::ByteBuffer Message() {
  const grpc::Slice bytes(std::string(100, 'r'));
  return grpc::ByteBuffer(&bytes, 1);
}

// A forklift's stream lives for months at 10 reports a second. With gRPC's
// retry filter every message grew the client's heap until the server's
// first message (heaptrack on forklane-load: 1.3 GB in four minutes at
// 1,000 forklifts, most of them idle, so never answered). Without it,
// 20,000 messages leave the heap where it was.
TEST(LongLivedStreamTest, ManyMessagesDoNotGrowTheClientsHeapWithoutRetries) {
  Sink sink;
  int port = 0;
  grpc::ServerBuilder builder;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
  builder.RegisterCallbackGenericService(&sink);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  ASSERT_NE(server, nullptr);
  ChannelOptions options;
  options.retries = false;
  grpc::GenericStub stub(MakeChannel(absl::StrCat("127.0.0.1:", port), options));
  auto writer = std::make_unique<Writer>(stub, "/forklane.test.v1.Sink/Take");
  for (int i = 0; i < 1000; ++i) ASSERT_TRUE(writer->Write(Message()));  // the stream's buffers are made
  const size_t before = HeapInUse();
  constexpr int kMessages = 20000;
  for (int i = 0; i < kMessages; ++i) ASSERT_TRUE(writer->Write(Message())) << i;
  const size_t after = HeapInUse();
  // With retries about 1 MB here (50 bytes a message; a fleet monitor that
  // has not answered yet: no route, nobody near), without about 4 KB. The
  // allowance is 10 bytes a message.
  EXPECT_LT(after, before + 10 * kMessages) << "the heap grew by " << (after - before) << " bytes";
  EXPECT_TRUE(writer->End().ok());
  server->Shutdown();
}

}  // namespace
}  // namespace forklane::services
