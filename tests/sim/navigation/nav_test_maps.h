// -----------------------------------------------------------------------------
// File: nav_test_maps.h
// -----------------------------------------------------------------------------
//
// Small maps for the local-navigation tests (built with the shared
// testing::MapOrDie, which aborts on invalid specs).
#ifndef FORKLANE_TESTS_SIM_NAVIGATION_NAV_TEST_MAPS_H_
#define FORKLANE_TESTS_SIM_NAVIGATION_NAV_TEST_MAPS_H_

#include <optional>

#include "core/map/warehouse_map.h"
#include "tests/testing/map_fixtures.h"

namespace forklane::sim {

// One straight aisle: A at (0, 0), B at (length, 0), one two-way arc.
inline map::WarehouseMap LineMap(double length) {
  return testing::MapOrDie(
      "line", {{"A", 0.0, 0.0, map::NodeKind::kAisle}, {"B", length, 0.0, map::NodeKind::kAisle}},
      {{"A", "B", std::nullopt, true, std::nullopt}});
}

// Two parallel 10 m aisles 6 m apart joined at both ends, a loop:
// A (0, 0) - B (10, 0), C (0, 6) - D (10, 6), A - C, B - D.
inline map::WarehouseMap LoopMap() {
  return testing::MapOrDie("loop",
                           {{"A", 0.0, 0.0, map::NodeKind::kAisle},
                            {"B", 10.0, 0.0, map::NodeKind::kAisle},
                            {"C", 0.0, 6.0, map::NodeKind::kAisle},
                            {"D", 10.0, 6.0, map::NodeKind::kAisle}},
                           {{"A", "B", std::nullopt, true, std::nullopt},
                            {"C", "D", std::nullopt, true, std::nullopt},
                            {"A", "C", std::nullopt, true, std::nullopt},
                            {"B", "D", std::nullopt, true, std::nullopt}});
}

}  // namespace forklane::sim

#endif  // FORKLANE_TESTS_SIM_NAVIGATION_NAV_TEST_MAPS_H_
