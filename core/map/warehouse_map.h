// -----------------------------------------------------------------------------
// File: warehouse_map.h
// -----------------------------------------------------------------------------
//
// The warehouse's topological map (Vivaldini et al. 2010, section II.B): named
// nodes with positions in metres, arcs between them, and the stations where a
// forklift loads, unloads, parks or charges.
//
// Invariants of a WarehouseMap (established by Create, which validates
// everything before anything is built, so a bad input yields an error and no
// map at all):
//   * node ids and station ids are unique and non-empty; coordinates finite;
//   * every arc joins two distinct, existing nodes, has a finite length > 0 and
//     an optional speed limit > 0; at most one arc joins any pair of nodes (an
//     arc is one physical lane and one reservation resource for both
//     directions, whether it is one-way or two-way);
//   * every station sits on an existing node that at least one arc enters.
// Nodes and arcs are addressed by dense indices (0..num_nodes()-1,
// 0..num_arcs()-1) in the order given; ids are for people and files. The two
// kinds of index are distinct types (core/common/strong_index.h): a node
// index is never taken for an arc index, nor made from a plain int.
#ifndef FORKLANE_CORE_MAP_WAREHOUSE_MAP_H_
#define FORKLANE_CORE_MAP_WAREHOUSE_MAP_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/common/strong_index.h"

namespace forklane::map {

struct NodeIndexTag {};
struct ArcIndexTag {};
// A node's position in WarehouseMap::nodes(); an arc's in arcs().
using NodeIndex = StrongIndex<NodeIndexTag, int>;
using ArcIndex = StrongIndex<ArcIndexTag, int>;
inline constexpr NodeIndex kNoNode{-1};
inline constexpr ArcIndex kNoArc{-1};
// Vectors with one element per node, or per arc.
template <typename T>
using NodeVector = StrongVector<NodeIndex, T>;
template <typename T>
using ArcVector = StrongVector<ArcIndex, T>;

enum class NodeKind { kAisle, kIntersection, kShelf, kUnloading, kDepot, kCharger };
enum class StationKind { kLoading, kUnloading, kDepot, kCharger };

// Lowercase names used in files: "aisle", "intersection", "shelf",
// "unloading", "depot", "charger" / "loading", "unloading", "depot", "charger".
absl::string_view NodeKindName(NodeKind kind);
std::optional<NodeKind> ParseNodeKind(absl::string_view name);
absl::string_view StationKindName(StationKind kind);
std::optional<StationKind> ParseStationKind(absl::string_view name);

struct NodeSpec {
  std::string id;
  double x = 0.0;  // metres (for MovingAI grids: the column)
  double y = 0.0;  // metres (for MovingAI grids: the row)
  NodeKind kind = NodeKind::kAisle;
};

struct ArcSpec {
  std::string from;
  std::string to;
  // Metres; when absent, the Euclidean distance between the two nodes.
  std::optional<double> length;
  // false: traversable only from `from` to `to`.
  bool two_way = true;
  // m/s; when absent, only the forklift's own maximum speed applies.
  std::optional<double> speed_limit;
};

struct StationSpec {
  std::string id;
  std::string node;
  StationKind kind = StationKind::kLoading;
  // The pre-established orientation (Vivaldini Fig. 3) at which a forklift
  // must stand to load or unload here, in degrees, counter-clockwise from +x.
  // Absent: any heading will do.
  std::optional<double> heading_deg;
};

struct Node {
  std::string id;
  double x = 0.0;
  double y = 0.0;
  NodeKind kind = NodeKind::kAisle;
};

struct Arc {
  NodeIndex from = kNoNode;
  NodeIndex to = kNoNode;
  double length = 0.0;  // metres, > 0
  bool two_way = true;
  std::optional<double> speed_limit;  // m/s
};

struct Station {
  std::string id;
  NodeIndex node = kNoNode;
  StationKind kind = StationKind::kLoading;
  std::optional<double> heading_deg;
};

// One way out of a node: along `arc` to `to`, facing `heading_deg` (the
// direction of travel, degrees counter-clockwise from +x, in [-180, 180]).
struct Move {
  NodeIndex to = kNoNode;
  ArcIndex arc = kNoArc;
  double heading_deg = 0.0;
};

// Set for maps imported from a MovingAI grid: node index of every cell.
struct GridInfo {
  int width = 0;
  int height = 0;
  std::vector<NodeIndex> cell_node;  // row-major, kNoNode for blocked cells
  NodeIndex NodeAt(int x, int y) const {
    if (x < 0 || y < 0 || x >= width || y >= height) return kNoNode;
    return cell_node[static_cast<size_t>(y) * static_cast<size_t>(width) + static_cast<size_t>(x)];
  }
};

class WarehouseMap {
 public:
  // Validates the specs (see the invariants above) and builds the map.
  // Errors (kInvalidArgument, with a message naming the offending item):
  // duplicate or empty ids, non-finite coordinates, an arc naming an unknown
  // node, a self-loop, a non-positive or non-finite length or speed limit, a
  // second arc between the same two nodes, a station on an unknown node or on
  // a node that no arc enters.
  static absl::StatusOr<WarehouseMap> Create(std::string name, std::vector<NodeSpec> nodes,
                                             std::vector<ArcSpec> arcs,
                                             std::vector<StationSpec> stations);

  const std::string& name() const { return name_; }
  int num_nodes() const { return static_cast<int>(nodes_.size()); }
  int num_arcs() const { return static_cast<int>(arcs_.size()); }
  const std::vector<Node>& nodes() const { return nodes_; }
  const std::vector<Arc>& arcs() const { return arcs_; }
  const std::vector<Station>& stations() const { return stations_; }
  const Node& node(NodeIndex i) const { return nodes_[i.index()]; }
  const Arc& arc(ArcIndex i) const { return arcs_[i.index()]; }
  // Every node index (0..num_nodes()-1), every arc index, for range-for loops.
  IndexRange<NodeIndex> node_indices() const { return {NodeIndex(0), NodeIndex(num_nodes())}; }
  IndexRange<ArcIndex> arc_indices() const { return {ArcIndex(0), ArcIndex(num_arcs())}; }
  // True for an index of a node (an arc) of this map; false for kNoNode
  // (kNoArc) and anything else out of range. (One comparison: a negative
  // index() is above any size.)
  bool Contains(NodeIndex i) const { return i.index() < nodes_.size(); }
  bool Contains(ArcIndex i) const { return i.index() < arcs_.size(); }

  // Ways out of `from`, following arc directions.
  const std::vector<Move>& moves_from(NodeIndex from) const { return moves_from_[from.index()]; }
  // Ways into `to`: Move::to holds the node the move starts from.
  const std::vector<Move>& moves_into(NodeIndex to) const { return moves_into_[to.index()]; }

  std::optional<NodeIndex> FindNode(absl::string_view id) const;
  const Station* FindStation(absl::string_view id) const;
  // The arc joining a and b in either direction, if any.
  std::optional<ArcIndex> FindArc(NodeIndex a, NodeIndex b) const;
  // True when the arc may be driven from `from` to `to`.
  bool CanTraverse(ArcIndex arc, NodeIndex from) const;

  const std::optional<GridInfo>& grid() const { return grid_; }
  void set_grid(GridInfo grid) { grid_ = std::move(grid); }

 private:
  WarehouseMap() = default;

  std::string name_;
  std::vector<Node> nodes_;
  std::vector<Arc> arcs_;
  std::vector<Station> stations_;
  std::vector<std::vector<Move>> moves_from_;
  std::vector<std::vector<Move>> moves_into_;
  absl::flat_hash_map<std::string, NodeIndex> node_by_id_;
  absl::flat_hash_map<std::string, size_t> station_by_id_;
  absl::flat_hash_map<uint64_t, ArcIndex> arc_by_pair_;
  std::optional<GridInfo> grid_;
};

// Heading of travel from node a to node b, degrees in [-180, 180].
double HeadingDeg(const Node& a, const Node& b);
// Smallest absolute difference between two headings, degrees in [0, 180].
double HeadingDeltaDeg(double a_deg, double b_deg);

}  // namespace forklane::map

#endif  // FORKLANE_CORE_MAP_WAREHOUSE_MAP_H_
