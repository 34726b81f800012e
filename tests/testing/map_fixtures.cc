#include "tests/testing/map_fixtures.h"

#include <cstdio>
#include <cstdlib>
#include <limits>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace forklane::testing {
namespace {

[[noreturn]] void Die(absl::string_view what) {
  std::fprintf(stderr, "map fixture: %s\n", std::string(what).c_str());
  std::abort();
}

}  // namespace

map::WarehouseMap MapOrDie(std::string name, std::vector<map::NodeSpec> nodes,
                           std::vector<map::ArcSpec> arcs, std::vector<map::StationSpec> stations) {
  absl::StatusOr<map::WarehouseMap> built = map::WarehouseMap::Create(
      std::move(name), std::move(nodes), std::move(arcs), std::move(stations));
  if (!built.ok()) Die(built.status().ToString());
  return *std::move(built);
}

map::WarehouseMap CorridorMap(const std::vector<std::string>& ids,
                              std::vector<map::StationSpec> stations) {
  std::vector<map::NodeSpec> nodes;
  std::vector<map::ArcSpec> arcs;
  for (size_t i = 0; i < ids.size(); ++i) {
    nodes.push_back({ids[i], static_cast<double>(i), 0.0, map::NodeKind::kAisle});
    if (i > 0) arcs.push_back({ids[i - 1], ids[i], 1.0, true, std::nullopt});
  }
  return MapOrDie("corridor", std::move(nodes), std::move(arcs), std::move(stations));
}

std::string GridNodeId(int x, int y) { return absl::StrCat("x", x, "y", y); }

map::WarehouseMap GridMap(int width, int height, const std::vector<std::pair<int, int>>& blocked,
                          std::vector<map::StationSpec> stations) {
  const absl::flat_hash_set<std::pair<int, int>> closed(blocked.begin(), blocked.end());
  auto free = [&](int x, int y) {
    return x >= 0 && y >= 0 && x < width && y < height && !closed.contains({x, y});
  };
  std::vector<map::NodeSpec> nodes;
  std::vector<map::ArcSpec> arcs;
  map::GridInfo grid;
  grid.width = width;
  grid.height = height;
  grid.cell_node.assign(static_cast<size_t>(width) * static_cast<size_t>(height), map::kNoNode);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (!free(x, y)) continue;
      grid.cell_node[static_cast<size_t>(y) * static_cast<size_t>(width) + static_cast<size_t>(x)] =
          static_cast<map::NodeIndex>(nodes.size());
      nodes.push_back({GridNodeId(x, y), static_cast<double>(x), static_cast<double>(y),
                       map::NodeKind::kAisle});
      if (free(x - 1, y))
        arcs.push_back({GridNodeId(x - 1, y), GridNodeId(x, y), 1.0, true, std::nullopt});
      if (free(x, y - 1))
        arcs.push_back({GridNodeId(x, y - 1), GridNodeId(x, y), 1.0, true, std::nullopt});
    }
  }
  map::WarehouseMap map = MapOrDie(absl::StrCat("grid", width, "x", height), std::move(nodes),
                                   std::move(arcs), std::move(stations));
  map.set_grid(std::move(grid));
  return map;
}

map::WarehouseMap RandomGridMap(std::mt19937& rng, int min_side, int max_side, int blocked_percent) {
  auto uniform = [&rng](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); };
  const int w = uniform(min_side, max_side);
  const int h = uniform(min_side, max_side);
  std::vector<std::pair<int, int>> blocked;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (uniform(0, 99) < blocked_percent) blocked.push_back({x, y});
    }
  }
  return GridMap(w, h, blocked);
}

map::NodeIndex NodeOf(const map::WarehouseMap& map, absl::string_view id) {
  const std::optional<map::NodeIndex> node = map.FindNode(id);
  if (!node) Die(absl::StrCat("no node '", id, "' in map '", map.name(), "'"));
  return *node;
}

map::ArcIndex ArcOf(const map::WarehouseMap& map, absl::string_view a, absl::string_view b) {
  const std::optional<map::ArcIndex> arc = map.FindArc(NodeOf(map, a), NodeOf(map, b));
  if (!arc) Die(absl::StrCat("no arc '", a, "' -- '", b, "' in map '", map.name(), "'"));
  return *arc;
}

map::MotionModel FreeTurnMotion() {
  map::MotionModel motion;
  motion.max_speed_mps = 1.0;
  motion.turn_rate_dps = std::numeric_limits<double>::infinity();
  motion.load_seconds = 0.0;
  motion.unload_seconds = 0.0;
  motion.safety_margin_seconds = 0.0;
  return motion;
}

map::MotionModel SlowTurnMotion() {
  map::MotionModel motion = FreeTurnMotion();
  motion.turn_rate_dps = 5.0;
  return motion;
}

std::vector<std::string> NodesOf(const routing::Route& route, const map::WarehouseMap& map) {
  std::vector<std::string> ids;
  ids.reserve(route.steps.size());
  for (const routing::RouteStep& step : route.steps) ids.push_back(map.node(step.node).id);
  return ids;
}

std::vector<std::string> TimelineOf(const routing::Route& route, const map::WarehouseMap& map) {
  std::vector<std::string> out;
  out.reserve(route.steps.size());
  for (const routing::RouteStep& step : route.steps) {
    out.push_back(absl::StrCat(map.node(step.node).id, "[", step.arrive, ",", step.depart, "]"));
  }
  return out;
}

int CountTurns(const routing::Route& route, const map::WarehouseMap& map,
               std::optional<double> start_heading_deg, const std::vector<routing::Stop>& stops) {
  constexpr double kTurnThresholdDeg = 1.0;
  int turns = 0;
  std::optional<double> heading = start_heading_deg;
  auto face = [&](double deg) {
    if (heading && map::HeadingDeltaDeg(*heading, deg) > kTurnThresholdDeg) ++turns;
    heading = deg;
  };
  for (size_t k = 0; k < route.steps.size(); ++k) {
    const routing::RouteStep& step = route.steps[k];
    if (step.stop >= 0 && static_cast<size_t>(step.stop) < stops.size() &&
        stops[static_cast<size_t>(step.stop)].heading_deg) {
      face(*stops[static_cast<size_t>(step.stop)].heading_deg);
    }
    if (k + 1 < route.steps.size()) {
      face(map::HeadingDeg(map.node(step.node), map.node(route.steps[k + 1].node)));
    }
  }
  return turns;
}

check::CheckReport CheckFleet(const routing::FleetPlanner& fleet, const map::MotionModel& motion) {
  return check::CheckPlan(fleet.map(), motion, fleet.ExportPlan());
}

std::string DescribeProblems(const check::CheckReport& report) {
  std::vector<std::string> lines;
  lines.reserve(report.problems.size());
  for (const check::Problem& problem : report.problems) lines.push_back(problem.message);
  return absl::StrJoin(lines, "\n");
}

}  // namespace forklane::testing

namespace forklane::routing {
void PrintTo(PlanOutcome outcome, std::ostream* os) { *os << PlanOutcomeName(outcome); }
}  // namespace forklane::routing
