// The TCP_NODELAY option of a connection's end in this process, found among
// its descriptors by its ports: lets a test check what a server or client it
// runs in-process set on a socket it never hands out.
#ifndef FORKLANE_TESTS_TESTING_SOCKET_OPTIONS_H_
#define FORKLANE_TESTS_TESTING_SOCKET_OPTIONS_H_

#include <arpa/inet.h>
#include <dirent.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <optional>

#include "absl/strings/numbers.h"

namespace forklane::testing {

// The end whose local port is `local_port` and whose peer's port is
// `peer_port` (IPv4): whether it has TCP_NODELAY; nullopt when there is none.
inline std::optional<bool> TcpNoDelayOf(int local_port, int peer_port) {
  std::optional<bool> nodelay;
  DIR* fds = opendir("/proc/self/fd");
  if (fds == nullptr) return nodelay;
  while (dirent* e = readdir(fds)) {
    int fd = -1;
    if (!absl::SimpleAtoi(e->d_name, &fd)) continue;
    sockaddr_in local{}, peer{};
    socklen_t l = sizeof local, p = sizeof peer;
    if (getsockname(fd, reinterpret_cast<sockaddr*>(&local), &l) != 0 || local.sin_family != AF_INET ||
        getpeername(fd, reinterpret_cast<sockaddr*>(&peer), &p) != 0) {
      continue;
    }
    if (ntohs(local.sin_port) != local_port || ntohs(peer.sin_port) != peer_port) continue;
    int on = 0;
    socklen_t size = sizeof on;
    if (getsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &on, &size) == 0) nodelay = on != 0;
  }
  closedir(fds);
  return nodelay;
}

}  // namespace forklane::testing

#endif  // FORKLANE_TESTS_TESTING_SOCKET_OPTIONS_H_
