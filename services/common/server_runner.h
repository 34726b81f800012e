// Starting and stopping a Forklane gRPC server the same way in every service:
// the standard health service (NOT_SERVING until SetServing(true) and again
// from the start of a shutdown), server reflection, keepalive settings for
// long streams, and a graceful shutdown on SIGTERM/SIGINT.
#ifndef FORKLANE_SERVICES_COMMON_SERVER_RUNNER_H_
#define FORKLANE_SERVICES_COMMON_SERVER_RUNNER_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "grpcpp/server.h"
#include "grpcpp/impl/codegen/service_type.h"

namespace forklane::services {

struct ServerOptions {
  std::string listen = "127.0.0.1:0";  // host:port; port 0 picks a free one
  // Fully qualified service names reported by the health service
  // ("forklane.routing.v1.Routing").
  std::vector<std::string> health_names;
};

class ServerRunner {
 public:
  // Builds and starts the server. kUnavailable when the address cannot be
  // bound. The services must outlive the runner.
  static absl::StatusOr<std::unique_ptr<ServerRunner>> Start(const ServerOptions& options,
                                                             const std::vector<grpc::Service*>& services);
  ~ServerRunner();

  int port() const { return port_; }
  // "127.0.0.1:<port>" style target for clients on this machine.
  std::string target() const;
  // Health of every listed name and of the whole server ("").
  void SetServing(bool serving);
  // NOT_SERVING for good, then stops taking calls and lets running ones end
  // within `grace` (cancelling them after). Idempotent.
  void Shutdown(absl::Duration grace);
  grpc::Server& server() { return *server_; }

 private:
  ServerRunner() = default;
  std::unique_ptr<grpc::Server> server_;
  std::vector<std::string> health_names_;
  std::string host_;
  int port_ = 0;
  bool shut_down_ = false;
};

// Blocks SIGTERM and SIGINT in the calling thread and every thread it starts
// afterwards: call it first thing in main(), so that WaitForTerminationSignal
// receives them instead of the default handler.
void BlockTerminationSignals();
// Waits for SIGTERM or SIGINT; returns the signal number.
int WaitForTerminationSignal();

}  // namespace forklane::services

#endif  // FORKLANE_SERVICES_COMMON_SERVER_RUNNER_H_
