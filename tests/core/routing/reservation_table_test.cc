// Unit tests of ReservationTable: closed-interval holds per resource, refusal
// of other owners' overlaps, merging of one owner's holds, releases, free
// intervals and conflict queries; and a randomized comparison against a naive
// list of holds.
#include "core/routing/reservation_table.h"

#include <algorithm>
#include <concepts>
#include <cstdint>
#include <ostream>
#include <random>
#include <type_traits>
#include <vector>

#include "absl/container/flat_hash_set.h"
#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/map_fixtures.h"
#include "tests/testing/status_matchers.h"

namespace forklane::routing {

bool operator==(const Hold& a, const Hold& b) {
  return a.lo == b.lo && a.hi == b.hi && a.owner == b.owner;
}
bool operator==(const Interval& a, const Interval& b) { return a.lo == b.lo && a.hi == b.hi; }
void PrintTo(const Hold& h, std::ostream* os) {
  *os << "[" << h.lo << ", " << h.hi << "] of " << h.owner;
}
void PrintTo(const Interval& i, std::ostream* os) { *os << "[" << i.lo << ", " << i.hi << "]"; }

namespace {

using ::forklane::testing::ArcOf;
using ::forklane::testing::GridMap;
using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

std::vector<Hold> HoldsOf(const ReservationTable& table, ResourceId r) {
  const absl::Span<const Hold> holds = table.holds(r);
  return {holds.begin(), holds.end()};
}

// A resource is neither a node index nor an arc index, nor an int: the
// encoding is the table's (NodeResource / ArcResource, IsNode / NodeOf / ArcOf).
static_assert(!std::is_convertible_v<map::NodeIndex, ResourceId>);
static_assert(!std::is_convertible_v<map::ArcIndex, ResourceId>);
static_assert(!std::is_convertible_v<ResourceId, map::NodeIndex>);
static_assert(!std::is_convertible_v<ResourceId, map::ArcIndex>);
static_assert(!std::is_constructible_v<ResourceId, map::NodeIndex>);
static_assert(!std::is_constructible_v<ResourceId, map::ArcIndex>);
static_assert(!std::is_constructible_v<map::NodeIndex, ResourceId>);
static_assert(!std::is_constructible_v<map::ArcIndex, ResourceId>);
static_assert(!std::is_convertible_v<int, ResourceId>);
static_assert(!std::is_convertible_v<int32_t, ResourceId>);
static_assert(!std::is_convertible_v<ResourceId, int>);
static_assert(!std::equality_comparable_with<ResourceId, int>);
static_assert(!std::equality_comparable_with<ResourceId, map::NodeIndex>);
static_assert(sizeof(ResourceId) == sizeof(int32_t) && std::is_trivially_copyable_v<ResourceId>);
// An owner is none of these either, nor an instant.
static_assert(!std::is_convertible_v<int, OwnerId>);
static_assert(!std::is_convertible_v<OwnerId, int>);
static_assert(!std::is_convertible_v<OwnerId, ResourceId>);
static_assert(!std::is_convertible_v<ResourceId, OwnerId>);
static_assert(!std::is_convertible_v<OwnerId, Ticks>);
static_assert(!std::is_constructible_v<OwnerId, ResourceId>);
static_assert(sizeof(OwnerId) == sizeof(int32_t) && std::is_trivially_copyable_v<OwnerId>);
static_assert(kNoOwner.value() == -1);
// The table's queries take a resource, not a node or an arc index; Reserve
// takes an owner, not an int or a time.
template <typename R>
concept HoldsLookup = requires(const ReservationTable& t, R r) { t.holds(r); };
static_assert(HoldsLookup<ResourceId> && !HoldsLookup<map::NodeIndex> &&
              !HoldsLookup<map::ArcIndex> && !HoldsLookup<int>);
template <typename O>
concept ReservesFor = requires(ReservationTable& t, ResourceId r, O o) { t.Reserve(r, 0, 1, o); };
static_assert(ReservesFor<OwnerId> && !ReservesFor<int> && !ReservesFor<Ticks> &&
              !ReservesFor<ResourceId>);

// --- Errors first. ---

TEST(ReservationTableTest, RejectsUnknownResource) {
  ReservationTable table(2, 1);  // resources 0, 1 (nodes) and 2 (the arc)
  EXPECT_THAT(table.Reserve(ResourceId(3), 0, 10, OwnerId(0)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("unknown resource 3")));
  EXPECT_THAT(table.Reserve(ResourceId(-1), 0, 10, OwnerId(0)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("unknown resource -1")));
  EXPECT_EQ(table.total_holds(), 0u);
}

TEST(ReservationTableTest, RejectsNegativeOwner) {
  ReservationTable table(2, 1);
  EXPECT_THAT(table.Reserve(ResourceId(0), 0, 10, OwnerId(-1)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("negative owner")));
  EXPECT_THAT(table.holds(ResourceId(0)), IsEmpty());
}

TEST(ReservationTableTest, RejectsInvertedInterval) {
  ReservationTable table(2, 1);
  EXPECT_THAT(table.Reserve(ResourceId(0), 10, 9, OwnerId(0)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("[10, 9]")));
  EXPECT_THAT(table.holds(ResourceId(0)), IsEmpty());
}

TEST(ReservationTableTest, RefusesOverlapWithAnotherOwnerAndKeepsTable) {
  ReservationTable table(2, 1);
  ASSERT_THAT(table.Reserve(ResourceId(1), 100, 200, OwnerId(0)), IsOk());
  ASSERT_THAT(table.Reserve(ResourceId(1), 300, 400, OwnerId(0)), IsOk());
  // Overlaps at the single instant 200 (closed intervals).
  EXPECT_THAT(table.Reserve(ResourceId(1), 200, 250, OwnerId(7)),
              StatusIs(absl::StatusCode::kAlreadyExists, HasSubstr("[100, 200] of owner 0")));
  // Spans the gap and touches the second hold.
  EXPECT_THAT(table.Reserve(ResourceId(1), 201, 300, OwnerId(7)),
              StatusIs(absl::StatusCode::kAlreadyExists, HasSubstr("[300, 400] of owner 0")));
  EXPECT_THAT(HoldsOf(table, ResourceId(1)),
              ElementsAre(Hold{100, 200, OwnerId(0)}, Hold{300, 400, OwnerId(0)}));
  EXPECT_EQ(table.total_holds(), 2u);
  EXPECT_THAT(table.resources_of(OwnerId(7)), IsEmpty());
}

TEST(ReservationTableTest, RefusalLeavesSameOwnerHoldsUnmerged) {
  ReservationTable table(2, 1);
  ASSERT_THAT(table.Reserve(ResourceId(0), 0, 10, OwnerId(1)), IsOk());
  ASSERT_THAT(table.Reserve(ResourceId(0), 20, 30, OwnerId(2)), IsOk());
  // Would merge with owner 1's hold, but also overlaps owner 2's: refused whole.
  EXPECT_THAT(table.Reserve(ResourceId(0), 5, 25, OwnerId(1)),
              StatusIs(absl::StatusCode::kAlreadyExists));
  EXPECT_THAT(HoldsOf(table, ResourceId(0)),
              ElementsAre(Hold{0, 10, OwnerId(1)}, Hold{20, 30, OwnerId(2)}));
}

// --- Reserve and lookups. ---

TEST(ReservationTableTest, NumbersNodesThenArcs) {
  ReservationTable table(3, 2);
  EXPECT_EQ(table.num_resources(), 5);
  EXPECT_EQ(table.NodeResource(map::NodeIndex(2)), ResourceId(2));
  EXPECT_EQ(table.ArcResource(map::ArcIndex(0)), ResourceId(3));
  EXPECT_EQ(table.ArcResource(map::ArcIndex(1)), ResourceId(4));
}

// Every node and arc of a small map encodes to its own resource and decodes
// back; every resource of the table decodes to exactly one node or arc.
TEST(ReservationTableTest, ResourceEncodingRoundTripsOnAMap) {
  const map::WarehouseMap m = GridMap(3, 2);  // 6 nodes, 7 arcs
  ASSERT_EQ(m.num_nodes(), 6);
  ASSERT_EQ(m.num_arcs(), 7);
  const ReservationTable table(m.num_nodes(), m.num_arcs());
  ASSERT_EQ(table.num_resources(), 13);
  absl::flat_hash_set<ResourceId> seen;
  for (map::NodeIndex v : m.node_indices()) {
    const ResourceId r = table.NodeResource(v);
    EXPECT_TRUE(table.Contains(r)) << v;
    EXPECT_TRUE(table.IsNode(r)) << v;
    EXPECT_FALSE(table.IsArc(r)) << v;
    EXPECT_EQ(table.NodeOf(r), v);
    EXPECT_EQ(table.ArcOf(r), map::kNoArc) << v;
    EXPECT_TRUE(seen.insert(r).second) << "node " << v << " shares resource " << r;
  }
  for (map::ArcIndex a : m.arc_indices()) {
    const ResourceId r = table.ArcResource(a);
    EXPECT_TRUE(table.Contains(r)) << a;
    EXPECT_TRUE(table.IsArc(r)) << a;
    EXPECT_FALSE(table.IsNode(r)) << a;
    EXPECT_EQ(table.ArcOf(r), a);
    EXPECT_EQ(table.NodeOf(r), map::kNoNode) << a;
    EXPECT_TRUE(seen.insert(r).second) << "arc " << a << " shares resource " << r;
  }
  // ... and that is every resource, each decoding to one node or one arc.
  std::vector<ResourceId> all;
  for (ResourceId r : table.resources()) {
    all.push_back(r);
    EXPECT_TRUE(seen.contains(r)) << r;
    ASSERT_NE(table.IsNode(r), table.IsArc(r)) << r;
    if (table.IsNode(r)) {
      EXPECT_EQ(table.NodeResource(table.NodeOf(r)), r);
    } else {
      EXPECT_EQ(table.ArcResource(table.ArcOf(r)), r);
    }
  }
  EXPECT_EQ(all.size(), seen.size());
  EXPECT_EQ(all.front(), table.NodeResource(map::NodeIndex(0)));  // nodes first, then arcs
  EXPECT_EQ(all.back(), table.ArcResource(map::ArcIndex(m.num_arcs() - 1)));
}

TEST(ReservationTableTest, ResourcesOutsideTheTableDecodeToNothing) {
  const ReservationTable table(3, 2);
  for (const ResourceId r : {ResourceId(-1), ResourceId(5), ResourceId(100)}) {
    EXPECT_FALSE(table.Contains(r)) << r;
    EXPECT_FALSE(table.IsNode(r)) << r;
    EXPECT_FALSE(table.IsArc(r)) << r;
    EXPECT_EQ(table.NodeOf(r), map::kNoNode) << r;
    EXPECT_EQ(table.ArcOf(r), map::kNoArc) << r;
  }
  EXPECT_TRUE(table.Contains(ResourceId(4)));
}

// A hold reserved on an arc's resource is seen there and on no node.
TEST(ReservationTableTest, ArcHoldsStayOnTheirArc) {
  const map::WarehouseMap m = GridMap(3, 2);
  ReservationTable table(m.num_nodes(), m.num_arcs());
  const map::ArcIndex arc = ArcOf(m, "x1y0", "x1y1");
  ASSERT_THAT(table.Reserve(table.ArcResource(arc), 10, 20, OwnerId(0)), IsOk());
  for (ResourceId r : table.resources()) {
    EXPECT_EQ(table.holds(r).size(), table.IsArc(r) && table.ArcOf(r) == arc ? 1u : 0u) << r;
  }
  // An arc index read as a node would have landed elsewhere.
  EXPECT_THAT(table.holds(table.NodeResource(map::NodeIndex(arc.value()))), IsEmpty());
}

TEST(ReservationTableTest, KeepsHoldsSortedPerResource) {
  ReservationTable table(2, 1);
  ASSERT_THAT(table.Reserve(ResourceId(2), 500, 600, OwnerId(1)), IsOk());
  ASSERT_THAT(table.Reserve(ResourceId(2), 0, 99, OwnerId(0)), IsOk());
  ASSERT_THAT(table.Reserve(ResourceId(2), 100, 499, OwnerId(2)), IsOk());  // fills the gap exactly
  EXPECT_THAT(
      HoldsOf(table, ResourceId(2)),
      ElementsAre(Hold{0, 99, OwnerId(0)}, Hold{100, 499, OwnerId(2)}, Hold{500, 600, OwnerId(1)}));
  EXPECT_THAT(table.holds(ResourceId(0)), IsEmpty());
  EXPECT_EQ(table.total_holds(), 3u);
  EXPECT_EQ(table.FirstEndingAtOrAfter(ResourceId(2), 99), 0u);
  EXPECT_EQ(table.FirstEndingAtOrAfter(ResourceId(2), 100), 1u);
  EXPECT_EQ(table.FirstEndingAtOrAfter(ResourceId(2), 601), 3u);
}

TEST(ReservationTableTest, MergesOverlappingHoldsOfSameOwner) {
  ReservationTable table(1, 0);
  ASSERT_THAT(table.Reserve(ResourceId(0), 10, 20, OwnerId(3)), IsOk());
  ASSERT_THAT(table.Reserve(ResourceId(0), 30, 40, OwnerId(3)), IsOk());
  ASSERT_THAT(table.Reserve(ResourceId(0), 50, 60, OwnerId(4)), IsOk());
  ASSERT_THAT(table.Reserve(ResourceId(0), 15, 35, OwnerId(3)), IsOk());  // bridges the first two
  EXPECT_THAT(HoldsOf(table, ResourceId(0)),
              ElementsAre(Hold{10, 40, OwnerId(3)}, Hold{50, 60, OwnerId(4)}));
  EXPECT_EQ(table.total_holds(), 2u);
}

TEST(ReservationTableTest, KeepsAdjacentHoldsOfSameOwnerApart) {
  ReservationTable table(1, 0);
  ASSERT_THAT(table.Reserve(ResourceId(0), 10, 20, OwnerId(3)), IsOk());
  // Touches the first, does not overlap it.
  ASSERT_THAT(table.Reserve(ResourceId(0), 21, 30, OwnerId(3)), IsOk());
  EXPECT_THAT(HoldsOf(table, ResourceId(0)),
              ElementsAre(Hold{10, 20, OwnerId(3)}, Hold{21, 30, OwnerId(3)}));
}

TEST(ReservationTableTest, ReleaseAllRemovesOnlyThatOwner) {
  ReservationTable table(2, 1);
  ASSERT_THAT(table.Reserve(ResourceId(0), 0, 10, OwnerId(0)), IsOk());
  ASSERT_THAT(table.Reserve(ResourceId(0), 20, kForever, OwnerId(1)), IsOk());
  ASSERT_THAT(table.Reserve(ResourceId(2), 5, 8, OwnerId(0)), IsOk());
  table.ReleaseAll(OwnerId(0));
  EXPECT_THAT(table.holds(ResourceId(2)), IsEmpty());
  EXPECT_THAT(HoldsOf(table, ResourceId(0)), ElementsAre(Hold{20, kForever, OwnerId(1)}));
  EXPECT_EQ(table.total_holds(), 1u);
  EXPECT_THAT(table.resources_of(OwnerId(0)), IsEmpty());
  // The released resources are free for anybody again.
  EXPECT_THAT(table.Reserve(ResourceId(0), 0, 19, OwnerId(5)), IsOk());
}

// Reserve accepts any lo <= hi, negative instants included; ReleaseAll must
// still remove everything.
TEST(ReservationTableTest, ReleaseAllRemovesHoldsBeginningBeforeZero) {
  ReservationTable table(1, 0);
  ASSERT_THAT(table.Reserve(ResourceId(0), -50, 10, OwnerId(2)), IsOk());
  table.ReleaseAll(OwnerId(2));
  EXPECT_THAT(HoldsOf(table, ResourceId(0)), IsEmpty());
  EXPECT_EQ(table.total_holds(), 0u);
}

TEST(ReservationTableTest, ReleaseAfterDropsLaterHoldsAndCutsSpanningOnes) {
  ReservationTable table(3, 0);
  // Owner 1: ends before t (kept), spans t (cut), begins after t (dropped).
  ASSERT_THAT(table.Reserve(ResourceId(0), 0, 100, OwnerId(1)), IsOk());
  ASSERT_THAT(table.Reserve(ResourceId(1), 100, kForever, OwnerId(1)), IsOk());
  ASSERT_THAT(table.Reserve(ResourceId(2), 300, 400, OwnerId(1)), IsOk());
  ASSERT_THAT(table.Reserve(ResourceId(2), 0, 50, OwnerId(2)), IsOk());  // another owner: untouched
  table.ReleaseAfter(OwnerId(1), 200);
  EXPECT_THAT(HoldsOf(table, ResourceId(0)), ElementsAre(Hold{0, 100, OwnerId(1)}));
  EXPECT_THAT(HoldsOf(table, ResourceId(1)), ElementsAre(Hold{100, 200, OwnerId(1)}));
  EXPECT_THAT(HoldsOf(table, ResourceId(2)), ElementsAre(Hold{0, 50, OwnerId(2)}));
  EXPECT_EQ(table.total_holds(), 3u);
  // A hold that begins exactly at t keeps the single instant t.
  ASSERT_THAT(table.Reserve(ResourceId(2), 500, 600, OwnerId(1)), IsOk());
  table.ReleaseAfter(OwnerId(1), 500);
  EXPECT_THAT(HoldsOf(table, ResourceId(2)),
              ElementsAre(Hold{0, 50, OwnerId(2)}, Hold{500, 500, OwnerId(1)}));
  // The cut end is free for another owner right after t.
  EXPECT_THAT(table.Reserve(ResourceId(1), 201, 300, OwnerId(3)), IsOk());
}

TEST(ReservationTableTest, FreeIntervalsBetweenHolds) {
  ReservationTable table(1, 0);
  ASSERT_THAT(table.Reserve(ResourceId(0), 10, 19, OwnerId(0)), IsOk());
  ASSERT_THAT(table.Reserve(ResourceId(0), 30, 39, OwnerId(1)), IsOk());
  EXPECT_THAT(table.FreeIntervals(ResourceId(0), 0, 100),
              ElementsAre(Interval{0, 9}, Interval{20, 29}, Interval{40, 100}));
  EXPECT_THAT(table.FreeIntervals(ResourceId(0), 15, 35), ElementsAre(Interval{20, 29}));
  EXPECT_THAT(table.FreeIntervals(ResourceId(0), 12, 18), IsEmpty());
  EXPECT_THAT(table.FreeIntervals(ResourceId(0), 19, 19), IsEmpty());
  EXPECT_THAT(table.FreeIntervals(ResourceId(0), 20, 20), ElementsAre(Interval{20, 20}));
  // Ignoring owner 0 frees its hold.
  EXPECT_THAT(table.FreeIntervals(ResourceId(0), 0, 100, OwnerId(0)),
              ElementsAre(Interval{0, 29}, Interval{40, 100}));
  // Bad queries give nothing.
  EXPECT_THAT(table.FreeIntervals(ResourceId(0), 50, 40), IsEmpty());
  EXPECT_THAT(table.FreeIntervals(ResourceId(1), 0, 10), IsEmpty());
}

// A parked forklift holds its node up to and including kForever: no instant
// of [lo, kForever] is free, even when the query reaches kForever.
TEST(ReservationTableTest, FreeIntervalsUpToForeverExcludeParkedHold) {
  ReservationTable table(1, 0);
  ASSERT_THAT(table.Reserve(ResourceId(0), 5, kForever, OwnerId(0)), IsOk());
  EXPECT_THAT(table.FreeIntervals(ResourceId(0), 0, kForever), ElementsAre(Interval{0, 4}));
}

TEST(ReservationTableTest, ConflictsListsOverlappingHoldsOfOthers) {
  ReservationTable table(1, 0);
  ASSERT_THAT(table.Reserve(ResourceId(0), 10, 19, OwnerId(0)), IsOk());
  ASSERT_THAT(table.Reserve(ResourceId(0), 30, 39, OwnerId(1)), IsOk());
  ASSERT_THAT(table.Reserve(ResourceId(0), 50, kForever, OwnerId(2)), IsOk());
  EXPECT_THAT(table.Conflicts(ResourceId(0), 19, 30),
              ElementsAre(Hold{10, 19, OwnerId(0)}, Hold{30, 39, OwnerId(1)}));
  EXPECT_THAT(table.Conflicts(ResourceId(0), 20, 29), IsEmpty());
  EXPECT_THAT(table.Conflicts(ResourceId(0), 19, 30, OwnerId(0)),
              ElementsAre(Hold{30, 39, OwnerId(1)}));
  EXPECT_THAT(table.Conflicts(ResourceId(0), kForever, kForever),
              ElementsAre(Hold{50, kForever, OwnerId(2)}));
  EXPECT_THAT(table.Conflicts(ResourceId(3), 0, 100), IsEmpty());
}

// --- Randomized comparison with a naive list. ---

// The reference: every hold in one unsorted list, every query a linear scan.
class NaiveTable {
 public:
  explicit NaiveTable(int num_resources) : holds_(static_cast<size_t>(num_resources)) {}

  bool Reserve(ResourceId r, Ticks lo, Ticks hi, OwnerId owner) {
    std::vector<Hold>& v = holds_[r.index()];
    for (const Hold& h : v) {
      if (h.owner != owner && h.lo <= hi && lo <= h.hi) return false;
    }
    Hold merged{lo, hi, owner};
    std::vector<Hold> kept;
    for (const Hold& h : v) {
      if (h.owner == owner && h.lo <= hi && lo <= h.hi) {
        merged.lo = std::min(merged.lo, h.lo);
        merged.hi = std::max(merged.hi, h.hi);
      } else {
        kept.push_back(h);
      }
    }
    kept.push_back(merged);
    v = std::move(kept);
    return true;
  }

  void ReleaseAfter(OwnerId owner, Ticks t) {
    for (std::vector<Hold>& v : holds_) {
      std::vector<Hold> kept;
      for (Hold h : v) {
        if (h.owner == owner) {
          if (h.lo > t) continue;
          h.hi = std::min(h.hi, t);
        }
        kept.push_back(h);
      }
      v = std::move(kept);
    }
  }

  void ReleaseAll(OwnerId owner) {
    for (std::vector<Hold>& v : holds_) {
      std::erase_if(v, [owner](const Hold& h) { return h.owner == owner; });
    }
  }

  std::vector<Hold> Sorted(ResourceId r) const {
    std::vector<Hold> v = holds_[r.index()];
    std::sort(v.begin(), v.end(), [](const Hold& a, const Hold& b) { return a.lo < b.lo; });
    return v;
  }

  // Instant by instant: fine for the small time range of the test.
  std::vector<Interval> FreeIntervals(ResourceId r, Ticks from, Ticks to, OwnerId ignore) const {
    std::vector<Interval> free;
    for (Ticks t = from; t <= to; ++t) {
      bool held = false;
      for (const Hold& h : holds_[r.index()]) {
        if (h.owner != ignore && h.lo <= t && t <= h.hi) held = true;
      }
      if (held) continue;
      if (!free.empty() && free.back().hi == t - 1) {
        free.back().hi = t;
      } else {
        free.push_back({t, t});
      }
    }
    return free;
  }

  std::vector<Hold> Conflicts(ResourceId r, Ticks lo, Ticks hi, OwnerId ignore) const {
    std::vector<Hold> found;
    for (const Hold& h : Sorted(r)) {
      if (h.owner != ignore && h.lo <= hi && lo <= h.hi) found.push_back(h);
    }
    return found;
  }

  size_t total() const {
    size_t n = 0;
    for (const std::vector<Hold>& v : holds_) n += v.size();
    return n;
  }

 private:
  std::vector<std::vector<Hold>> holds_;
};

TEST(ReservationTableTest, MatchesNaiveReferenceOnRandomOperations) {
  constexpr int kNodes = 4;
  constexpr int kArcs = 3;
  constexpr int kResources = kNodes + kArcs;
  constexpr Ticks kSpan = 200;
  ReservationTable table(kNodes, kArcs);
  NaiveTable naive(kResources);
  std::mt19937 rng(20240611);
  auto uniform = [&rng](int64_t lo, int64_t hi) {
    return std::uniform_int_distribution<int64_t>(lo, hi)(rng);
  };
  int refused = 0;
  int accepted = 0;
  for (int op = 0; op < 20000; ++op) {
    SCOPED_TRACE(::testing::Message() << "operation #" << op);
    const auto r = static_cast<ResourceId>(uniform(0, kResources - 1));
    const auto owner = static_cast<OwnerId>(uniform(0, 3));
    const int64_t kind = uniform(0, 99);
    if (kind < 70) {
      const Ticks lo = uniform(0, kSpan);
      const Ticks hi = uniform(0, 9) == 0 ? kForever : lo + uniform(0, 20);
      const bool ok = naive.Reserve(r, lo, hi, owner);
      const absl::Status status = table.Reserve(r, lo, hi, owner);
      ASSERT_EQ(status.ok(), ok) << status << " reserving [" << lo << ", " << hi << "] on " << r
                                 << " for " << owner;
      if (!ok) {
        ASSERT_EQ(status.code(), absl::StatusCode::kAlreadyExists);
        ++refused;
      } else {
        ++accepted;
      }
    } else if (kind < 80) {
      const Ticks t = uniform(0, kSpan);
      naive.ReleaseAfter(owner, t);
      table.ReleaseAfter(owner, t);
    } else if (kind < 83) {
      naive.ReleaseAll(owner);
      table.ReleaseAll(owner);
    } else if (kind < 93) {
      const Ticks from = uniform(0, kSpan);
      const Ticks to = from + uniform(0, 60);
      const OwnerId ignore = uniform(0, 1) == 0 ? kNoOwner : owner;
      ASSERT_EQ(table.FreeIntervals(r, from, to, ignore), naive.FreeIntervals(r, from, to, ignore))
          << "free intervals of " << r << " in [" << from << ", " << to << "] ignoring " << ignore;
    } else {
      const Ticks lo = uniform(0, kSpan);
      const Ticks hi = lo + uniform(0, 30);
      const OwnerId ignore = uniform(0, 1) == 0 ? kNoOwner : owner;
      ASSERT_EQ(table.Conflicts(r, lo, hi, ignore), naive.Conflicts(r, lo, hi, ignore));
    }
    // The whole table agrees after every operation.
    for (ResourceId q : table.resources()) {
      ASSERT_EQ(HoldsOf(table, q), naive.Sorted(q)) << "holds of resource " << q;
    }
    ASSERT_EQ(table.total_holds(), naive.total());
  }
  // The mix exercised both outcomes of Reserve.
  EXPECT_GT(refused, 1000);
  EXPECT_GT(accepted, 1000);
}

// Issue 13: past holds are forgotten, and nothing from then on changes.
TEST(ReservationTableTest, PruneBeforeForgetsEndedHoldsOnly) {
  ReservationTable table(2, 1);
  const ResourceId n0 = table.NodeResource(map::NodeIndex(0)), n1 = table.NodeResource(map::NodeIndex(1));
  const ResourceId arc = table.ArcResource(map::ArcIndex(0));
  const OwnerId a(0), b(1), c(2);
  ASSERT_THAT(table.Reserve(n0, 0, 10, a), IsOk());
  ASSERT_THAT(table.Reserve(n0, 20, 30, b), IsOk());
  ASSERT_THAT(table.Reserve(n0, 40, kForever, a), IsOk());
  ASSERT_THAT(table.Reserve(n1, 5, 19, b), IsOk());
  ASSERT_THAT(table.Reserve(arc, 0, 100, c), IsOk());
  const std::vector<Interval> free_before = table.FreeIntervals(n0, 20, 50);
  EXPECT_EQ(table.PruneBefore(20), 2u);  // [0, 10] and [5, 19]: [20, 30] ends at 30
  EXPECT_THAT(table.holds(n0), ElementsAre(Hold{20, 30, b}, Hold{40, kForever, a}));
  EXPECT_TRUE(table.holds(n1).empty());
  EXPECT_THAT(table.holds(arc), ElementsAre(Hold{0, 100, c}));
  EXPECT_EQ(table.total_holds(), 3u);
  EXPECT_EQ(table.FreeIntervals(n0, 20, 50), free_before);
  EXPECT_THAT(table.resources_of(a), ElementsAre(n0));
  EXPECT_THAT(table.resources_of(b), ElementsAre(n0));
  EXPECT_THAT(table.resources_of(c), ElementsAre(arc));
  EXPECT_EQ(table.PruneBefore(20), 0u);
  table.ReleaseAll(a);
  EXPECT_THAT(table.holds(n0), ElementsAre(Hold{20, 30, b}));
  EXPECT_EQ(table.total_holds(), 2u);
}

// Randomized: after pruning at t, every lookup from t on answers as the
// unpruned table does; the owner lists stay bounded by what is held.
TEST(ReservationTableTest, PrunedTableAnswersLikeTheFullOneFromThePruneTimeOn) {
  std::mt19937 rng(5);
  ReservationTable full(6, 4), pruned(6, 4);
  Ticks t = 0;
  for (int round = 0; round < 200; ++round) {
    for (int k = 0; k < 20; ++k) {
      const ResourceId r(static_cast<int32_t>(rng() % 10));
      const Ticks lo = t + static_cast<Ticks>(rng() % 50);
      const Ticks hi = lo + static_cast<Ticks>(rng() % 20);
      const OwnerId o(static_cast<int32_t>(rng() % 3));
      const absl::Status s = full.Reserve(r, lo, hi, o);
      ASSERT_EQ(pruned.Reserve(r, lo, hi, o).code(), s.code());
    }
    t += 25;
    pruned.PruneBefore(t);
    for (ResourceId r : full.resources()) {
      for (Ticks from = t; from < t + 80; from += 7) {
        ASSERT_EQ(pruned.FreeIntervals(r, from, from + 30), full.FreeIntervals(r, from, from + 30));
        ASSERT_EQ(pruned.Conflicts(r, from, from + 30), full.Conflicts(r, from, from + 30));
      }
    }
    for (int o = 0; o < 3; ++o) ASSERT_LE(pruned.resources_of(OwnerId(o)).size(), 10u);
  }
  EXPECT_LT(pruned.total_holds(), full.total_holds() / 10);
}

}  // namespace
}  // namespace forklane::routing
