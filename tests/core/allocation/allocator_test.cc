// Unit tests of the Hungarian solver (against brute force), of Allocate and of
// SplitIntoStops.
#include "core/allocation/allocator.h"

#include <cstddef>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/allocation/assignment_brute_force.h"
#include "tests/core/allocation/test_map.h"
#include "tests/testing/status_matchers.h"

namespace forklane::allocation {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using testing::kCh;
using testing::kDep;
using testing::kS1;
using testing::kU1;
using testing::kU2;

using testing::BruteForce;
using testing::Matrix;
using testing::Score;
using testing::ScoreOf;

TEST(SolveAssignmentTest, MatchesBruteForceOnRandomMatrices) {
  std::mt19937 rng(20100503);
  std::uniform_int_distribution<int> size(1, 6);
  std::uniform_int_distribution<int> value(0, 50);
  std::bernoulli_distribution forbidden(0.2);
  for (int trial = 0; trial < 200; ++trial) {
    const size_t rows = static_cast<size_t>(size(rng));
    const size_t cols = static_cast<size_t>(size(rng));
    Matrix cost(rows, std::vector<double>(cols));
    for (auto& row : cost) {
      for (double& c : row) c = forbidden(rng) ? kForbidden : value(rng);
    }
    SCOPED_TRACE(absl::StrCat("trial ", trial, ": ", rows, " x ", cols));
    const std::vector<int> column_of = SolveAssignment(cost);
    ASSERT_EQ(column_of.size(), rows);
    const Score got = ScoreOf(cost, column_of);
    std::vector<bool> used(cols, false);
    Score best{-1, 0.0};
    BruteForce(cost, 0, used, {}, best);
    EXPECT_EQ(got.pairs, best.pairs);
    EXPECT_DOUBLE_EQ(got.cost, best.cost);
  }
}

// Many orders for a few forklifts (and the other way round): the search runs
// over the smaller side; the optimum is still the brute force's.
TEST(SolveAssignmentTest, MatchesBruteForceOnLongThinMatrices) {
  std::mt19937 rng(20261214);
  std::uniform_int_distribution<int> value(0, 500);
  std::bernoulli_distribution forbidden(0.1);
  for (int trial = 0; trial < 10; ++trial) {
    const bool tall = trial % 2 == 0;
    const size_t rows = tall ? 40 : 3;
    const size_t cols = tall ? 3 : 40;
    Matrix cost(rows, std::vector<double>(cols));
    for (auto& row : cost) {
      for (double& c : row) c = forbidden(rng) ? kForbidden : value(rng);
    }
    SCOPED_TRACE(absl::StrCat("trial ", trial, ": ", rows, " x ", cols));
    const std::vector<int> column_of = SolveAssignment(cost);
    ASSERT_EQ(column_of.size(), rows);
    const Score got = ScoreOf(cost, column_of);
    std::vector<bool> used(cols, false);
    Score best{-1, 0.0};
    BruteForce(cost, 0, used, {}, best);
    EXPECT_EQ(got.pairs, best.pairs);
    EXPECT_DOUBLE_EQ(got.cost, best.cost);
  }
}

TEST(SolveAssignmentTest, BeatsTheGreedyChoice) {
  // Greedy takes (0,0) = 1 and is left with (1,1) = 100; the optimum is 2 + 3.
  const Matrix cost = {{1.0, 2.0}, {3.0, 100.0}};
  EXPECT_THAT(SolveAssignment(cost), ElementsAre(1, 0));
}

TEST(SolveAssignmentTest, MoreRowsThanColumnsLeavesTheCostliestOut) {
  const Matrix cost = {{5.0}, {1.0}, {3.0}};
  EXPECT_THAT(SolveAssignment(cost), ElementsAre(-1, 0, -1));
}

TEST(SolveAssignmentTest, NeverUsesForbiddenPairs) {
  const Matrix cost = {{kForbidden, 1.0}, {kForbidden, kForbidden}};
  EXPECT_THAT(SolveAssignment(cost), ElementsAre(1, -1));
}

TEST(SolveAssignmentTest, PrefersMorePairsOverLowerCost) {
  // Row 0 alone on column 0 costs 0, but then row 1 (only column 0 allowed)
  // is left out; two pairs at 10 + 10 are preferred.
  const Matrix cost = {{0.0, 10.0}, {10.0, kForbidden}};
  EXPECT_THAT(SolveAssignment(cost), ElementsAre(1, 0));
}

TEST(SolveAssignmentTest, HandlesNoColumnsAndNoRows) {
  EXPECT_THAT(SolveAssignment(Matrix{{}, {}}), ElementsAre(-1, -1));
  EXPECT_THAT(SolveAssignment(Matrix{}), ElementsAre());
}

Order MakeOrder(std::string id, std::string pickup, std::string dropoff,
                std::optional<double> due_s = std::nullopt, int pallets = 1) {
  Order order;
  order.id = id;
  order.request_id = "req-" + id;
  order.pickup_station = std::move(pickup);
  order.dropoff_station = std::move(dropoff);
  order.pallets = pallets;
  if (due_s.has_value()) order.due_time = SecondsToTicks(*due_s);
  return order;
}

class AllocateTest : public ::testing::Test {
 protected:
  map::WarehouseMap map_ = testing::LineMap();
  TravelTimeFn travel_ = [this](map::NodeIndex a, map::NodeIndex b) {
    return testing::LineTravel(map_, a, b);
  };
  // F at the depot (x=0), G at the charger (x=50).
  std::vector<IdleForklift> forklifts_ = {{"F", kDep}, {"G", kCh}};
};

TEST_F(AllocateTest, MinimizesTotalApproach) {
  // o1 from L1 (x=10), o2 from L2 (x=20): F-o1 + G-o2 = 10 + 30 beats 20 + 40.
  absl::StatusOr<Allocation> allocation =
      Allocate({MakeOrder("o1", "L1", "U1"), MakeOrder("o2", "L2", "U2")}, forklifts_, map_,
               travel_, {});
  ASSERT_THAT(allocation, IsOk());
  EXPECT_THAT(allocation->assignments,
              ElementsAre(Assignment{"o1", "F", 10.0}, Assignment{"o2", "G", 30.0}));
  EXPECT_THAT(allocation->unassigned_orders, ElementsAre());
}

TEST_F(AllocateTest, LatenessPenaltyMovesAnUrgentOrderToTheForkliftOnTime) {
  // o2 (L2 x=20 -> U2 x=40, 20 s of service) due at 40 s: from F it is done at
  // 20 + 20 = 40 s, from G at 30 + 20 = 50 s, 10 s late: 30 + 10 * 10 = 130.
  // F-o2 + G-o1 = 20 + 40 = 60 beats F-o1 + G-o2 = 10 + 130.
  absl::StatusOr<Allocation> allocation =
      Allocate({MakeOrder("o1", "L1", "U1"), MakeOrder("o2", "L2", "U2", 40.0)}, forklifts_,
               map_, travel_, {});
  ASSERT_THAT(allocation, IsOk());
  EXPECT_THAT(allocation->assignments,
              ElementsAre(Assignment{"o1", "G", 40.0}, Assignment{"o2", "F", 20.0}));
}

TEST_F(AllocateTest, LatenessIsMeasuredFromNow) {
  // The same order due at 40 s, but now = 100 s: late from both forklifts.
  AllocationParams params;
  params.now = SecondsToTicks(100.0);
  params.lateness_weight = 1.0;
  absl::StatusOr<Allocation> allocation =
      Allocate({MakeOrder("o2", "L2", "U2", 40.0)}, {{"F", kDep}}, map_, travel_, params);
  ASSERT_THAT(allocation, IsOk());
  // Done 40 s after now, i.e. at 140 s: 100 s late. 20 + 1 * 100.
  EXPECT_THAT(allocation->assignments, ElementsAre(Assignment{"o2", "F", 120.0}));
}

TEST_F(AllocateTest, NeverAssignsAnUnreachablePair) {
  // F is nearer to L1 but cannot reach it; G can.
  TravelTimeFn blocked_from_depot = [this](map::NodeIndex a, map::NodeIndex b) {
    return a == kDep && b == kS1 ? -1.0 : testing::LineTravel(map_, a, b);
  };
  absl::StatusOr<Allocation> allocation =
      Allocate({MakeOrder("o1", "L1", "U1")}, forklifts_, map_, blocked_from_depot, {});
  ASSERT_THAT(allocation, IsOk());
  EXPECT_THAT(allocation->assignments, ElementsAre(Assignment{"o1", "G", 40.0}));
}

TEST_F(AllocateTest, LeavesOrderNoForkliftReachesUnassigned) {
  TravelTimeFn blocked_to_s1 = [this](map::NodeIndex a, map::NodeIndex b) {
    return b == kS1 && a != kS1 ? -1.0 : testing::LineTravel(map_, a, b);
  };
  absl::StatusOr<Allocation> allocation =
      Allocate({MakeOrder("o1", "L1", "U1"), MakeOrder("o2", "L2", "U2")}, {{"F", kDep}}, map_,
               blocked_to_s1, {});
  ASSERT_THAT(allocation, IsOk());
  EXPECT_THAT(allocation->assignments, ElementsAre(Assignment{"o2", "F", 20.0}));
  EXPECT_THAT(allocation->unassigned_orders, ElementsAre("o1"));
}

TEST_F(AllocateTest, GivesEachForkliftAtMostOneOrder) {
  absl::StatusOr<Allocation> allocation = Allocate(
      {MakeOrder("o1", "L1", "U1"), MakeOrder("o2", "L2", "U2"), MakeOrder("o3", "L1", "U2")},
      {{"F", kDep}}, map_, travel_, {});
  ASSERT_THAT(allocation, IsOk());
  ASSERT_EQ(allocation->assignments.size(), 1u);
  EXPECT_EQ(allocation->assignments[0].forklift_id, "F");
  EXPECT_THAT(allocation->unassigned_orders, ::testing::SizeIs(2));
}

TEST_F(AllocateTest, NoForkliftsLeavesEveryOrderUnassigned) {
  absl::StatusOr<Allocation> allocation =
      Allocate({MakeOrder("o1", "L1", "U1")}, {}, map_, travel_, {});
  ASSERT_THAT(allocation, IsOk());
  EXPECT_THAT(allocation->assignments, ElementsAre());
  EXPECT_THAT(allocation->unassigned_orders, ElementsAre("o1"));
}

TEST_F(AllocateTest, RejectsDuplicateForklift) {
  EXPECT_THAT(Allocate({MakeOrder("o1", "L1", "U1")}, {{"F", kDep}, {"F", kU2}}, map_, travel_,
                       {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("forklift 'F' is listed twice")));
}

TEST_F(AllocateTest, RejectsDuplicateOrder) {
  EXPECT_THAT(Allocate({MakeOrder("o1", "L1", "U1"), MakeOrder("o1", "L2", "U2")}, forklifts_,
                       map_, travel_, {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1' is listed twice")));
}

TEST_F(AllocateTest, RejectsForkliftOffTheMap) {
  EXPECT_THAT(Allocate({MakeOrder("o1", "L1", "U1")}, {{"F", map::NodeIndex(42)}}, map_, travel_,
                       {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("forklift 'F': node 42")));
}

TEST_F(AllocateTest, RejectsUnknownStation) {
  EXPECT_THAT(Allocate({MakeOrder("o1", "L7", "U1")}, forklifts_, map_, travel_, {}),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("order 'o1': station 'L7'")));
}

TEST_F(AllocateTest, RejectsNegativeLatenessWeight) {
  AllocationParams params;
  params.lateness_weight = -1.0;
  EXPECT_THAT(Allocate({MakeOrder("o1", "L1", "U1")}, forklifts_, map_, travel_, params),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("lateness_weight -1")));
}

TEST_F(AllocateTest, RejectsOrderWithUnreachableDropoff) {
  TravelTimeFn one_way = [this](map::NodeIndex a, map::NodeIndex b) {
    return a == kS1 ? -1.0 : testing::LineTravel(map_, a, b);
  };
  EXPECT_THAT(Allocate({MakeOrder("o1", "L1", "U1")}, forklifts_, map_, one_way, {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': no route between pickup 'L1' and dropoff 'U1'")));
}

// Allocate takes only orders that CheckServable accepts, with its errors.
TEST_F(AllocateTest, AssignsOrdersAtThePalletBoundaries) {
  for (int pallets : {1, kMaxPalletsPerOrder}) {
    absl::StatusOr<Allocation> allocation = Allocate(
        {MakeOrder("o1", "L1", "U1", std::nullopt, pallets)}, forklifts_, map_, travel_, {});
    ASSERT_THAT(allocation, IsOk()) << pallets;
    EXPECT_EQ(allocation->assignments.size(), 1u) << pallets;
  }
  for (int pallets : {0, kMaxPalletsPerOrder + 1}) {
    EXPECT_THAT(Allocate({MakeOrder("o1", "L1", "U1", std::nullopt, pallets)}, forklifts_, map_,
                         travel_, {}),
                StatusIs(absl::StatusCode::kInvalidArgument,
                         HasSubstr(absl::StrCat("order 'o1': pallets ", pallets,
                                                " outside [1, 100]"))))
        << pallets;
  }
}

TEST_F(AllocateTest, RejectsOrdersThatBreakAnOrderRule) {
  EXPECT_THAT(Allocate({MakeOrder("", "L1", "U1")}, forklifts_, map_, travel_, {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("empty id")));
  EXPECT_THAT(Allocate({MakeOrder("o1", "U1", "U2")}, forklifts_, map_, travel_, {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': pickup station 'U1' is of kind unloading, "
                                 "not loading")));
  EXPECT_THAT(Allocate({MakeOrder("o1", "L1", "D1")}, forklifts_, map_, travel_, {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("dropoff station 'D1' is of kind depot, not unloading")));
  EXPECT_THAT(Allocate({MakeOrder("o1", "L2", "L2")}, forklifts_, map_, travel_, {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("both station 'L2'")));
  EXPECT_THAT(Allocate({MakeOrder("o1", "L1", "U1", -2.0)}, forklifts_, map_, travel_, {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': due_time -2000 ms is negative")));
  EXPECT_THAT(Allocate({MakeOrder("o1", "L1", "U9")}, forklifts_, map_, travel_, {}),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("(dropoff station 'U9')")));
}

TEST_F(AllocateTest, RejectsAMultiPalletOrderWithNoWayBack) {
  TravelTimeFn no_way_back = [this](map::NodeIndex a, map::NodeIndex b) {
    return a == kU1 && b == kS1 ? -1.0 : testing::LineTravel(map_, a, b);
  };
  EXPECT_THAT(Allocate({MakeOrder("o1", "L1", "U1")}, forklifts_, map_, no_way_back, {}), IsOk());
  EXPECT_THAT(Allocate({MakeOrder("o1", "L1", "U1", std::nullopt, 2)}, forklifts_, map_,
                       no_way_back, {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("(the way back between its 2 pallet trips)")));
}

TEST(SplitIntoStopsTest, TwoPalletsThenTheDepot) {
  EXPECT_THAT(SplitIntoStops(MakeOrder("o1", "L1", "U1", std::nullopt, 2), "D1", true),
              ElementsAre(Stop{"L1", StopKind::kLoad}, Stop{"U1", StopKind::kUnload},
                          Stop{"L1", StopKind::kLoad}, Stop{"U1", StopKind::kUnload},
                          Stop{"D1", StopKind::kDepot}));
}

TEST(SplitIntoStopsTest, OnePalletWithoutDepot) {
  EXPECT_THAT(SplitIntoStops(MakeOrder("o1", "L2", "U2"), "D1", false),
              ElementsAre(Stop{"L2", StopKind::kLoad}, Stop{"U2", StopKind::kUnload}));
}

TEST(SplitIntoStopsTest, NamesStopKinds) {
  EXPECT_EQ(StopKindName(StopKind::kLoad), "load");
  EXPECT_EQ(StopKindName(StopKind::kUnload), "unload");
  EXPECT_EQ(StopKindName(StopKind::kDepot), "depot");
}

}  // namespace
}  // namespace forklane::allocation
