#include "core/map/warehouse_map.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

#include "absl/strings/str_cat.h"

namespace forklane::map {
namespace {

uint64_t PairKey(NodeIndex a, NodeIndex b) {
  const auto lo = static_cast<uint64_t>(std::min(a, b).value());
  const auto hi = static_cast<uint64_t>(std::max(a, b).value());
  return (lo << 32) | hi;
}

}  // namespace

absl::string_view NodeKindName(NodeKind kind) {
  switch (kind) {
    case NodeKind::kAisle: return "aisle";
    case NodeKind::kIntersection: return "intersection";
    case NodeKind::kShelf: return "shelf";
    case NodeKind::kUnloading: return "unloading";
    case NodeKind::kDepot: return "depot";
    case NodeKind::kCharger: return "charger";
  }
  return "aisle";
}

std::optional<NodeKind> ParseNodeKind(absl::string_view name) {
  for (NodeKind kind : {NodeKind::kAisle, NodeKind::kIntersection, NodeKind::kShelf,
                        NodeKind::kUnloading, NodeKind::kDepot, NodeKind::kCharger}) {
    if (NodeKindName(kind) == name) return kind;
  }
  return std::nullopt;
}

absl::string_view StationKindName(StationKind kind) {
  switch (kind) {
    case StationKind::kLoading: return "loading";
    case StationKind::kUnloading: return "unloading";
    case StationKind::kDepot: return "depot";
    case StationKind::kCharger: return "charger";
  }
  return "loading";
}

std::optional<StationKind> ParseStationKind(absl::string_view name) {
  for (StationKind kind : {StationKind::kLoading, StationKind::kUnloading, StationKind::kDepot,
                           StationKind::kCharger}) {
    if (StationKindName(kind) == name) return kind;
  }
  return std::nullopt;
}

double HeadingDeg(const Node& a, const Node& b) {
  return std::atan2(b.y - a.y, b.x - a.x) * 180.0 / std::numbers::pi;
}

double HeadingDeltaDeg(double a_deg, double b_deg) {
  double d = std::fmod(std::fabs(a_deg - b_deg), 360.0);
  if (d > 180.0) d = 360.0 - d;
  return d;
}

absl::StatusOr<WarehouseMap> WarehouseMap::Create(std::string name, std::vector<NodeSpec> nodes,
                                                  std::vector<ArcSpec> arcs,
                                                  std::vector<StationSpec> stations) {
  WarehouseMap map;
  map.name_ = std::move(name);
  map.nodes_.reserve(nodes.size());
  for (size_t i = 0; i < nodes.size(); ++i) {
    NodeSpec& spec = nodes[i];
    if (spec.id.empty()) {
      return absl::InvalidArgumentError(absl::StrCat("node #", i, " has an empty id"));
    }
    if (!std::isfinite(spec.x) || !std::isfinite(spec.y)) {
      return absl::InvalidArgumentError(
          absl::StrCat("node '", spec.id, "' has a non-finite coordinate"));
    }
    const auto [it, inserted] =
        map.node_by_id_.emplace(spec.id, NodeIndex(static_cast<int>(map.nodes_.size())));
    if (!inserted) {
      return absl::InvalidArgumentError(absl::StrCat("duplicate node id '", spec.id, "'"));
    }
    map.nodes_.push_back(Node{std::move(spec.id), spec.x, spec.y, spec.kind});
  }

  map.moves_from_.resize(map.nodes_.size());
  map.moves_into_.resize(map.nodes_.size());
  map.arcs_.reserve(arcs.size());
  for (size_t i = 0; i < arcs.size(); ++i) {
    const ArcSpec& spec = arcs[i];
    const std::string label = absl::StrCat("arc #", i, " '", spec.from, "' -> '", spec.to, "'");
    const auto from = map.node_by_id_.find(spec.from);
    if (from == map.node_by_id_.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat(label, " names unknown node '", spec.from, "'"));
    }
    const auto to = map.node_by_id_.find(spec.to);
    if (to == map.node_by_id_.end()) {
      return absl::InvalidArgumentError(absl::StrCat(label, " names unknown node '", spec.to, "'"));
    }
    if (from->second == to->second) {
      return absl::InvalidArgumentError(absl::StrCat(label, " is a self-loop"));
    }
    const Node& a = map.nodes_[from->second.index()];
    const Node& b = map.nodes_[to->second.index()];
    const double length = spec.length.value_or(std::hypot(b.x - a.x, b.y - a.y));
    if (!(length > 0.0) || !std::isfinite(length)) {
      return absl::InvalidArgumentError(absl::StrCat(
          label, " has length ", length, " m; a length must be a finite number > 0",
          spec.length ? "" : " (the two nodes are at the same position: give a length)"));
    }
    if (spec.speed_limit && (!(*spec.speed_limit > 0.0) || !std::isfinite(*spec.speed_limit))) {
      return absl::InvalidArgumentError(absl::StrCat(label, " has speed limit ", *spec.speed_limit,
                                                     " m/s; it must be a finite number > 0"));
    }
    const ArcIndex arc_index(static_cast<int>(map.arcs_.size()));
    if (!map.arc_by_pair_.emplace(PairKey(from->second, to->second), arc_index).second) {
      return absl::InvalidArgumentError(
          absl::StrCat(label, " duplicates another arc between the same nodes (an arc is one lane "
                              "for both directions: use \"two_way\": true)"));
    }
    map.arcs_.push_back(Arc{from->second, to->second, length, spec.two_way, spec.speed_limit});
    const double heading = HeadingDeg(a, b);
    map.moves_from_[from->second.index()].push_back(
        Move{to->second, arc_index, heading});
    map.moves_into_[to->second.index()].push_back(
        Move{from->second, arc_index, heading});
    if (spec.two_way) {
      const double back = HeadingDeg(b, a);
      map.moves_from_[to->second.index()].push_back(
          Move{from->second, arc_index, back});
      map.moves_into_[from->second.index()].push_back(
          Move{to->second, arc_index, back});
    }
  }

  map.stations_.reserve(stations.size());
  for (size_t i = 0; i < stations.size(); ++i) {
    StationSpec& spec = stations[i];
    if (spec.id.empty()) {
      return absl::InvalidArgumentError(absl::StrCat("station #", i, " has an empty id"));
    }
    const auto node = map.node_by_id_.find(spec.node);
    if (node == map.node_by_id_.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat("station '", spec.id, "' is on unknown node '", spec.node, "'"));
    }
    if (map.moves_into_[node->second.index()].empty()) {
      return absl::InvalidArgumentError(absl::StrCat("station '", spec.id, "' is on node '",
                                                     spec.node, "', which no arc reaches"));
    }
    if (spec.heading_deg && !std::isfinite(*spec.heading_deg)) {
      return absl::InvalidArgumentError(
          absl::StrCat("station '", spec.id, "' has a non-finite heading"));
    }
    if (spec.kind == StationKind::kCharger &&
        map.nodes_[node->second.index()].kind != NodeKind::kCharger) {
      // Forklifts charge at nodes of kind charger: one sent here would never charge.
      return absl::InvalidArgumentError(absl::StrCat(
          "charger station '", spec.id, "' is on node '", spec.node, "' of kind '",
          NodeKindName(map.nodes_[node->second.index()].kind),
          "'; a charger station needs a node of kind 'charger'"));
    }
    if (!map.station_by_id_.emplace(spec.id, map.stations_.size()).second) {
      return absl::InvalidArgumentError(absl::StrCat("duplicate station id '", spec.id, "'"));
    }
    map.stations_.push_back(Station{std::move(spec.id), node->second, spec.kind, spec.heading_deg});
  }
  return map;
}

std::optional<NodeIndex> WarehouseMap::FindNode(absl::string_view id) const {
  const auto it = node_by_id_.find(id);
  if (it == node_by_id_.end()) return std::nullopt;
  return it->second;
}

const Station* WarehouseMap::FindStation(absl::string_view id) const {
  const auto it = station_by_id_.find(id);
  if (it == station_by_id_.end()) return nullptr;
  return &stations_[it->second];
}

std::optional<ArcIndex> WarehouseMap::FindArc(NodeIndex a, NodeIndex b) const {
  const auto it = arc_by_pair_.find(PairKey(a, b));
  if (it == arc_by_pair_.end()) return std::nullopt;
  return it->second;
}

bool WarehouseMap::CanTraverse(ArcIndex arc, NodeIndex from) const {
  const Arc& a = arcs_[arc.index()];
  return a.from == from || (a.two_way && a.to == from);
}

}  // namespace forklane::map
