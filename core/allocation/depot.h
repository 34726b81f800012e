// -----------------------------------------------------------------------------
// File: depot.h
// -----------------------------------------------------------------------------
//
// The depot rule (Vivaldini et al. 2010, Fig. 3: a task is driven as
// sub-routes current position -> load -> unload, and "back to the depot when
// idle"; docs/allocation.md, "Depots"):
//
//   - A forklift's home depot is the depot or charger station on its home
//     node, the node it first reported (its first Hello to the fleet
//     monitor). A home node with no such station, or one that is not known,
//     gives no home depot.
//   - Every order mission ends at the home depot: parked there, the forklift
//     blocks no loading or unloading station, so that missions to the same
//     station can be planned one behind the other. Without a home depot the
//     mission ends at its last unload.
//   - An idle forklift that a round leaves without an order (no order for it,
//     or a low battery with every charger taken) is sent to its home depot,
//     unless it already stands on its home node or has no home depot: then it
//     stays where it is.
//   - A trip to a charger is not an order mission: no depot after it.
//
// The dispatcher (services/allocation/dispatcher.h) asks these functions and
// does the I/O; it decides nothing about depots itself.
#ifndef FORKLANE_CORE_ALLOCATION_DEPOT_H_
#define FORKLANE_CORE_ALLOCATION_DEPOT_H_

#include <vector>

#include "core/allocation/allocator.h"
#include "core/allocation/order.h"
#include "core/map/warehouse_map.h"

namespace forklane::allocation {

// The home depot of a forklift whose home node is `home`: the first depot or
// charger station on that node, in the map's order of stations. nullptr when
// `home` is kNoNode (or not a node of `map`) or has no such station.
const map::Station* HomeDepot(const map::WarehouseMap& map, map::NodeIndex home);

// The stops of the mission that carries out `order` for a forklift whose home
// node is `home`: SplitIntoStops' (pickup, load), (dropoff, unload) once per
// pallet, then (home depot, depot) when HomeDepot gives one.
std::vector<Stop> MissionStops(const Order& order, const map::WarehouseMap& map,
                               map::NodeIndex home);

// Where an idle forklift standing at node `at`, left without an order, is
// sent: its home depot; nullptr (it stays) when it has none or already stands
// on its home node.
const map::Station* DepotToReturnTo(const map::WarehouseMap& map, map::NodeIndex at,
                                    map::NodeIndex home);

}  // namespace forklane::allocation

#endif  // FORKLANE_CORE_ALLOCATION_DEPOT_H_
