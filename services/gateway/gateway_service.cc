#include "services/gateway/gateway_service.h"

#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "core/common/time.h"
#include "services/common/client.h"
#include "services/common/grpc_status.h"
#include "services/gateway/convert.h"

namespace forklane::services::gateway {
namespace {

namespace common_v1 = ::forklane::common::v1;
namespace routing_v1 = ::forklane::routing::v1;

// How long a WatchEvents stream waits for events before checking whether its
// client is still there.
constexpr absl::Duration kWatchPoll = absl::Milliseconds(200);

grpc::Status InvalidArgument(absl::string_view message) {
  return ToGrpcStatus(absl::InvalidArgumentError(message));
}

}  // namespace

Backends ConnectBackends(const std::string& allocation, const std::string& fleet, const std::string& routing) {
  ChannelOptions options;
  options.initial_reconnect_backoff = absl::Milliseconds(200);
  options.max_reconnect_backoff = absl::Seconds(5);
  Backends backends;
  backends.allocation = allocation_v1::TaskAllocation::NewStub(MakeChannel(allocation, options));
  backends.fleet = fleet_v1::FleetMonitor::NewStub(MakeChannel(fleet, options));
  backends.routing = routing_v1::Routing::NewStub(MakeChannel(routing, options));
  return backends;
}

GatewayService::GatewayService(Backends backends, const fleet::Clock& clock, absl::Duration rpc_timeout,
                               const EventHub& hub, Metrics& metrics)
    : backends_(std::move(backends)), clock_(clock), rpc_timeout_(rpc_timeout), hub_(hub), metrics_(metrics) {}

std::unique_ptr<grpc::ClientContext> GatewayService::CallContext(const Ctx* incoming) const {
  return DeadlineContext(rpc_timeout_,
                         incoming != nullptr ? absl::FromChrono(incoming->deadline()) : absl::InfiniteFuture());
}

grpc::Status GatewayService::SubmitOrder(Ctx* ctx, const gateway_v1::SubmitOrderRequest* request,
                                         gateway_v1::Order* response) {
  RpcScope rpc(metrics_, "SubmitOrder");
  if (request->request_id().empty()) return rpc.Done(InvalidArgument("request_id: required"));
  allocation_v1::SubmitOrderRequest forward;
  forward.set_request_id(request->request_id());
  forward.set_pickup_station(request->pickup_station());
  forward.set_dropoff_station(request->dropoff_station());
  forward.set_pallets(request->pallets());
  if (request->has_due_time()) forward.set_due_time_s(request->due_time());
  forward.set_time_s(TicksToSeconds(clock_.Now()));
  allocation_v1::SubmitOrderResponse reply;
  const grpc::Status status = backends_.allocation->SubmitOrder(CallContext(ctx).get(), forward, &reply);
  if (status.ok()) *response = OrderToGateway(reply.order());
  return rpc.Done(status);
}

grpc::Status GatewayService::GetOrder(Ctx* ctx, const gateway_v1::GetOrderRequest* request,
                                      gateway_v1::Order* response) {
  RpcScope rpc(metrics_, "GetOrder");
  allocation_v1::GetOrderRequest forward;
  forward.set_id(request->id());
  allocation_v1::GetOrderResponse reply;
  const grpc::Status status = backends_.allocation->GetOrder(CallContext(ctx).get(), forward, &reply);
  if (status.ok()) *response = OrderToGateway(reply.order());
  return rpc.Done(status);
}

grpc::Status GatewayService::ListOrders(Ctx* ctx, const gateway_v1::ListOrdersRequest* request,
                                        gateway_v1::ListOrdersResponse* response) {
  RpcScope rpc(metrics_, "ListOrders");
  allocation_v1::ListOrdersRequest forward;
  if (request->state() != allocation_v1::ORDER_STATE_UNSPECIFIED) forward.set_state(request->state());
  forward.set_page_size(request->page_size());
  forward.set_page_token(request->page_token());
  forward.set_forklift_id(request->forklift_id());
  allocation_v1::ListOrdersResponse reply;
  const grpc::Status status = backends_.allocation->ListOrders(CallContext(ctx).get(), forward, &reply);
  if (status.ok()) {
    for (const allocation_v1::Order& order : reply.orders()) *response->add_orders() = OrderToGateway(order);
    response->set_next_page_token(reply.next_page_token());
  }
  return rpc.Done(status);
}

grpc::Status GatewayService::CountOrders(Ctx* ctx, const gateway_v1::CountOrdersRequest*,
                                         gateway_v1::OrderCounts* response) {
  RpcScope rpc(metrics_, "CountOrders");
  allocation_v1::CountOrdersResponse reply;
  const grpc::Status status =
      backends_.allocation->CountOrders(CallContext(ctx).get(), allocation_v1::CountOrdersRequest(), &reply);
  if (status.ok()) {
    const allocation_v1::OrderCounts& c = reply.counts();
    response->set_total(c.total());
    response->set_queued(c.queued());
    response->set_assigned(c.assigned());
    response->set_in_progress(c.in_progress());
    response->set_done(c.done());
    response->set_failed(c.failed());
    response->set_cancelled(c.cancelled());
  }
  return rpc.Done(status);
}

grpc::Status GatewayService::CancelOrder(Ctx* ctx, const gateway_v1::CancelOrderRequest* request,
                                         gateway_v1::Order* response) {
  RpcScope rpc(metrics_, "CancelOrder");
  allocation_v1::CancelOrderRequest forward;
  forward.set_id(request->id());
  forward.set_time_s(TicksToSeconds(clock_.Now()));
  allocation_v1::CancelOrderResponse reply;
  const grpc::Status status = backends_.allocation->CancelOrder(CallContext(ctx).get(), forward, &reply);
  if (status.ok()) *response = OrderToGateway(reply.order());
  return rpc.Done(status);
}

grpc::Status GatewayService::GetFleet(Ctx* ctx, const gateway_v1::GetFleetRequest* request,
                                      gateway_v1::Fleet* response) {
  RpcScope rpc(metrics_, "GetFleet");
  fleet_v1::ListForkliftsRequest list;
  list.set_view(request->view());
  fleet_v1::ListForkliftsResponse reply;
  const grpc::Status status = backends_.fleet->ListForklifts(CallContext(ctx).get(), list, &reply);
  if (status.ok()) {
    for (const fleet_v1::ForkliftStatus& f : reply.forklifts()) *response->add_forklifts() = ForkliftToGateway(f);
  }
  return rpc.Done(status);
}

grpc::Status GatewayService::InjectFault(Ctx* ctx, const fleet_v1::Fault* request, fleet_v1::Fault* response) {
  RpcScope rpc(metrics_, "InjectFault");
  return rpc.Done(backends_.fleet->InjectFault(CallContext(ctx).get(), *request, response));
}

grpc::Status GatewayService::ListFaults(Ctx* ctx, const fleet_v1::ListFaultsRequest* request,
                                        fleet_v1::ListFaultsResponse* response) {
  RpcScope rpc(metrics_, "ListFaults");
  return rpc.Done(backends_.fleet->ListFaults(CallContext(ctx).get(), *request, response));
}

grpc::Status GatewayService::ClearFault(Ctx* ctx, const fleet_v1::ClearFaultRequest* request,
                                        fleet_v1::Fault* response) {
  RpcScope rpc(metrics_, "ClearFault");
  return rpc.Done(backends_.fleet->ClearFault(CallContext(ctx).get(), *request, response));
}

grpc::Status GatewayService::GetMap(Ctx* ctx, const gateway_v1::GetMapRequest*, common_v1::WarehouseMap* response) {
  RpcScope rpc(metrics_, "GetMap");
  routing_v1::GetMapResponse reply;
  const grpc::Status status = backends_.routing->GetMap(CallContext(ctx).get(), routing_v1::GetMapRequest(), &reply);
  if (status.ok()) response->Swap(reply.mutable_map());
  return rpc.Done(status);
}

grpc::Status GatewayService::ListReservations(Ctx* ctx, const gateway_v1::ListReservationsRequest* request,
                                              gateway_v1::ListReservationsResponse* response) {
  RpcScope rpc(metrics_, "ListReservations");
  routing_v1::ListReservationsRequest forward;
  forward.set_from_s(request->from_s());
  forward.set_to_s(request->to_s());
  forward.set_forklift_id(request->forklift_id());
  routing_v1::ListReservationsResponse reply;
  const grpc::Status status = backends_.routing->ListReservations(CallContext(ctx).get(), forward, &reply);
  if (status.ok()) response->mutable_reservations()->Swap(reply.mutable_reservations());
  return rpc.Done(status);
}

grpc::Status GatewayService::GetFleetSize(Ctx* ctx, const gateway_v1::GetFleetSizeRequest* request,
                                          gateway_v1::FleetSize* response) {
  RpcScope rpc(metrics_, "GetFleetSize");
  allocation_v1::SizeFleetRequest forward;
  for (int i = 0; i < request->orders_size(); ++i) {
    absl::StatusOr<allocation_v1::OrderItem> item = ParseOrderItem(request->orders(i), i);
    if (!item.ok()) return rpc.Done(ToGrpcStatus(item.status()));
    *forward.add_items() = std::move(*item);
  }
  // The forklifts in service, where they stand (or, before their first
  // report of a node, at home).
  fleet_v1::ListForkliftsRequest list;
  list.set_view(fleet_v1::FORKLIFT_STATUS_VIEW_BASIC);  // where they are, not their routes
  fleet_v1::ListForkliftsResponse fleet;
  const grpc::Status listed = backends_.fleet->ListForklifts(CallContext(ctx).get(), list, &fleet);
  if (!listed.ok()) return rpc.Done(listed);
  for (const fleet_v1::ForkliftStatus& f : fleet.forklifts()) {
    if (f.state() == fleet_v1::FORKLIFT_STATE_OUT_OF_SERVICE) continue;
    const std::string& node = f.last_node().empty() ? f.home_node() : f.last_node();
    if (!node.empty()) forward.add_forklift_nodes(node);
  }
  if (forward.forklift_nodes().empty()) {
    return rpc.Done(ToGrpcStatus(absl::FailedPreconditionError("no forklift is in service")));
  }
  forward.set_now_s(TicksToSeconds(clock_.Now()));
  allocation_v1::SizeFleetResponse reply;
  const grpc::Status status = backends_.allocation->SizeFleet(CallContext(ctx).get(), forward, &reply);
  if (!status.ok()) return rpc.Done(status);
  response->set_forklifts_needed(reply.forklifts_needed());
  response->set_forklifts_available(forward.forklift_nodes_size());
  response->set_feasible(reply.feasible());
  for (const std::string& late : reply.late_orders()) {
    // Allocation names the i-th item "items[i]": here it is the i-th of `orders`.
    absl::string_view index = late;
    response->add_late_orders(absl::ConsumePrefix(&index, "items[") ? absl::StrCat("orders[", index) : late);
  }
  response->set_makespan_s(reply.makespan_s());
  response->set_method(reply.method());
  return rpc.Done(grpc::Status::OK);
}

grpc::Status GatewayService::WatchEvents(Ctx* ctx, const gateway_v1::WatchEventsRequest* request,
                                         grpc::ServerWriter<Event>* writer) {
  RpcScope rpc(metrics_, "WatchEvents");
  if (request->after_seq() < 0) return rpc.Done(InvalidArgument("after_seq: must be >= 0"));
  int64_t seen = hub_.ResumePoint(request->after_seq());
  while (!ctx->IsCancelled()) {
    EventHub::Batch batch = hub_.Wait(seen, kWatchPoll);
    if (batch.stopped) break;
    for (const Event& event : batch.events) {
      if (!writer->Write(event)) return rpc.Done(grpc::Status::OK);
      seen = event.seq();
    }
  }
  return rpc.Done(grpc::Status::OK);
}

}  // namespace forklane::services::gateway
