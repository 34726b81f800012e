#include "services/gateway/convert.h"

#include <cmath>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace forklane::services::gateway {

gateway_v1::Order OrderToGateway(const allocation_v1::Order& order) {
  gateway_v1::Order out;
  out.set_id(order.id());
  out.set_request_id(order.request_id());
  out.set_pickup_station(order.pickup_station());
  out.set_dropoff_station(order.dropoff_station());
  out.set_pallets(order.pallets());
  if (order.has_due_time_s()) out.set_due_time(order.due_time_s());
  out.set_state(order.state());
  out.set_forklift_id(order.forklift_id());
  out.set_created_time(order.created_s());
  for (const allocation_v1::OrderEvent& event : order.history()) {
    gateway_v1::OrderEvent* e = out.add_history();
    e->set_state(event.state());
    e->set_time(event.time_s());
  }
  return out;
}

gateway_v1::Forklift ForkliftToGateway(const fleet_v1::ForkliftStatus& status) {
  gateway_v1::Forklift out;
  out.set_id(status.forklift_id());
  out.set_state(status.state());
  if (status.has_pose()) *out.mutable_pose() = status.pose();
  out.set_last_node(status.last_node());
  out.set_lateness_s(status.lateness_s());
  if (status.has_route()) *out.mutable_route() = status.route();
  out.set_order_id(status.order_id());
  out.set_last_report_time(status.last_report_s());
  out.set_battery(status.battery());
  out.set_destination_node(status.destination_node());
  return out;
}

absl::StatusOr<allocation_v1::OrderItem> ParseOrderItem(absl::string_view text, int index) {
  const std::string where = absl::StrCat("orders[", index, "] '", text, "'");
  std::vector<absl::string_view> fields = absl::StrSplit(text, ',');
  for (absl::string_view& f : fields) f = absl::StripAsciiWhitespace(f);
  if (fields.size() < 2 || fields.size() > 4) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": expected PICKUP,DROPOFF[,PALLETS[,DUE_TIME]], got ", fields.size(), " field(s)"));
  }
  if (fields[0].empty()) return absl::InvalidArgumentError(absl::StrCat(where, ": the pickup station is empty"));
  if (fields[1].empty()) return absl::InvalidArgumentError(absl::StrCat(where, ": the dropoff station is empty"));
  allocation_v1::OrderItem item;
  item.set_pickup_station(std::string(fields[0]));
  item.set_dropoff_station(std::string(fields[1]));
  if (fields.size() >= 3) {
    int pallets = 0;
    if (!absl::SimpleAtoi(fields[2], &pallets)) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": pallets '", fields[2], "' is not an integer"));
    }
    item.set_pallets(pallets);
  }
  if (fields.size() == 4) {
    double due = 0;
    if (!absl::SimpleAtod(fields[3], &due) || !std::isfinite(due)) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": due time '", fields[3], "' is not a number of seconds"));
    }
    item.set_due_time_s(due);
  }
  return item;
}

gateway_v1::Event EventFromOrder(const allocation_v1::Order& order) {
  gateway_v1::Event event;
  event.set_time(order.history().empty() ? order.created_s()
                                         : order.history(order.history_size() - 1).time_s());
  *event.mutable_order() = OrderToGateway(order);
  return event;
}

gateway_v1::Event EventFromFleet(const fleet_v1::FleetEvent& fleet) {
  gateway_v1::Event event;
  event.set_time(fleet.time_s());
  *event.mutable_fleet() = fleet;
  return event;
}

}  // namespace forklane::services::gateway
