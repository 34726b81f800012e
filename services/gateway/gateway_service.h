// The gateway service (forklane.gateway.v1.Gateway, proto/forklane/gateway/
// v1/gateway_service.proto; docs/api.md): the public front door of a
// warehouse. It owns no state: each call is converted and forwarded to task
// allocation (orders, fleet sizing), the fleet monitor (the fleet, fault
// injection) or routing (the map, reservations), with a deadline, and the
// status of the service behind it is passed through unchanged (UNAVAILABLE
// when it is down).
// WatchEvents streams from the EventHub. The REST front door (rest_server.h)
// calls these same handlers in-process, so the RPC metrics count both.
#ifndef FORKLANE_SERVICES_GATEWAY_GATEWAY_SERVICE_H_
#define FORKLANE_SERVICES_GATEWAY_GATEWAY_SERVICE_H_

#include <memory>
#include <string>

#include "absl/time/time.h"
#include "core/fleet/clock.h"
#include "forklane/allocation/v1/allocation_service.grpc.pb.h"
#include "forklane/fleet/v1/fleet_monitor_service.grpc.pb.h"
#include "forklane/gateway/v1/gateway_service.grpc.pb.h"
#include "forklane/routing/v1/routing_service.grpc.pb.h"
#include "services/common/metrics.h"
#include "services/gateway/event_hub.h"

namespace forklane::services::gateway {

// The services behind the gateway.
struct Backends {
  std::shared_ptr<::forklane::allocation::v1::TaskAllocation::StubInterface> allocation;
  std::shared_ptr<::forklane::fleet::v1::FleetMonitor::StubInterface> fleet;
  std::shared_ptr<::forklane::routing::v1::Routing::StubInterface> routing;
};

// Stubs on channels to "host:port" targets, with keepalive for the event
// streams and a reconnect backoff capped at 5 s (so a service that comes up
// late is reached promptly).
Backends ConnectBackends(const std::string& allocation, const std::string& fleet, const std::string& routing);

class GatewayService final : public ::forklane::gateway::v1::Gateway::Service {
 public:
  // Every backend call gets `rpc_timeout` (or the caller's earlier deadline).
  // `clock` stamps submissions and cancellations. `clock`, `hub` and
  // `metrics` must outlive the service.
  GatewayService(Backends backends, const fleet::Clock& clock, absl::Duration rpc_timeout, const EventHub& hub,
                 Metrics& metrics);

  using Ctx = grpc::ServerContext;
  using Event = ::forklane::gateway::v1::Event;

  grpc::Status SubmitOrder(Ctx*, const ::forklane::gateway::v1::SubmitOrderRequest*,
                           ::forklane::gateway::v1::Order*) override;
  grpc::Status GetOrder(Ctx*, const ::forklane::gateway::v1::GetOrderRequest*,
                        ::forklane::gateway::v1::Order*) override;
  grpc::Status ListOrders(Ctx*, const ::forklane::gateway::v1::ListOrdersRequest*,
                          ::forklane::gateway::v1::ListOrdersResponse*) override;
  grpc::Status CountOrders(Ctx*, const ::forklane::gateway::v1::CountOrdersRequest*,
                           ::forklane::gateway::v1::OrderCounts*) override;
  grpc::Status CancelOrder(Ctx*, const ::forklane::gateway::v1::CancelOrderRequest*,
                           ::forklane::gateway::v1::Order*) override;
  grpc::Status GetFleet(Ctx*, const ::forklane::gateway::v1::GetFleetRequest*,
                        ::forklane::gateway::v1::Fleet*) override;
  grpc::Status GetMap(Ctx*, const ::forklane::gateway::v1::GetMapRequest*,
                      ::forklane::common::v1::WarehouseMap*) override;
  grpc::Status ListReservations(Ctx*, const ::forklane::gateway::v1::ListReservationsRequest*,
                                ::forklane::gateway::v1::ListReservationsResponse*) override;
  grpc::Status GetFleetSize(Ctx*, const ::forklane::gateway::v1::GetFleetSizeRequest*,
                            ::forklane::gateway::v1::FleetSize*) override;
  // Fault injection (docs/faults.md): passed to the fleet monitor as they
  // are, its reply and status back unchanged.
  grpc::Status InjectFault(Ctx*, const ::forklane::fleet::v1::Fault*, ::forklane::fleet::v1::Fault*) override;
  grpc::Status ListFaults(Ctx*, const ::forklane::fleet::v1::ListFaultsRequest*,
                          ::forklane::fleet::v1::ListFaultsResponse*) override;
  grpc::Status ClearFault(Ctx*, const ::forklane::fleet::v1::ClearFaultRequest*,
                          ::forklane::fleet::v1::Fault*) override;
  // Ends when the client cancels or the hub stops (OK). INVALID_ARGUMENT for
  // a negative after_seq.
  grpc::Status WatchEvents(Ctx*, const ::forklane::gateway::v1::WatchEventsRequest*,
                           grpc::ServerWriter<Event>*) override;

 private:
  // A client context with the call's deadline; `incoming` may be null.
  std::unique_ptr<grpc::ClientContext> CallContext(const Ctx* incoming) const;

  Backends backends_;
  const fleet::Clock& clock_;
  const absl::Duration rpc_timeout_;
  const EventHub& hub_;
  Metrics& metrics_;
};

}  // namespace forklane::services::gateway

#endif  // FORKLANE_SERVICES_GATEWAY_GATEWAY_SERVICE_H_
