// Waits until a gRPC server answers SERVING on the standard health service,
// for tests that start a real server binary. The default limit is generous
// (tests/testing/wait.h): a loaded machine starts a binary slowly.
#ifndef FORKLANE_TESTS_TESTING_WAIT_SERVING_H_
#define FORKLANE_TESTS_TESTING_WAIT_SERVING_H_

#include <chrono>
#include <string>
#include <thread>

#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/create_channel.h"

namespace forklane::testing {

inline bool WaitServing(const std::string& address, std::chrono::milliseconds limit = std::chrono::seconds(60)) {
  auto stub = grpc::health::v1::Health::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(500));
    grpc::health::v1::HealthCheckResponse resp;
    if (stub->Check(&ctx, grpc::health::v1::HealthCheckRequest(), &resp).ok() &&
        resp.status() == grpc::health::v1::HealthCheckResponse::SERVING) {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

}  // namespace forklane::testing

#endif  // FORKLANE_TESTS_TESTING_WAIT_SERVING_H_
