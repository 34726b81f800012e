// A simulated forklift's end of its fleet-monitor stream, for the tests that
// play a forklift by hand: Connect opens the stream and says Hello.
#ifndef FORKLANE_TESTS_TESTING_FORKLIFT_LINK_H_
#define FORKLANE_TESTS_TESTING_FORKLIFT_LINK_H_

#include <memory>
#include <string>

#include "absl/time/time.h"
#include "forklane/fleet/v1/fleet_monitor_service.grpc.pb.h"
#include "grpcpp/client_context.h"
#include "services/common/client.h"

namespace forklane::testing {

struct ForkliftLink {
  std::unique_ptr<grpc::ClientContext> ctx;
  std::unique_ptr<grpc::ClientReaderWriterInterface<::forklane::fleet::v1::ForkliftMessage,
                                                    ::forklane::fleet::v1::MonitorMessage>>
      stream;
};

// Opens `id`'s stream (with a deadline of `seconds`, the link's whole life:
// generous, for a loaded machine) and sends its Hello at `node`.
inline ForkliftLink ConnectForklift(::forklane::fleet::v1::FleetMonitor::StubInterface& monitor,
                                    const std::string& id, const std::string& node, int seconds = 60) {
  ForkliftLink link;
  link.ctx = ::forklane::services::DeadlineContext(absl::Seconds(seconds));
  link.stream = monitor.Connect(link.ctx.get());
  ::forklane::fleet::v1::ForkliftMessage hello;
  hello.mutable_hello()->set_forklift_id(id);
  hello.mutable_hello()->set_node(node);
  link.stream->Write(hello);
  return link;
}

}  // namespace forklane::testing

#endif  // FORKLANE_TESTS_TESTING_FORKLIFT_LINK_H_
