// -----------------------------------------------------------------------------
// File: movingai.h
// -----------------------------------------------------------------------------
//
// Import of MovingAI MAPF benchmark files (Stern et al., SoCS 2019):
// `.map` grids become 4-connected maps with unit-length two-way arcs between
// free cells (`.`, `G`, `S`; every other character is blocked), node id
// "x<col>y<row>", node x = column and y = row; `.scen` files list agents'
// start and goal cells (x = column, y = row, 0-based, origin top-left).
#ifndef FORKLANE_CORE_MAP_MOVINGAI_H_
#define FORKLANE_CORE_MAP_MOVINGAI_H_

#include <string>
#include "absl/strings/string_view.h"
#include <vector>

#include "absl/status/statusor.h"
#include "core/map/warehouse_map.h"

namespace forklane::map {

// kInvalidArgument naming `source_name` and the line: a missing or malformed
// header ("type", "height H", "width W", "map"), fewer or shorter rows than
// declared, a grid with no free cell.
absl::StatusOr<WarehouseMap> ParseMovingAiMap(absl::string_view text, absl::string_view source_name);
absl::StatusOr<WarehouseMap> LoadMovingAiMap(const std::string& path);

struct ScenarioAgent {
  int start_x = 0;
  int start_y = 0;
  int goal_x = 0;
  int goal_y = 0;
  double optimal_length = 0.0;  // the file's column (octile); informative only
};

// Parses a `.scen` file ("version 1" then one agent per line:
// bucket, map, width, height, start x, start y, goal x, goal y, length).
// kInvalidArgument naming `source_name` and the line: a malformed line, a
// cell outside the grid or blocked in `map` (when `map` has grid info).
absl::StatusOr<std::vector<ScenarioAgent>> ParseMovingAiScen(absl::string_view text,
                                                             absl::string_view source_name,
                                                             const WarehouseMap& map);
absl::StatusOr<std::vector<ScenarioAgent>> LoadMovingAiScen(const std::string& path,
                                                            const WarehouseMap& map);

}  // namespace forklane::map

#endif  // FORKLANE_CORE_MAP_MOVINGAI_H_
