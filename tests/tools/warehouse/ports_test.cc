// Free loopback ports and the taken-port check.
#include "tools/warehouse/ports.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <set>
#include <string>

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
  for (const int port : *ports) EXPECT_THAT(CheckPortFree(port, "test"), IsOk()) << port;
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
  EXPECT_THAT(CheckPortFree(taken.port(), "--http_port"),
              StatusIs(absl::StatusCode::kUnavailable,
                       HasSubstr("--http_port: 127.0.0.1:" + std::to_string(taken.port()) + " is already in use")));
}

TEST(PortsTest, PortOutsideTheTcpRangeIsInvalid) {
  EXPECT_THAT(CheckPortFree(0, "--grpc_port"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("--grpc_port: port 0 is not a TCP port")));
  EXPECT_THAT(CheckPortFree(70000, "--grpc_port"), StatusIs(absl::StatusCode::kInvalidArgument));
}

}  // namespace
}  // namespace forklane::warehouse
