// Calls of routing's gRPC API that service tests make to check what routing
// holds, over a real channel.
#ifndef FORKLANE_TESTS_TESTING_ROUTING_CALLS_H_
#define FORKLANE_TESTS_TESTING_ROUTING_CALLS_H_

#include <chrono>
#include <string>

#include "absl/time/time.h"
#include "forklane/routing/v1/routing_service.grpc.pb.h"
#include "grpcpp/client_context.h"
#include "gtest/gtest.h"
#include "tests/testing/wait.h"

namespace forklane::testing {

// Every reservation routing lists for `forklift` (ListReservations at any
// time); a failed call is a test failure, and lists none.
inline ::forklane::routing::v1::ListReservationsResponse ReservationsOf(
    ::forklane::routing::v1::Routing::StubInterface& routing, const std::string& forklift) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + absl::ToChronoSeconds(kWaitLimit));
  ::forklane::routing::v1::ListReservationsRequest request;
  request.set_forklift_id(forklift);
  ::forklane::routing::v1::ListReservationsResponse response;
  const grpc::Status s = routing.ListReservations(&ctx, request, &response);
  EXPECT_TRUE(s.ok()) << "ListReservations of " << forklift << ": " << s.error_message();
  return response;
}

}  // namespace forklane::testing

#endif  // FORKLANE_TESTS_TESTING_ROUTING_CALLS_H_
