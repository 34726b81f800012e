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
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/create_channel.h"

ABSL_FLAG(std::string, addr, "127.0.0.1:50052", "Server address, host:port");
ABSL_FLAG(std::string, service, "", "Service name to check (empty: the whole server)");
ABSL_FLAG(absl::Duration, timeout, absl::Seconds(1), "Deadline of the call (e.g. 1s, 500ms)");

namespace {

int Health() {
  auto channel = grpc::CreateChannel(absl::GetFlag(FLAGS_addr), grpc::InsecureChannelCredentials());
  auto stub = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::GetFlag(FLAGS_timeout)));
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(absl::GetFlag(FLAGS_service));
  grpc::health::v1::HealthCheckResponse response;
  const grpc::Status status = stub->Check(&ctx, request, &response);
  if (!status.ok()) {
    std::cerr << "forklanectl: health check of " << absl::GetFlag(FLAGS_addr) << " failed: "
              << status.error_message() << " (code " << status.error_code() << ")\n";
    return 1;
  }
  std::cout << grpc::health::v1::HealthCheckResponse::ServingStatus_Name(response.status()) << "\n";
  return response.status() == grpc::health::v1::HealthCheckResponse::SERVING ? 0 : 2;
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
