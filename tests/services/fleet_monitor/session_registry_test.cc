// The fleet monitor's session registry (services/fleet_monitor/
// session_registry.h) over real streams on loopback: one session per
// forklift, stale directives dropped, and nothing written to a stream whose
// handler has closed its session (a kept session is closed, not dangling).
#include "services/fleet_monitor/session_registry.h"

#include <memory>
#include <string>

#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "services/common/server_runner.h"
#include "tests/testing/forklift_link.h"
#include "tests/testing/status_matchers.h"

namespace forklane::services::fleet_monitor {
namespace {

namespace fleet_v1 = ::forklane::fleet::v1;
using ::forklane::testing::StatusIs;
using Sent = SessionRegistry::Sent;

using Stream = grpc::ServerReaderWriter<fleet_v1::MonitorMessage, fleet_v1::ForkliftMessage>;

// A link over a synchronous handler's stream: a write waits for it.
class StreamLink final : public SessionRegistry::Link {
 public:
  StreamLink(grpc::ServerContext* context, Stream* stream) : context_(context), stream_(stream) {}
  bool Write(std::shared_ptr<const fleet_v1::MonitorMessage> message) override { return stream_->Write(*message); }
  void Cancel() override { context_->TryCancel(); }

 private:
  grpc::ServerContext* context_;
  Stream* stream_;
};

// A FleetMonitor whose Connect only opens a session for the Hello's
// forklift, keeps it until the client ends its stream, then closes it.
class RegistryService final : public fleet_v1::FleetMonitor::Service {
 public:
  grpc::Status Connect(grpc::ServerContext* context, Stream* stream) override {
    fleet_v1::ForkliftMessage hello;
    if (!stream->Read(&hello)) return grpc::Status::OK;
    StreamLink link(context, stream);
    absl::StatusOr<std::shared_ptr<SessionRegistry::Session>> session =
        registry.Open(hello.hello().forklift_id(), &link);
    if (!session.ok()) return grpc::Status(grpc::StatusCode::ALREADY_EXISTS, std::string(session.status().message()));
    {
      absl::MutexLock lock(&mu);
      kept = *session;
      ++opened;
    }
    fleet_v1::ForkliftMessage m;
    while (stream->Read(&m)) {
    }
    registry.Close(hello.hello().forklift_id(), *session);
    absl::MutexLock lock(&mu);
    ++closed;
    return grpc::Status::OK;
  }

  SessionRegistry registry;
  absl::Mutex mu;
  std::shared_ptr<SessionRegistry::Session> kept ABSL_GUARDED_BY(mu);
  int opened ABSL_GUARDED_BY(mu) = 0;
  int closed ABSL_GUARDED_BY(mu) = 0;
};

class SessionRegistryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto server = ServerRunner::Start({"127.0.0.1:0", {}}, {&service_});
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = std::move(*server);
    server_->SetServing(true);
    stub_ = fleet_v1::FleetMonitor::NewStub(grpc::CreateChannel(server_->target(), grpc::InsecureChannelCredentials()));
  }
  void TearDown() override {
    service_.registry.CancelAll();
    if (server_) server_->Shutdown(absl::Seconds(1));
  }
  // Wait (30 s at most) until `n` sessions were opened / closed.
  bool WaitOpened(int n) { return WaitCount(true, n); }
  bool WaitClosed(int n) { return WaitCount(false, n); }
  bool WaitCount(bool opened, int n) {
    const absl::Time end = absl::Now() + absl::Seconds(30);
    while (absl::Now() < end) {
      {
        absl::MutexLock lock(&service_.mu);
        if ((opened ? service_.opened : service_.closed) >= n) return true;
      }
      absl::SleepFor(absl::Milliseconds(5));
    }
    return false;
  }
  static std::shared_ptr<const fleet_v1::MonitorMessage> Stop(const std::string& reason) {
    auto m = std::make_shared<fleet_v1::MonitorMessage>();
    m->mutable_stop()->set_reason(reason);
    return m;
  }

  RegistryService service_;
  std::unique_ptr<ServerRunner> server_;
  std::unique_ptr<fleet_v1::FleetMonitor::Stub> stub_;
};

TEST_F(SessionRegistryTest, OneSessionPerForkliftAndMessagesReachItsStream) {
  forklane::testing::ForkliftLink link = forklane::testing::ConnectForklift(*stub_, "F1", "D1", 30);
  ASSERT_TRUE(WaitOpened(1));
  forklane::testing::ForkliftLink twin = forklane::testing::ConnectForklift(*stub_, "F1", "D2", 30);
  twin.stream->WritesDone();
  EXPECT_EQ(twin.stream->Finish().error_code(), grpc::StatusCode::ALREADY_EXISTS);

  EXPECT_EQ(service_.registry.Send("F1", Stop("plain")), Sent::kSent);
  EXPECT_EQ(service_.registry.Send("F9", Stop("nobody")), Sent::kNoSession);
  // Directives: one older than the last delivered is stale.
  EXPECT_EQ(service_.registry.Send("F1", Stop("second"), 2), Sent::kSent);
  EXPECT_EQ(service_.registry.Send("F1", Stop("first"), 1), Sent::kStale);
  EXPECT_EQ(service_.registry.Send("F1", Stop("second again"), 2), Sent::kStale);
  EXPECT_EQ(service_.registry.Send("F1", Stop("third"), 3), Sent::kSent);
  std::vector<std::string> got;
  fleet_v1::MonitorMessage m;
  for (int i = 0; i < 3 && link.stream->Read(&m); ++i) got.push_back(m.stop().reason());
  EXPECT_THAT(got, ::testing::ElementsAre("plain", "second", "third"));
  link.stream->WritesDone();
  EXPECT_TRUE(link.stream->Finish().ok());
}

TEST_F(SessionRegistryTest, NothingIsWrittenOnceItsHandlerClosedTheSession) {
  {
    forklane::testing::ForkliftLink link = forklane::testing::ConnectForklift(*stub_, "F1", "D1", 30);
    ASSERT_TRUE(WaitOpened(1));
    link.stream->WritesDone();
    EXPECT_TRUE(link.stream->Finish().ok());
  }
  ASSERT_TRUE(WaitClosed(1));
  EXPECT_EQ(service_.registry.Send("F1", Stop("late")), Sent::kNoSession);
  // A command that took the session before it closed finds it closed: the
  // handler's stream is gone, and it is not touched.
  std::shared_ptr<SessionRegistry::Session> kept;
  {
    absl::MutexLock lock(&service_.mu);
    kept = service_.kept;
  }
  ASSERT_NE(kept, nullptr);
  EXPECT_EQ(kept->Write(Stop("late"), 0), Sent::kClosed);
  EXPECT_FALSE(kept->Cancel());
  // The forklift may come back.
  forklane::testing::ForkliftLink again = forklane::testing::ConnectForklift(*stub_, "F1", "D1", 30);
  ASSERT_TRUE(WaitOpened(2));
  EXPECT_EQ(service_.registry.Send("F1", Stop("back")), Sent::kSent);
  again.stream->WritesDone();
  fleet_v1::MonitorMessage m;
  while (again.stream->Read(&m)) {
  }
  EXPECT_TRUE(again.stream->Finish().ok());
}

TEST_F(SessionRegistryTest, CancelEndsTheForkliftsStream) {
  forklane::testing::ForkliftLink link = forklane::testing::ConnectForklift(*stub_, "F1", "D1", 30);
  ASSERT_TRUE(WaitOpened(1));
  EXPECT_FALSE(service_.registry.Cancel("F2"));
  EXPECT_TRUE(service_.registry.Cancel("F1"));
  fleet_v1::MonitorMessage m;
  while (link.stream->Read(&m)) {
  }
  EXPECT_EQ(link.stream->Finish().error_code(), grpc::StatusCode::CANCELLED);
  EXPECT_TRUE(WaitClosed(1));
}

}  // namespace
}  // namespace forklane::services::fleet_monitor
