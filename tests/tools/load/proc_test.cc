#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include "gtest/gtest.h"
#include "tools/load/stats.h"

namespace forklane::load {
namespace {

TEST(ProcTest, FindsThisProcessByItsListeningPort) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ASSERT_EQ(listen(fd, 1), 0);
  socklen_t len = sizeof addr;
  ASSERT_EQ(getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len), 0);
  const int port = ntohs(addr.sin_port);
  const absl::StatusOr<pid_t> pid = PidListeningOn(port);
  ASSERT_TRUE(pid.ok()) << pid.status();
  EXPECT_EQ(*pid, getpid());
  close(fd);
  EXPECT_EQ(PidListeningOn(port).status().code(), absl::StatusCode::kNotFound);
  const absl::StatusOr<ProcSample> self = ReadProc(getpid());
  ASSERT_TRUE(self.ok());
  EXPECT_GT(self->rss_mb, 0.0);
}

}  // namespace
}  // namespace forklane::load
