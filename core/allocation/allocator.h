// -----------------------------------------------------------------------------
// File: allocator.h
// -----------------------------------------------------------------------------
//
// Assignment of queued orders to idle forklifts, and the split of an order into
// the sub-routes a forklift drives (Vivaldini et al. 2010, section III, Step 1
// and Fig. 3).
//
// Assignment (Allocate): one round pairs queued orders with idle forklifts so
// that every order gets at most one forklift ("one task cannot be attributed
// to several robotic forklifts") and every forklift at most one new order. The
// pairs minimize the total cost
//   cost(order, forklift) = approach + lateness_weight * max(0, finish - due)
// where approach is the travel time from the forklift's node to the order's
// pickup, finish = now + approach + the order's service time
// (ServiceSeconds in fleet_sizing.h) and the second term is present only for
// orders with a due time. A pair whose approach is unreachable is never
// assigned. A round of at most AllocationParams::exact_max_work work is
// solved exactly with the Hungarian algorithm (SolveAssignment, O(n^2 m) for
// n = the smaller side). A larger round keeps only a few candidate pairs
// (SolveAssignmentOnCandidates): each order's `candidates` cheapest
// forklifts (for one order, cost grows with the travel time, so these are
// its nearest by travel time) and each forklift's `candidates` cheapest
// orders, solves that sparse problem exactly (sparse_assignment.h), repeats
// on what is left, and lets a last greedy pass give every remaining order a
// forklift that can reach it, if any is still idle. docs/allocation.md
// measures the cost against the exact optimum.
//
// Split (SplitIntoStops): current position -> load -> unload, once per pallet
// trip, then the depot when the forklift is to return there; which depot, and
// when, is the depot rule of depot.h (MissionStops). The routing service plans
// each leg as a sub-route.
//
// This file does not depend on core/routing: travel times come in as a
// function.
#ifndef FORKLANE_CORE_ALLOCATION_ALLOCATOR_H_
#define FORKLANE_CORE_ALLOCATION_ALLOCATOR_H_

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/allocation/fleet_sizing.h"
#include "core/allocation/order.h"
#include "core/common/time.h"
#include "core/map/warehouse_map.h"

namespace forklane::allocation {

// Marks a forbidden pair in a SolveAssignment cost matrix.
inline constexpr double kForbidden = std::numeric_limits<double>::infinity();

// Minimum-cost assignment of rows to columns (Hungarian algorithm with row and
// column potentials, Kuhn-Munkres in the O(n^3) shortest-augmenting-path form;
// n = max(rows, columns)). `cost` is rows x columns with finite entries >= 0
// or kForbidden; a rectangular matrix is padded to a square one with zero-cost
// dummy rows or columns. Among all assignments it first maximizes the number
// of non-forbidden pairs and then minimizes their total cost (forbidden
// entries are replaced by a constant larger than any total of real costs).
// Returns, for each row, its column or -1 (unassigned or only forbidden).
// Precondition: all rows have the same length.
std::vector<int> SolveAssignment(const std::vector<std::vector<double>>& cost);

// How a round was solved.
struct AllocationStats {
  bool exact = true;            // SolveAssignment over every pair
  int passes = 0;               // candidate passes (0 when exact)
  int64_t candidate_pairs = 0;  // candidate pairs over all passes
  int greedy_pairs = 0;         // pairs of the final greedy pass
};

// At most this many candidate passes before the greedy one.
inline constexpr int kCandidatePasses = 8;

// The scalable assignment of the same matrix as SolveAssignment (see the file
// comment): up to kCandidatePasses passes, each keeping for every open row
// its `candidates` cheapest open columns and for every open column its
// `candidates` cheapest open rows (ties to the lower index), solving them
// with SolveSparseAssignment and closing the rows and columns it paired;
// then each row left, in order, takes its cheapest open allowed column. The
// result never uses a forbidden pair, and leaves no row unassigned while an
// open column allows it. With `candidates` >= both sides it is the exact
// optimum. Deterministic. `stats` (optional) is filled.
std::vector<int> SolveAssignmentOnCandidates(const std::vector<std::vector<double>>& cost,
                                             int candidates, AllocationStats* stats = nullptr);

struct IdleForklift {
  std::string id;
  map::NodeIndex node = map::kNoNode;  // where it stands now
};

struct AllocationParams {
  ServiceTimes service;
  // Cost seconds per second of expected lateness.
  double lateness_weight = 10.0;
  Ticks now = 0;
  // Rounds whose exact solution costs at most this much work, s^2 x l for
  // s the smaller and l the larger side (SolveAssignment is O(s^2 l)), are
  // solved exactly; larger ones on candidates (the file comment). 10^8 is
  // 300 forklifts x 1,000 orders, about 4 ms exactly (docs/benchmarks.md,
  // "Assignment rounds"); 1,000 x 1,000 takes 120 ms.
  int64_t exact_max_work = 100'000'000;
  // Candidates per order and per forklift in a larger round (>= 1).
  int candidates = 12;
};

struct Assignment {
  std::string order_id;
  std::string forklift_id;
  double cost_s = 0.0;  // the pair's cost (see the file comment)

  friend bool operator==(const Assignment&, const Assignment&) = default;
};

struct Allocation {
  std::vector<Assignment> assignments;       // in the order of `orders`
  std::vector<std::string> unassigned_orders;  // in the order of `orders`
  AllocationStats stats;
};

// One assignment round (see the file comment) for `orders` (the queued ones)
// and `forklifts` (the idle ones). Errors: kInvalidArgument for negative or
// non-finite service times or lateness weight, a duplicate forklift id or a
// forklift node outside the map, a duplicate order id, candidates < 1 or
// exact_max_work < 0; then, for the first
// order that CheckServable (fleet_sizing.h) refuses, its error (kNotFound for
// an unknown station, kInvalidArgument otherwise).
absl::StatusOr<Allocation> Allocate(const std::vector<Order>& orders,
                                    const std::vector<IdleForklift>& forklifts,
                                    const map::WarehouseMap& map, const TravelTimeFn& travel,
                                    const AllocationParams& params);

enum class StopKind { kLoad, kUnload, kDepot };

// "load", "unload", "depot".
absl::string_view StopKindName(StopKind kind);

struct Stop {
  std::string station;
  StopKind kind = StopKind::kLoad;

  friend bool operator==(const Stop&, const Stop&) = default;
};

// The stops of `order` in driving order (Fig. 3): (pickup, load),
// (dropoff, unload) once per pallet, then (depot_station, depot) when
// `return_to_depot`. A dispatched mission's stops are MissionStops (depot.h).
std::vector<Stop> SplitIntoStops(const Order& order, absl::string_view depot_station,
                                 bool return_to_depot);

}  // namespace forklane::allocation

#endif  // FORKLANE_CORE_ALLOCATION_ALLOCATOR_H_
