// forklanectl: the operator's command-line client of the Forklane services.
//
//   forklanectl health --addr HOST:PORT [--service NAME] [--timeout 1s]
//       Asks the standard gRPC health service; prints the status and exits 0
//       only when it is SERVING (2 when not serving, 1 on errors), so that it
//       serves as a Docker/compose healthcheck (grpcurl is not in Debian).
#include <iostream>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/time/time.h"
#include "core/common/cli.h"
#include "services/common/client.h"

ABSL_FLAG(std::string, addr, "127.0.0.1:50052", "Server address, host:port");
ABSL_FLAG(std::string, service, "", "Service name to check (empty: the whole server)");
ABSL_FLAG(absl::Duration, timeout, absl::Seconds(1), "Deadline of the call (e.g. 1s, 500ms)");

namespace {

int Health() {
  const forklane::services::HealthClient health(absl::GetFlag(FLAGS_addr));
  const absl::StatusOr<forklane::services::HealthClient::ServingStatus> status =
      health.Check(absl::GetFlag(FLAGS_service), absl::GetFlag(FLAGS_timeout));
  if (!status.ok()) {
    std::cerr << "forklanectl: " << status.status().message() << " (code " << static_cast<int>(status.status().code())
              << ")\n";
    return 1;
  }
  std::cout << grpc::health::v1::HealthCheckResponse::ServingStatus_Name(*status) << "\n";
  return *status == grpc::health::v1::HealthCheckResponse::SERVING ? 0 : 2;
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> args = forklane::cli::ParseFlags(
      argc, argv, "forklanectl",
      "the command-line client of the Forklane services.\n\n"
      "  forklanectl health --addr HOST:PORT [--service NAME] [--timeout 1s]\n"
      "      exit 0 when SERVING, 2 when not, 1 on errors",
      "tools/forklanectl");
  if (args.size() < 2) {
    std::cerr << "forklanectl: give a command (health); see --help\n";
    return 1;
  }
  if (args[1] == "health") return Health();
  std::cerr << "forklanectl: unknown command '" << args[1] << "' (health); see --help\n";
  return 1;
}
