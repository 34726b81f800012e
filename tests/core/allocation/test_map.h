// The small warehouse shared by the allocation tests: a straight line of nodes
// dep(0) -- s1(10) -- s2(20) -- u1(30) -- u2(40) -- ch(50) (x in metres, two-way
// arcs) with stations D1 (depot on dep), L1, L2 (loading on s1, s2), U1, U2
// (unloading on u1, u2) and C1 (charger on ch). LineTravel drives it at 1 m/s.
#ifndef FORKLANE_TESTS_CORE_ALLOCATION_TEST_MAP_H_
#define FORKLANE_TESTS_CORE_ALLOCATION_TEST_MAP_H_

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "core/map/warehouse_map.h"

namespace forklane::allocation::testing {

inline map::WarehouseMap LineMap() {
  using map::NodeKind;
  using map::StationKind;
  std::vector<map::NodeSpec> nodes = {
      {"dep", 0.0, 0.0, NodeKind::kDepot},      {"s1", 10.0, 0.0, NodeKind::kShelf},
      {"s2", 20.0, 0.0, NodeKind::kShelf},      {"u1", 30.0, 0.0, NodeKind::kUnloading},
      {"u2", 40.0, 0.0, NodeKind::kUnloading},  {"ch", 50.0, 0.0, NodeKind::kCharger}};
  std::vector<map::ArcSpec> arcs;
  for (size_t i = 0; i + 1 < nodes.size(); ++i) {
    arcs.push_back({nodes[i].id, nodes[i + 1].id, std::nullopt, true, std::nullopt});
  }
  std::vector<map::StationSpec> stations = {
      {"D1", "dep", StationKind::kDepot, std::nullopt},
      {"L1", "s1", StationKind::kLoading, std::nullopt},
      {"L2", "s2", StationKind::kLoading, std::nullopt},
      {"U1", "u1", StationKind::kUnloading, std::nullopt},
      {"U2", "u2", StationKind::kUnloading, std::nullopt},
      {"C1", "ch", StationKind::kCharger, std::nullopt}};
  return *map::WarehouseMap::Create("line", nodes, arcs, stations);
}

// Node indices of LineMap, in the order above.
inline constexpr map::NodeIndex kDep{0}, kS1{1}, kS2{2}, kU1{3}, kU2{4}, kCh{5};

// Seconds at 1 m/s along the line.
inline double LineTravel(const map::WarehouseMap& m, map::NodeIndex a, map::NodeIndex b) {
  return std::abs(m.node(a).x - m.node(b).x);
}

}  // namespace forklane::allocation::testing

#endif  // FORKLANE_TESTS_CORE_ALLOCATION_TEST_MAP_H_
