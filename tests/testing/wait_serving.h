// Waits until a gRPC server answers SERVING on the standard health service,
// for tests that start a real server binary (HealthClient::WaitUntilServing,
// on a channel that reconnects quickly while the server starts). The default
// limit is generous (tests/testing/wait.h): a loaded machine starts a binary
// slowly.
#ifndef FORKLANE_TESTS_TESTING_WAIT_SERVING_H_
#define FORKLANE_TESTS_TESTING_WAIT_SERVING_H_

#include <chrono>
#include <string>

#include "absl/time/time.h"
#include "services/common/client.h"

namespace forklane::testing {

inline bool WaitServing(const std::string& address, std::chrono::milliseconds limit = std::chrono::seconds(60)) {
  const services::HealthClient health(address, services::LocalStartupChannelOptions());
  return health.WaitUntilServing("", absl::FromChrono(limit)).ok();
}

}  // namespace forklane::testing

#endif  // FORKLANE_TESTS_TESTING_WAIT_SERVING_H_
