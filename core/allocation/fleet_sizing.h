// -----------------------------------------------------------------------------
// File: fleet_sizing.h
// -----------------------------------------------------------------------------
//
// "How many forklifts do these orders need to finish by their deadlines?"
// (Vivaldini et al. 2010, section III, Step 1: "the routing system checks the
// quantity of robotic forklifts necessary to execute the tasks").
//
// Service model (shared with the allocator). An order of p pallets is p trips
// (one pallet per trip, Fig. 3 of the paper): each trip loads at the pickup,
// drives pickup -> dropoff and unloads; between trips the forklift drives
// back dropoff -> pickup. So
//   service = p * (travel(pickup, dropoff) + load + unload)
//             + (p - 1) * travel(dropoff, pickup)
// and a forklift standing at node x needs travel(x, pickup) more to begin
// (the empty approach).
//
// Method of SizeFleet (docs/allocation.md):
//   1. Lower bound. Let W be the total service of the orders that have a due
//      time and H = (latest due time - now) in seconds. Those orders must all
//      be served within H, so at least L = ceil(W / H) forklifts are needed
//      (approaches only add work). Orders without a due time do not force
//      more forklifts (with no due time at all, L = 1).
//   2. Schedule check. For k = max(1, L), max(1, L) + 1, ..., n (n = the
//      forklifts available): list-schedule the orders on the first k
//      forklifts in earliest-due-date order (orders without a due time last,
//      ties in input order); each order goes to the forklift that would finish
//      it earliest (approach from where that forklift last finished; ties to
//      the lower index). The first k whose schedule meets every due date is
//      the answer.
//   3. If no k <= n works, the answer is n, feasible is false and late_orders
//      lists the orders that the n-forklift schedule finishes late.
// The list schedule is a heuristic, so k is sufficient (the schedule proves
// it) but not necessarily minimal; L is a true lower bound.
#ifndef FORKLANE_CORE_ALLOCATION_FLEET_SIZING_H_
#define FORKLANE_CORE_ALLOCATION_FLEET_SIZING_H_

#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/allocation/order.h"
#include "core/common/time.h"
#include "core/map/warehouse_map.h"

namespace forklane::allocation {

// Driving time in seconds from one node to another; negative (or not finite)
// when `to` cannot be reached from `from`. Callers pass the routing core's
// turn-free travel times; travel(x, x) should be 0.
using TravelTimeFn = std::function<double(map::NodeIndex from, map::NodeIndex to)>;

struct ServiceTimes {
  double load_s = 0.0;    // seconds to pick up one pallet
  double unload_s = 0.0;  // seconds to put one pallet down
};

// True when `seconds` is a usable travel time (finite and >= 0).
bool Reachable(double seconds);

// The service time of the file comment (without the approach), or a negative
// value when pickup -> dropoff (or, for several pallets, dropoff -> pickup)
// is unreachable.
double ServiceSeconds(map::NodeIndex pickup, map::NodeIndex dropoff, int pallets,
                      const TravelTimeFn& travel, const ServiceTimes& times);

// An order that CheckServable accepted: the nodes of its stations and its
// service time (ServiceSeconds).
struct ServableOrder {
  map::NodeIndex pickup = map::kNoNode;
  map::NodeIndex dropoff = map::kNoNode;
  double service_s = 0.0;
};

// The complete check of an order before it is queued, sized or assigned:
// ValidateOrder (order.h), then the reachability rule: every leg the order
// drives must be reachable under `travel`, that is pickup -> dropoff and, for
// more than one pallet, dropoff -> pickup between the trips (an order that
// fails it could never be carried out, and would fail every assignment
// round). Errors: those of ValidateOrder; kInvalidArgument for an unreachable
// leg, naming the order, both stations and the leg:
//   "order 'o1': no route between pickup 'L1' and dropoff 'U1': dropoff
//   station 'U1' cannot be reached from pickup station 'L1' on map 'line'".
// `times` must be finite and >= 0 (SizeFleet and Allocate check it first).
absl::StatusOr<ServableOrder> CheckServable(const Order& order, const map::WarehouseMap& map,
                                            const TravelTimeFn& travel, const ServiceTimes& times);

struct FleetSizing {
  int forklifts_needed = 0;
  bool feasible = true;  // every due date met with forklifts_needed forklifts
  std::vector<std::string> late_orders;  // when infeasible: ids, in schedule order
  double makespan_s = 0.0;  // seconds from `now` until the schedule's last order is done
  std::string method;       // how the answer was found, for logs and replies
};

// Sizes the fleet for `orders` (their pickup and dropoff stations are looked up
// in `map`) given the forklifts available, by their start nodes (depots), with
// the method of the file comment. All times in the result are relative to
// `now`. An order that none of the first k forklifts can reach counts as late.
// Errors: kInvalidArgument for no forklifts, a start node outside the map or
// a negative or non-finite load/unload time; then, for the first order that
// CheckServable refuses, its error (kNotFound for an unknown station,
// kInvalidArgument otherwise).
absl::StatusOr<FleetSizing> SizeFleet(const std::vector<Order>& orders,
                                      const map::WarehouseMap& map,
                                      const std::vector<map::NodeIndex>& forklift_starts,
                                      const TravelTimeFn& travel, const ServiceTimes& times,
                                      Ticks now);

}  // namespace forklane::allocation

#endif  // FORKLANE_CORE_ALLOCATION_FLEET_SIZING_H_
