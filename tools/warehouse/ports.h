// -----------------------------------------------------------------------------
// File: ports.h
// -----------------------------------------------------------------------------
//
// TCP ports on the loopback interface for the processes of a warehouse run:
// free ones picked by the kernel for the internal services, and a check
// that the ports the user asked for (the gateway's) can be bound, so that a
// taken port is reported clearly before anything starts. (gRPC servers bind
// with SO_REUSEPORT, so a second one on a taken port would not fail: it
// would silently share the port.)
//
// The check binds the way the server that will use the port binds (checked
// in Debian 12's sources): cpp-httplib 0.11 sets SO_REUSEPORT only
// (default_socket_options in httplib.h), gRPC 1.51 sets SO_REUSEADDR and
// SO_REUSEPORT (prepare_socket in tcp_server_utils_posix_common.cc). A bind
// with other options disagrees with the server: one with SO_REUSEADDR and no
// SO_REUSEPORT is refused while the port has connections of an earlier
// server in TIME_WAIT (they were not made with SO_REUSEADDR), although the
// server itself would bind; one with SO_REUSEPORT succeeds next to a live
// listener of the same user. So the check first connects to the port (a
// listener there answers: taken), then binds with the server's options.
#ifndef FORKLANE_TOOLS_WAREHOUSE_PORTS_H_
#define FORKLANE_TOOLS_WAREHOUSE_PORTS_H_

#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace forklane::warehouse {

// `count` different ports of 127.0.0.1 that were free a moment ago, none of
// them in `avoid`: bound without any reuse option, so that no server of any
// kind (gRPC, the metrics' HTTP) can be refused on one for connections of
// an earlier one. kUnavailable when the kernel gives none.
absl::StatusOr<std::vector<int>> PickFreePorts(int count, const std::vector<int>& avoid);

// The server that will listen on a port, for the socket options of its bind.
enum class PortServer {
  kHttplib,  // cpp-httplib (the gateway's REST): SO_REUSEPORT
  kGrpc,     // a gRPC server: SO_REUSEADDR and SO_REUSEPORT
};

// OK when nothing listens on 127.0.0.1:`port` and a socket with the options
// of `server` can be bound and listened on there now. Otherwise
// kInvalidArgument for a port outside 1..65535, kUnavailable when it is in
// use or not allowed; the message names the address and `what` (the flag
// that chose the port).
absl::Status CheckPortFree(int port, absl::string_view what, PortServer server);

}  // namespace forklane::warehouse

#endif  // FORKLANE_TOOLS_WAREHOUSE_PORTS_H_
