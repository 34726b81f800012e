// Loopback ports: kernel-picked free ones, and a bind test (see ports.h).
#include "tools/warehouse/ports.h"

#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace forklane::warehouse {
namespace {

sockaddr_in LoopbackAddress(int port) {
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(port));
  return addr;
}

struct ReuseOptions {
  bool reuse_addr = false;
  bool reuse_port = false;
};

ReuseOptions OptionsOf(PortServer server) {
  switch (server) {
    case PortServer::kHttplib: return {false, true};
    case PortServer::kGrpc: return {true, true};
  }
  return {};
}

// A TCP socket with `options`, bound to 127.0.0.1:`port` (0: the kernel's
// choice) and listening, or -1 with errno set.
int BindLoopback(int port, ReuseOptions options) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  const int one = 1;
  if (options.reuse_addr) setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (options.reuse_port) setsockopt(fd, SOL_SOCKET, SO_REUSEPORT, &one, sizeof one);
  sockaddr_in addr = LoopbackAddress(port);
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || listen(fd, 1) != 0) {
    const int error = errno;
    close(fd);
    errno = error;
    return -1;
  }
  return fd;
}

int BoundPort(int fd) {
  sockaddr_in addr{};
  socklen_t len = sizeof addr;
  if (getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) return 0;
  return ntohs(addr.sin_port);
}

// True when something accepts a TCP connection on 127.0.0.1:`port`.
bool SomethingListens(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  sockaddr_in addr = LoopbackAddress(port);
  bool connected = connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
  // A port of the ephemeral range can connect to itself (TCP simultaneous
  // open) when the kernel happens to pick it as the local port: no listener.
  if (connected && BoundPort(fd) == port) connected = false;
  close(fd);
  return connected;
}


}  // namespace

absl::StatusOr<std::vector<int>> PickFreePorts(int count, const std::vector<int>& avoid) {
  // All sockets stay open until every port is chosen, so the ports differ.
  std::vector<int> fds;
  std::vector<int> ports;
  absl::Status status;
  while (static_cast<int>(ports.size()) < count) {
    const int fd = BindLoopback(0, {});
    if (fd < 0) {
      status = absl::UnavailableError(
          absl::StrCat("cannot pick a free port on 127.0.0.1: ", std::strerror(errno)));
      break;
    }
    fds.push_back(fd);
    const int port = BoundPort(fd);
    if (port > 0 && std::find(avoid.begin(), avoid.end(), port) == avoid.end()) ports.push_back(port);
  }
  for (const int fd : fds) close(fd);
  if (!status.ok()) return status;
  return ports;
}

absl::Status CheckPortFree(int port, absl::string_view what, PortServer server) {
  if (port < 1 || port > 65535) {
    return absl::InvalidArgumentError(
        absl::StrCat(what, ": port ", port, " is not a TCP port (1..65535)"));
  }
  if (SomethingListens(port)) {
    return absl::UnavailableError(
        absl::StrCat(what, ": 127.0.0.1:", port, " is already in use (choose another port)"));
  }
  const int fd = BindLoopback(port, OptionsOf(server));
  if (fd < 0) {
    const int error = errno;
    return absl::UnavailableError(absl::StrCat(
        what, ": 127.0.0.1:", port,
        error == EADDRINUSE ? " is already in use (choose another port)"
                            : absl::StrCat(" cannot be bound: ", std::strerror(error))));
  }
  close(fd);
  return absl::OkStatus();
}

}  // namespace forklane::warehouse
