// Server reflection of the real forklane-routing binary (so that grpcurl and
// similar tools work): a separate process, because the reflection client's
// generated code and the server's reflection library may not share one.
#include <signal.h>
#include <sys/wait.h>

#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "grpc/reflection/v1alpha/reflection.grpc.pb.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "tests/testing/free_port.h"
#include "tests/testing/process.h"
#include "tests/testing/wait_serving.h"

namespace {

TEST(RoutingReflectionTest, ListsTheRoutingAndHealthServices) {
  const int port = forklane::testing::FreePort();
  ASSERT_GT(port, 0);
  const std::string listen = absl::StrCat("127.0.0.1:", port);
  std::vector<std::string> args = {FL_ROUTING_BINARY, "--map",
                                   std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json",
                                   "--listen", listen, "--metrics_listen", "127.0.0.1:0",
                                   // The reflection stream is still draining when SIGTERM
                                   // comes; a short drain keeps the test quick.
                                   "--log_level", "warn", "--drain_seconds", "0.5"};
  forklane::testing::ChildProcess routing(args);
  ASSERT_TRUE(routing.started());
  // Up (a loaded machine starts it slowly), then asked over a fresh channel.
  const bool connected = forklane::testing::WaitServing(listen);
  auto channel = grpc::CreateChannel(listen, grpc::InsecureChannelCredentials());
  std::vector<std::string> names;
  if (connected) {
    auto stub = grpc::reflection::v1alpha::ServerReflection::NewStub(channel);
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    auto stream = stub->ServerReflectionInfo(&ctx);
    grpc::reflection::v1alpha::ServerReflectionRequest req;
    req.set_list_services("");
    stream->Write(req);
    grpc::reflection::v1alpha::ServerReflectionResponse resp;
    if (stream->Read(&resp)) {  // one answer per request
      for (const auto& s : resp.list_services_response().service()) names.push_back(s.name());
    }
    stream->WritesDone();
    ctx.TryCancel();
    (void)stream->Finish();
  }
  const int status = routing.Stop(SIGTERM);
  ASSERT_TRUE(connected) << "forklane-routing did not listen on " << listen;
  EXPECT_THAT(names, ::testing::IsSupersetOf({"forklane.routing.v1.Routing", "grpc.health.v1.Health"}));
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

}  // namespace
