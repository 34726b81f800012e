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
#ifndef FORKLANE_TOOLS_WAREHOUSE_PORTS_H_
#define FORKLANE_TOOLS_WAREHOUSE_PORTS_H_

#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace forklane::warehouse {

// `count` different ports of 127.0.0.1 that were free a moment ago, none of
// them in `avoid`. kUnavailable when the kernel gives none.
absl::StatusOr<std::vector<int>> PickFreePorts(int count, const std::vector<int>& avoid);

// OK when 127.0.0.1:`port` can be bound and listened on now. Otherwise
// kInvalidArgument for a port outside 1..65535, kUnavailable when it is in
// use or not allowed; the message names the address and `what` (the flag
// that chose the port).
absl::Status CheckPortFree(int port, absl::string_view what);

}  // namespace forklane::warehouse

#endif  // FORKLANE_TOOLS_WAREHOUSE_PORTS_H_
