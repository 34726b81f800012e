// A TCP port on 127.0.0.1 that was free a moment ago (the kernel's choice for
// port 0), for tests that start a real server binary with --listen; never
// the same one twice in a process.
#ifndef FORKLANE_TESTS_TESTING_FREE_PORT_H_
#define FORKLANE_TESTS_TESTING_FREE_PORT_H_

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <mutex>
#include <set>

namespace forklane::testing {

inline int KernelFreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return 0;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  int port = 0;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
    port = ntohs(addr.sin_port);
  }
  close(fd);
  return port;
}

// As KernelFreePort, but never a port this process was given before: the
// kernel may hand out a port again as soon as it is closed, and a test that
// asks for several ports before it starts its servers needs them distinct.
inline int FreePort() {
  static std::mutex mu;
  static std::set<int> given;
  std::lock_guard<std::mutex> lock(mu);
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int port = KernelFreePort();
    if (port == 0) return 0;
    if (given.insert(port).second) return port;
  }
  return 0;
}

}  // namespace forklane::testing

#endif  // FORKLANE_TESTS_TESTING_FREE_PORT_H_
