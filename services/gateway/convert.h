// Conversions between the gateway's public messages (forklane.gateway.v1,
// proto/forklane/gateway/v1/gateway_service.proto) and those of the services
// behind it: allocation's orders, the fleet monitor's forklifts and events,
// and the fleet-size query's "PICKUP,DROPOFF[,PALLETS[,DUE_TIME]]" items.
#ifndef FORKLANE_SERVICES_GATEWAY_CONVERT_H_
#define FORKLANE_SERVICES_GATEWAY_CONVERT_H_

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "forklane/allocation/v1/allocation_service.pb.h"
#include "forklane/fleet/v1/fleet_monitor_service.pb.h"
#include "forklane/gateway/v1/gateway_service.pb.h"

namespace forklane::services::gateway {

namespace gateway_v1 = ::forklane::gateway::v1;
namespace allocation_v1 = ::forklane::allocation::v1;
namespace fleet_v1 = ::forklane::fleet::v1;

gateway_v1::Order OrderToGateway(const allocation_v1::Order& order);

gateway_v1::Forklift ForkliftToGateway(const fleet_v1::ForkliftStatus& status);

// One item of GetFleetSizeRequest.orders: "PICKUP,DROPOFF[,PALLETS[,DUE_TIME]]"
// (fields trimmed; PALLETS an integer, DUE_TIME finite seconds). The stations
// and the ranges are task allocation's to check. kInvalidArgument naming
// "orders[<index>]", the item and what is wrong with it.
absl::StatusOr<allocation_v1::OrderItem> ParseOrderItem(absl::string_view text, int index);

// Events without their seq (the EventHub numbers them). An order event is
// timed by the order's latest change, a fleet event by the monitor.
gateway_v1::Event EventFromOrder(const allocation_v1::Order& order);
gateway_v1::Event EventFromFleet(const fleet_v1::FleetEvent& event);

}  // namespace forklane::services::gateway

#endif  // FORKLANE_SERVICES_GATEWAY_CONVERT_H_
