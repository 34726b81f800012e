// Free loopback ports and the taken-port check.
#include "tools/warehouse/ports.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fstream>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "absl/strings/str_format.h"
#include "grpcpp/generic/async_generic_service.h"
#include "grpcpp/grpcpp.h"
#include "httplib.h"
#include "tests/testing/wait.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace forklane::warehouse {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::HasSubstr;

// A socket listening on 127.0.0.1 (kernel-chosen port) while it lives.
class Listener {
 public:
  Listener() {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof addr;
    bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
    listen(fd_, 1);
    getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
  }
  ~Listener() { close(fd_); }
  int port() const { return port_; }

 private:
  int fd_ = -1;
  int port_ = 0;
};

TEST(PortsTest, PicksDifferentFreePorts) {
  const absl::StatusOr<std::vector<int>> ports = PickFreePorts(7, {});
  ASSERT_THAT(ports, IsOk());
  ASSERT_EQ(ports->size(), 7u);
  EXPECT_EQ(std::set<int>(ports->begin(), ports->end()).size(), 7u);
  for (const int port : *ports) EXPECT_THAT(CheckPortFree(port, "test", PortServer::kHttplib), IsOk()) << port;
}

TEST(PortsTest, PickedPortsAvoidTheGivenOnes) {
  const absl::StatusOr<std::vector<int>> first = PickFreePorts(3, {});
  ASSERT_THAT(first, IsOk());
  const absl::StatusOr<std::vector<int>> second = PickFreePorts(20, *first);
  ASSERT_THAT(second, IsOk());
  for (const int port : *second) EXPECT_THAT(*first, ::testing::Not(::testing::Contains(port)));
}

TEST(PortsTest, TakenPortIsNamedWithItsFlag) {
  const Listener taken;
  EXPECT_THAT(CheckPortFree(taken.port(), "--http_port", PortServer::kHttplib),
              StatusIs(absl::StatusCode::kUnavailable,
                       HasSubstr("--http_port: 127.0.0.1:" + std::to_string(taken.port()) + " is already in use")));
}

// Connections in TIME_WAIT whose local port is `port` (/proc/net/tcp, state 06).
int TimeWaitOn(int port) {
  std::ifstream in("/proc/net/tcp");
  std::string line;
  std::getline(in, line);  // the header
  const std::string local = absl::StrFormat("0100007F:%04X", port);
  int count = 0;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string slot, local_address, remote_address, state;
    fields >> slot >> local_address >> remote_address >> state;
    if (local_address == local && state == "06") ++count;
  }
  return count;
}

// A cpp-httplib server (the gateway's REST server) on 127.0.0.1:`port`,
// serving in a thread while it lives; bound() tells whether it could bind.
class HttpServer {
 public:
  explicit HttpServer(int port) {
    server_.Get("/", [](const httplib::Request&, httplib::Response& response) {
      response.set_content("ok", "text/plain");
    });
    bound_ = server_.bind_to_port("127.0.0.1", port);
    if (bound_) {
      thread_ = std::thread([this] { server_.listen_after_bind(); });
      // stop() before the listen loop runs is lost (cpp-httplib checks
      // is_running()), and the destructor's join would then wait for good.
      running_ = ::forklane::testing::WaitUntil([this] { return server_.is_running(); }, absl::Seconds(60));
    }
  }
  ~HttpServer() {
    if (bound_) {
      server_.stop();
      thread_.join();
    }
  }
  bool bound() const { return bound_ && running_; }

 private:
  httplib::Server server_;
  std::thread thread_;
  bool bound_ = false;
  bool running_ = false;
};

TEST(PortsTest, LiveHttpAndGrpcServersAreTaken) {
  const absl::StatusOr<std::vector<int>> ports = PickFreePorts(1, {});
  ASSERT_THAT(ports, IsOk());
  {
    const HttpServer http((*ports)[0]);
    ASSERT_TRUE(http.bound());
    EXPECT_THAT(CheckPortFree((*ports)[0], "--http_port", PortServer::kHttplib),
                StatusIs(absl::StatusCode::kUnavailable, HasSubstr("is already in use")));
  }
  // gRPC binds with SO_REUSEPORT: a probe with the same options would bind
  // next to it; the check must still see the listener.
  int grpc_port = 0;
  grpc::ServerBuilder builder;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &grpc_port);
  grpc::AsyncGenericService service;  // a server starts only with a service and its queue
  builder.RegisterAsyncGenericService(&service);
  const std::unique_ptr<grpc::ServerCompletionQueue> queue = builder.AddCompletionQueue();
  const std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  ASSERT_NE(server, nullptr);
  ASSERT_GT(grpc_port, 0);
  EXPECT_THAT(CheckPortFree(grpc_port, "--grpc_port", PortServer::kGrpc),
              StatusIs(absl::StatusCode::kUnavailable, HasSubstr("is already in use")));
  server->Shutdown();
  queue->Shutdown();
  void* tag = nullptr;
  bool ok = false;
  while (queue->Next(&tag, &ok)) {
  }
}

// Issue 13: a second run right after the first was refused for up to a
// minute. The gateway's REST server (cpp-httplib, SO_REUSEPORT only) closed
// its connections first, so they linger in TIME_WAIT on its port; a probe
// with SO_REUSEADDR is refused there although the server itself binds.
TEST(PortsTest, PortWithConnectionsInTimeWaitIsFreeForTheServerThatLeftThem) {
  const absl::StatusOr<std::vector<int>> ports = PickFreePorts(1, {});
  ASSERT_THAT(ports, IsOk());
  const int port = (*ports)[0];
  // The server closes first, so its side of a connection stays in TIME_WAIT.
  // On a busy machine the client sometimes closes first (then the TIME_WAIT
  // is on its own port): serve again until the server's side has one.
  bool time_wait = false;
  for (int attempt = 0; attempt < 20 && !time_wait; ++attempt) {
    {
      const HttpServer first(port);
      ASSERT_TRUE(first.bound());
      httplib::Client client("127.0.0.1", port);
      client.set_keep_alive(false);
      for (int i = 0; i < 3; ++i) {
        const httplib::Result result = client.Get("/", {{"Connection", "close"}});
        ASSERT_TRUE(result) << httplib::to_string(result.error());
        EXPECT_EQ(result->status, 200);
      }
    }
    time_wait = ::forklane::testing::WaitUntil([&] { return TimeWaitOn(port) > 0; }, absl::Seconds(3));
  }
  ASSERT_TRUE(time_wait) << "no connection of the server's in TIME_WAIT on " << port << " after 20 tries";
  EXPECT_THAT(CheckPortFree(port, "--http_port", PortServer::kHttplib), IsOk());
  // And the probe agrees with the server: a second one binds there now.
  const HttpServer second(port);
  EXPECT_TRUE(second.bound());
}

TEST(PortsTest, PortOutsideTheTcpRangeIsInvalid) {
  EXPECT_THAT(CheckPortFree(0, "--grpc_port", PortServer::kGrpc),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("--grpc_port: port 0 is not a TCP port")));
  EXPECT_THAT(CheckPortFree(70000, "--grpc_port", PortServer::kGrpc), StatusIs(absl::StatusCode::kInvalidArgument));
}

}  // namespace
}  // namespace forklane::warehouse
