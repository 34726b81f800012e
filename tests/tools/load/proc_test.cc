#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstring>
#include <memory>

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

// The growth after the mark is the peak after it over the RSS at its first
// sample: 64 MiB touched after the mark show, what came before does not.
TEST(ProcTest, MemoryGrowthCountsFromTheFirstSampleAfterTheMark) {
  ProcWatch watch("self", getpid());
  watch.Sample(1.0);
  EXPECT_FALSE(watch.rss_mb_at_mark().has_value());
  EXPECT_FALSE(watch.rss_growth_after_mark_pct().has_value());
  watch.Sample(2.0, /*after_mark=*/true);
  ASSERT_TRUE(watch.rss_mb_at_mark().has_value());
  const double base = *watch.rss_mb_at_mark();
  EXPECT_GT(base, 0.0);
  constexpr size_t kBytes = 64u << 20;
  std::unique_ptr<char[]> block(new char[kBytes]);
  std::memset(block.get(), 1, kBytes);  // resident, not only reserved
  watch.Sample(3.0, /*after_mark=*/true);
  EXPECT_EQ(*watch.rss_mb_at_mark(), base);
  ASSERT_TRUE(watch.rss_growth_after_mark_pct().has_value());
  EXPECT_GE(*watch.rss_growth_after_mark_pct(), 100.0 * 60.0 / base) << "base " << base << " MiB";
  EXPECT_GT(block[kBytes - 1], 0);
}

}  // namespace
}  // namespace forklane::load
