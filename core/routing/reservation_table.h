// -----------------------------------------------------------------------------
// File: reservation_table.h
// -----------------------------------------------------------------------------
//
// The time windows of every node and arc (Vivaldini et al. 2010, section II.B:
// "the forklift cannot use the same arc or node at the same time"; the list of
// intervals [a_i, b_i] of Step 2). A resource is a node or an arc; an arc is
// one resource for both of its directions.
//
// Resources are numbered nodes first, then arcs: node v is resource v, arc a
// is resource num_nodes + a. That encoding lives here and nowhere else:
// NodeResource / ArcResource make a ResourceId, IsNode / NodeOf / ArcOf take
// one apart. ResourceId, NodeIndex, ArcIndex and OwnerId are distinct types
// (core/common/strong_index.h), so none is taken for another (nor an owner
// for an instant: Reserve(resource, lo, hi, owner)).
//
// Holds are closed intervals of ticks [lo, hi]. The planner converts the plan
// format's rules into them: a node held [arrive, depart] becomes
// [arrive, depart + margin]; an arc driven during the open interval
// (depart, arrive) becomes [depart, arrive - 1 + margin].
//
// Invariants: per resource, holds are sorted by `lo` and pairwise disjoint
// (Reserve refuses a hold that overlaps another forklift's; one that overlaps
// the same forklift's is merged into it). Every lookup is a binary search on
// one resource's holds, O(log n), independent of the table's total size.
#ifndef FORKLANE_CORE_ROUTING_RESERVATION_TABLE_H_
#define FORKLANE_CORE_ROUTING_RESERVATION_TABLE_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "core/common/strong_index.h"
#include "core/common/time.h"
#include "core/map/warehouse_map.h"

namespace forklane::routing {

struct ResourceIdTag {};
// A node or an arc of the table (see the numbering above).
using ResourceId = StrongIndex<ResourceIdTag, int32_t>;
struct OwnerIdTag {};
// Who holds a resource: a forklift's dense index (FleetPlanner's order of
// registration).
using OwnerId = StrongIndex<OwnerIdTag, int32_t>;
inline constexpr OwnerId kNoOwner{-1};

struct Hold {
  Ticks lo = 0;
  Ticks hi = 0;  // inclusive; kForever for a parked forklift
  OwnerId owner = kNoOwner;
};

struct Interval {
  Ticks lo = 0;
  Ticks hi = 0;  // inclusive
};

class ReservationTable {
 public:
  ReservationTable(int num_nodes, int num_arcs);

  // The resource of a node, of an arc.
  ResourceId NodeResource(map::NodeIndex node) const { return ResourceId(node.value()); }
  ResourceId ArcResource(map::ArcIndex arc) const { return ResourceId(num_nodes_ + arc.value()); }
  // Whether `r` is a resource of this table; the resource of a node; of an
  // arc. (A negative index() is above any size.)
  bool Contains(ResourceId r) const { return r.index() < holds_.size(); }
  bool IsNode(ResourceId r) const { return r.index() < static_cast<size_t>(num_nodes_); }
  bool IsArc(ResourceId r) const { return Contains(r) && !IsNode(r); }
  // The node (the arc) whose resource `r` is; kNoNode (kNoArc) when it is
  // not a node's (an arc's).
  map::NodeIndex NodeOf(ResourceId r) const {
    return IsNode(r) ? map::NodeIndex(r.value()) : map::kNoNode;
  }
  map::ArcIndex ArcOf(ResourceId r) const {
    return IsArc(r) ? map::ArcIndex(r.value() - num_nodes_) : map::kNoArc;
  }
  int num_resources() const { return static_cast<int>(holds_.size()); }
  // Every resource: the nodes' first, then the arcs'.
  IndexRange<ResourceId> resources() const { return {ResourceId(0), ResourceId(num_resources())}; }

  // Adds the hold [lo, hi] for `owner`. Errors: kInvalidArgument for an unknown
  // resource, a negative owner or lo > hi; kAlreadyExists when the interval
  // overlaps another owner's hold (the message names it). Nothing changes on
  // error.
  absl::Status Reserve(ResourceId resource, Ticks lo, Ticks hi, OwnerId owner);

  // Removes every hold of `owner`.
  void ReleaseAll(OwnerId owner);
  // Removes `owner`'s holds that begin after `t` and cuts those that span `t`
  // so that they end at `t`.
  void ReleaseAfter(OwnerId owner, Ticks t);
  // Forgets every hold that ended before `t` (hi < t), of every owner, and
  // returns how many. No lookup from `t` on sees a difference: FreeIntervals
  // and Conflicts from any time >= t give what they gave before (holds are
  // sorted and disjoint, so the pruned ones are a prefix of each resource's
  // list, which holds() and the indices of FirstEndingAtOrAfter lose).
  // resources_of() is rebuilt from the holds left. O(resources + holds). The routing core calls it as
  // warehouse time passes (FleetPlanner, "Pruning"), so the table holds the
  // present and the future, not the whole past.
  size_t PruneBefore(Ticks t);

  // The holds of one resource, sorted by lo and disjoint.
  absl::Span<const Hold> holds(ResourceId resource) const {
    return holds_[resource.index()];
  }
  // Maximal free sub-intervals of [from, to] on `resource`, ignoring the holds
  // of `ignore` (kNoOwner: ignore none).
  std::vector<Interval> FreeIntervals(ResourceId resource, Ticks from, Ticks to,
                                      OwnerId ignore = kNoOwner) const;
  // Holds on `resource` of owners other than `ignore` that overlap [lo, hi].
  std::vector<Hold> Conflicts(ResourceId resource, Ticks lo, Ticks hi,
                              OwnerId ignore = kNoOwner) const;
  // Index of the first hold whose hi >= t (holds(resource).size() if none).
  size_t FirstEndingAtOrAfter(ResourceId resource, Ticks t) const;

  size_t total_holds() const { return total_holds_; }
  // Resources on which `owner` holds something (may list one twice).
  const std::vector<ResourceId>& resources_of(OwnerId owner) const;

 private:
  int num_nodes_;
  std::vector<std::vector<Hold>> holds_;
  StrongVector<OwnerId, std::vector<ResourceId>> by_owner_;
  size_t total_holds_ = 0;
};

}  // namespace forklane::routing

#endif  // FORKLANE_CORE_ROUTING_RESERVATION_TABLE_H_
