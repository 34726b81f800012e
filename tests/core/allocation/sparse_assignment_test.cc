// Unit tests of the scalable assignment: the sparse exact solver
// (SolveSparseAssignment) against brute force and the Hungarian method, and
// the candidate pruning (SolveAssignmentOnCandidates, Allocate on large
// rounds) against the exact optimum, on random and degenerate cases.
#include "core/allocation/sparse_assignment.h"

#include <cmath>
#include <cstddef>
#include <limits>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/allocation/allocator.h"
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
using testing::BestScore;
using testing::Matrix;
using testing::Score;
using testing::ScoreOf;

// Every allowed pair of `cost` as a candidate.
std::vector<std::vector<Candidate>> AllPairs(const Matrix& cost) {
  std::vector<std::vector<Candidate>> lists(cost.size());
  for (size_t i = 0; i < cost.size(); ++i) {
    for (size_t j = 0; j < cost[i].size(); ++j) {
      if (cost[i][j] != kForbidden) lists[i].push_back({static_cast<int>(j), cost[i][j]});
    }
  }
  return lists;
}

int Columns(const Matrix& cost) { return cost.empty() ? 0 : static_cast<int>(cost[0].size()); }

Matrix RandomMatrix(std::mt19937& rng, size_t rows, size_t cols, double forbidden_p, int max_value) {
  std::uniform_int_distribution<int> value(0, max_value);
  std::bernoulli_distribution forbidden(forbidden_p);
  Matrix cost(rows, std::vector<double>(cols));
  for (auto& row : cost) {
    for (double& c : row) c = forbidden(rng) ? kForbidden : value(rng);
  }
  return cost;
}

// Forklifts and pickups at random points of a 200 x 100 m hall; cost = the
// Manhattan distance at 1 m/s (the shape of real travel times).
Matrix GeometricMatrix(std::mt19937& rng, size_t orders, size_t forklifts) {
  std::uniform_real_distribution<double> x(0.0, 200.0), y(0.0, 100.0);
  std::vector<std::pair<double, double>> o(orders), f(forklifts);
  for (auto& p : o) p = {x(rng), y(rng)};
  for (auto& p : f) p = {x(rng), y(rng)};
  Matrix cost(orders, std::vector<double>(forklifts));
  for (size_t i = 0; i < orders; ++i) {
    for (size_t j = 0; j < forklifts; ++j) {
      cost[i][j] = std::abs(o[i].first - f[j].first) + std::abs(o[i].second - f[j].second);
    }
  }
  return cost;
}

// True when some row without a column has an allowed, unused column.
bool LeavesAnAllowedPairOpen(const Matrix& cost, const std::vector<int>& column_of) {
  std::vector<bool> used(static_cast<size_t>(Columns(cost)), false);
  for (int j : column_of) {
    if (j >= 0) used[static_cast<size_t>(j)] = true;
  }
  for (size_t i = 0; i < cost.size(); ++i) {
    if (column_of[i] >= 0) continue;
    for (size_t j = 0; j < cost[i].size(); ++j) {
      if (!used[j] && cost[i][j] != kForbidden) return true;
    }
  }
  return false;
}

TEST(SparseAssignmentTest, MatchesBruteForceOnRandomMatrices) {
  std::mt19937 rng(1987);
  std::uniform_int_distribution<int> size(1, 7);
  for (int trial = 0; trial < 300; ++trial) {
    const Matrix cost = RandomMatrix(rng, static_cast<size_t>(size(rng)), static_cast<size_t>(size(rng)), 0.3, 50);
    SCOPED_TRACE(absl::StrCat("trial ", trial, ": ", cost.size(), " x ", Columns(cost)));
    const std::vector<int> column_of = SolveSparseAssignment(AllPairs(cost), Columns(cost));
    ASSERT_EQ(column_of.size(), cost.size());
    const Score got = ScoreOf(cost, column_of);
    const Score best = BestScore(cost);
    EXPECT_EQ(got.pairs, best.pairs);
    EXPECT_DOUBLE_EQ(got.cost, best.cost);
  }
}

TEST(SparseAssignmentTest, MatchesTheHungarianMethodOnLargerMatrices) {
  std::mt19937 rng(20261218);
  for (int trial = 0; trial < 12; ++trial) {
    const size_t rows = trial % 3 == 0 ? 80 : trial % 3 == 1 ? 30 : 60;
    const size_t cols = trial % 3 == 0 ? 30 : trial % 3 == 1 ? 80 : 60;
    // Fractional costs, some rows with few allowed pairs.
    Matrix cost = RandomMatrix(rng, rows, cols, trial < 6 ? 0.2 : 0.9, 100000);
    for (auto& row : cost) {
      for (double& c : row) {
        if (c != kForbidden) c /= 7.0;
      }
    }
    SCOPED_TRACE(absl::StrCat("trial ", trial, ": ", rows, " x ", cols));
    const Score got = ScoreOf(cost, SolveSparseAssignment(AllPairs(cost), Columns(cost)));
    const Score exact = ScoreOf(cost, SolveAssignment(cost));
    EXPECT_EQ(got.pairs, exact.pairs);
    EXPECT_NEAR(got.cost, exact.cost, 1e-6 * (1.0 + exact.cost));
  }
}

TEST(SparseAssignmentTest, PrefersMorePairsOverLowerCost) {
  // Row 0 on column 0 is cheap, but row 1 has only column 0.
  EXPECT_THAT(SolveSparseAssignment({{{0, 0.0}, {1, 10.0}}, {{0, 10.0}}}, 2), ElementsAre(1, 0));
  // One column for two rows: the cheaper row gets it, whichever comes first.
  EXPECT_THAT(SolveSparseAssignment({{{0, 10.0}}, {{0, 1.0}}}, 1), ElementsAre(-1, 0));
}

TEST(SparseAssignmentTest, IgnoresInvalidCandidates) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const std::vector<std::vector<Candidate>> lists = {
      {{5, 0.0}, {-1, 0.0}, {0, -1.0}, {0, kNaN}, {0, kForbidden}}, {{0, 3.0}, {0, 1.0}}};
  // Row 0 has no valid candidate; row 1's second listing of column 0 is ignored.
  EXPECT_THAT(SolveSparseAssignment(lists, 2), ElementsAre(-1, 0));
}

TEST(SparseAssignmentTest, HandlesEmptyInputs) {
  EXPECT_THAT(SolveSparseAssignment({}, 3), ElementsAre());
  EXPECT_THAT(SolveSparseAssignment({{}, {}}, 3), ElementsAre(-1, -1));
  EXPECT_THAT(SolveSparseAssignment({{{0, 1.0}}}, 0), ElementsAre(-1));
}

TEST(SparseAssignmentTest, TiesAreBrokenTheSameWayEveryTime) {
  const Matrix cost(20, std::vector<double>(20, 5.0));
  const std::vector<int> first = SolveSparseAssignment(AllPairs(cost), 20);
  EXPECT_EQ(ScoreOf(cost, first).pairs, 20);
  for (int run = 0; run < 3; ++run) EXPECT_EQ(SolveSparseAssignment(AllPairs(cost), 20), first);
}

TEST(CandidateAssignmentTest, IsExactWhenEveryPairIsACandidate) {
  std::mt19937 rng(77);
  std::uniform_int_distribution<int> size(1, 7);
  for (int trial = 0; trial < 200; ++trial) {
    const Matrix cost = RandomMatrix(rng, static_cast<size_t>(size(rng)), static_cast<size_t>(size(rng)), 0.3, 50);
    SCOPED_TRACE(absl::StrCat("trial ", trial, ": ", cost.size(), " x ", Columns(cost)));
    AllocationStats stats;
    const Score got = ScoreOf(cost, SolveAssignmentOnCandidates(cost, 7, &stats));
    const Score best = BestScore(cost);
    EXPECT_FALSE(stats.exact);
    EXPECT_EQ(got.pairs, best.pairs);
    EXPECT_DOUBLE_EQ(got.cost, best.cost);
  }
}

// The pruned rounds against the exact optimum on warehouse-like costs: every
// order served when forklifts suffice, and the total within 2% (measured:
// docs/allocation.md).
TEST(CandidateAssignmentTest, StaysNearTheOptimumOnGeometricCosts) {
  std::mt19937 rng(13);
  for (const auto& [orders, forklifts] : {std::pair<size_t, size_t>{150, 150}, {200, 60}, {60, 200}}) {
    const Matrix cost = GeometricMatrix(rng, orders, forklifts);
    SCOPED_TRACE(absl::StrCat(orders, " orders x ", forklifts, " forklifts"));
    AllocationStats stats;
    const std::vector<int> column_of = SolveAssignmentOnCandidates(cost, 12, &stats);
    const Score got = ScoreOf(cost, column_of);
    const Score exact = ScoreOf(cost, SolveAssignment(cost));
    EXPECT_EQ(got.pairs, exact.pairs);
    EXPECT_LE(got.cost, exact.cost * 1.02) << "exact " << exact.cost;
    std::cout << orders << " x " << forklifts << ": " << (got.cost / exact.cost - 1) * 100 << "% over the optimum\n";
    EXPECT_GE(got.cost, exact.cost - 1e-6);
    EXPECT_LE(stats.candidate_pairs, static_cast<int64_t>(2 * 12 * std::max(orders, forklifts) * stats.passes));
  }
}

TEST(CandidateAssignmentTest, MoreOrdersThanForkliftsAndTheReverse) {
  std::mt19937 rng(5);
  for (const auto& [orders, forklifts] : {std::pair<size_t, size_t>{300, 7}, {7, 300}}) {
    const Matrix cost = GeometricMatrix(rng, orders, forklifts);
    SCOPED_TRACE(absl::StrCat(orders, " orders x ", forklifts, " forklifts"));
    const Score got = ScoreOf(cost, SolveAssignmentOnCandidates(cost, 4));
    const Score exact = ScoreOf(cost, SolveAssignment(cost));
    EXPECT_EQ(got.pairs, 7);
    EXPECT_LE(got.cost, exact.cost * 1.02) << "exact " << exact.cost;
    std::cout << orders << " x " << forklifts << ": " << (got.cost / exact.cost - 1) * 100 << "% over the optimum\n";
  }
}

TEST(CandidateAssignmentTest, EqualCostsStillServeEveryOrder) {
  // Every order at one pickup, every forklift as far: all ties. Each order's
  // and each forklift's candidates are the same few, so the first pass pairs
  // only a few; the later passes and the greedy one serve the rest.
  const Matrix cost(100, std::vector<double>(100, 30.0));
  AllocationStats stats;
  const std::vector<int> column_of = SolveAssignmentOnCandidates(cost, 3, &stats);
  EXPECT_EQ(ScoreOf(cost, column_of).pairs, 100);
  EXPECT_GT(stats.passes, 1);
  EXPECT_EQ(SolveAssignmentOnCandidates(cost, 3), column_of);  // deterministic
}

TEST(CandidateAssignmentTest, NeverUsesUnreachablePairsAndLeavesNoneOpen) {
  std::mt19937 rng(99);
  for (int trial = 0; trial < 20; ++trial) {
    Matrix cost = GeometricMatrix(rng, 120, 90);
    std::bernoulli_distribution unreachable(trial < 10 ? 0.5 : 0.97);
    for (auto& row : cost) {
      for (double& c : row) {
        if (unreachable(rng)) c = kForbidden;
      }
    }
    SCOPED_TRACE(absl::StrCat("trial ", trial));
    const std::vector<int> column_of = SolveAssignmentOnCandidates(cost, 5);
    const Score got = ScoreOf(cost, column_of);  // fails on a forbidden pair
    EXPECT_FALSE(LeavesAnAllowedPairOpen(cost, column_of));
    EXPECT_LE(got.pairs, ScoreOf(cost, SolveAssignment(cost)).pairs);
  }
  // An order no forklift reaches stays out.
  EXPECT_THAT(SolveAssignmentOnCandidates({{kForbidden, kForbidden}, {1.0, 2.0}}, 1), ElementsAre(-1, 0));
}

Order MakeOrder(std::string id, std::string pickup, std::string dropoff) {
  Order order;
  order.id = id;
  order.request_id = "req-" + id;
  order.pickup_station = std::move(pickup);
  order.dropoff_station = std::move(dropoff);
  return order;
}

class LargeRoundTest : public ::testing::Test {
 protected:
  map::WarehouseMap map_ = testing::LineMap();
  TravelTimeFn travel_ = [this](map::NodeIndex a, map::NodeIndex b) { return testing::LineTravel(map_, a, b); };
};

TEST_F(LargeRoundTest, RefusesBadParameters) {
  AllocationParams params;
  params.candidates = 0;
  EXPECT_THAT(Allocate({}, {}, map_, travel_, params), StatusIs(absl::StatusCode::kInvalidArgument));
  params.candidates = 1;
  params.exact_max_work = -1;
  EXPECT_THAT(Allocate({}, {}, map_, travel_, params), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST_F(LargeRoundTest, ARoundAboveTheLimitIsSolvedOnCandidates) {
  // F at the depot (x=0), G at the charger (x=50); o1 from L1 (x=10), o2 from
  // L2 (x=20): the optimum F-o1 + G-o2 = 10 + 30, also with one candidate each.
  const std::vector<Order> orders = {MakeOrder("o1", "L1", "U1"), MakeOrder("o2", "L2", "U2")};
  const std::vector<IdleForklift> forklifts = {{"F", testing::kDep}, {"G", testing::kCh}};
  AllocationParams params;
  params.exact_max_work = 7;  // 2 x 2 x 2 = 8 is above
  params.candidates = 1;
  absl::StatusOr<Allocation> allocation = Allocate(orders, forklifts, map_, travel_, params);
  ASSERT_THAT(allocation, IsOk());
  EXPECT_FALSE(allocation->stats.exact);
  EXPECT_THAT(allocation->assignments, ElementsAre(Assignment{"o1", "F", 10.0}, Assignment{"o2", "G", 30.0}));
  params.exact_max_work = 8;
  allocation = Allocate(orders, forklifts, map_, travel_, params);
  ASSERT_THAT(allocation, IsOk());
  EXPECT_TRUE(allocation->stats.exact);
  EXPECT_THAT(allocation->assignments, ElementsAre(Assignment{"o1", "F", 10.0}, Assignment{"o2", "G", 30.0}));
}

}  // namespace
}  // namespace forklane::allocation
