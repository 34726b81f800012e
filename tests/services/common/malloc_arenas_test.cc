// LimitMallocArenas, checked in a child process of its own (a fresh malloc
// with only the main arena): threads that allocate side by side get at most
// the bound's arenas, counted in glibc's malloc_info report. Without the bound
// each of them gets a new one.
#include "services/common/malloc_arenas.h"

#include <malloc.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <unistd.h>

#include <barrier>
#include <string>
#include <thread>
#include <vector>

#include "gtest/gtest.h"

namespace forklane::services {
namespace {

constexpr int kThreads = 12;

// The arenas in use after kThreads threads, all alive at once, each allocated.
int ArenasAfterThreads() {
  std::barrier all_allocated(kThreads);
  std::vector<std::thread> threads;
  for (int i = 0; i < kThreads; ++i) {
    threads.emplace_back([&all_allocated] {
      void* volatile p = malloc(1000);
      all_allocated.arrive_and_wait();  // none exits (freeing its arena) before all have one
      free(p);
    });
  }
  for (std::thread& t : threads) t.join();
  char* text = nullptr;
  size_t size = 0;
  FILE* out = open_memstream(&text, &size);
  malloc_info(0, out);
  fclose(out);
  const std::string report(text, size);
  free(text);
  int heaps = 0;
  for (size_t at = report.find("<heap nr="); at != std::string::npos; at = report.find("<heap nr=", at + 1)) ++heaps;
  return heaps;
}

// Runs `body` in a child and returns its exit code (the arena count).
template <typename Body>
int InChild(Body body) {
  const pid_t pid = fork();
  if (pid == 0) _exit(body());
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(MallocArenasTest, ThreadsShareTheBoundedArenas) {
  const int limit = static_cast<int>(std::max(2u, std::thread::hardware_concurrency()));
  ASSERT_LT(limit, kThreads) << "this machine has as many cores as the test has threads";
  const int arenas = InChild([] {
    unsetenv("MALLOC_ARENA_MAX");
    if (LimitMallocArenas() == 0) return 255;
    return ArenasAfterThreads();
  });
  EXPECT_GE(arenas, 1);
  EXPECT_LE(arenas, limit);
}

TEST(MallocArenasTest, WithoutTheBoundEachThreadGetsAnArena) {
  // What the bound is for: glibc's default, in the same child.
  const int arenas = InChild([] { return ArenasAfterThreads(); });
  EXPECT_GT(arenas, static_cast<int>(std::max(2u, std::thread::hardware_concurrency())));
}

TEST(MallocArenasTest, TheEnvironmentsBoundStays) {
  EXPECT_EQ(InChild([] {
              setenv("MALLOC_ARENA_MAX", "1", 1);
              return LimitMallocArenas();
            }),
            0);
}

}  // namespace
}  // namespace forklane::services
