#include "core/allocation/depot.h"

#include "absl/strings/string_view.h"

namespace forklane::allocation {

const map::Station* HomeDepot(const map::WarehouseMap& map, map::NodeIndex home) {
  if (!map.Contains(home)) return nullptr;
  for (const map::Station& s : map.stations()) {
    if (s.node == home &&
        (s.kind == map::StationKind::kDepot || s.kind == map::StationKind::kCharger)) {
      return &s;
    }
  }
  return nullptr;
}

std::vector<Stop> MissionStops(const Order& order, const map::WarehouseMap& map,
                               map::NodeIndex home) {
  const map::Station* depot = HomeDepot(map, home);
  return SplitIntoStops(order, depot == nullptr ? absl::string_view() : depot->id,
                        depot != nullptr);
}

const map::Station* DepotToReturnTo(const map::WarehouseMap& map, map::NodeIndex at,
                                    map::NodeIndex home) {
  if (at == home) return nullptr;
  return HomeDepot(map, home);
}

}  // namespace forklane::allocation
