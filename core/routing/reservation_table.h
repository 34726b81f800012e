// -----------------------------------------------------------------------------
// File: reservation_table.h
// -----------------------------------------------------------------------------
//
// The time windows of every node and arc (Vivaldini et al. 2010, section II.B:
// "the forklift cannot use the same arc or node at the same time"; the list of
// intervals [a_i, b_i] of Step 2). A resource is a node or an arc; an arc is
// one resource for both of its directions.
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
#include "core/common/time.h"
#include "core/map/warehouse_map.h"

namespace forklane::routing {

using ResourceId = int32_t;
using OwnerId = int32_t;  // a forklift's dense index
inline constexpr OwnerId kNoOwner = -1;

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

  ResourceId NodeResource(map::NodeIndex node) const { return node; }
  ResourceId ArcResource(map::ArcIndex arc) const { return num_nodes_ + arc; }
  int num_resources() const { return static_cast<int>(holds_.size()); }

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

  // The holds of one resource, sorted by lo and disjoint.
  absl::Span<const Hold> holds(ResourceId resource) const {
    return holds_[static_cast<size_t>(resource)];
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
  std::vector<std::vector<ResourceId>> by_owner_;
  size_t total_holds_ = 0;
};

}  // namespace forklane::routing

#endif  // FORKLANE_CORE_ROUTING_RESERVATION_TABLE_H_
