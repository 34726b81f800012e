// Brute force over every partial assignment of a small cost matrix, and the
// score of an assignment, shared by the assignment tests.
#ifndef FORKLANE_TESTS_CORE_ALLOCATION_ASSIGNMENT_BRUTE_FORCE_H_
#define FORKLANE_TESTS_CORE_ALLOCATION_ASSIGNMENT_BRUTE_FORCE_H_

#include <cstddef>
#include <vector>

#include "core/allocation/allocator.h"
#include "gtest/gtest.h"

namespace forklane::allocation::testing {

using Matrix = std::vector<std::vector<double>>;

// Quality of an assignment: more real pairs first, then lower total cost.
struct Score {
  int pairs = 0;
  double cost = 0.0;
  bool BetterThan(const Score& other) const {
    return pairs != other.pairs ? pairs > other.pairs : cost < other.cost;
  }
};

// Scores `column_of`, failing the test if it uses a column twice or a
// forbidden pair.
inline Score ScoreOf(const Matrix& cost, const std::vector<int>& column_of) {
  Score score;
  std::vector<bool> used(cost.empty() ? 0 : cost[0].size(), false);
  for (size_t i = 0; i < column_of.size(); ++i) {
    const int j = column_of[i];
    if (j < 0) continue;
    EXPECT_FALSE(used[static_cast<size_t>(j)]) << "column " << j << " used twice";
    used[static_cast<size_t>(j)] = true;
    EXPECT_NE(cost[i][static_cast<size_t>(j)], kForbidden) << "forbidden pair " << i << "," << j;
    ++score.pairs;
    score.cost += cost[i][static_cast<size_t>(j)];
  }
  return score;
}

// Every partial assignment: each row takes a free, allowed column or none.
inline void BruteForce(const Matrix& cost, size_t row, std::vector<bool>& used, Score current,
                Score& best) {
  if (row == cost.size()) {
    if (current.BetterThan(best)) best = current;
    return;
  }
  BruteForce(cost, row + 1, used, current, best);
  for (size_t j = 0; j < cost[row].size(); ++j) {
    if (used[j] || cost[row][j] == kForbidden) continue;
    used[j] = true;
    BruteForce(cost, row + 1, used, {current.pairs + 1, current.cost + cost[row][j]}, best);
    used[j] = false;
  }
}

// The best score over every partial assignment of `cost`.
inline Score BestScore(const Matrix& cost) {
  std::vector<bool> used(cost.empty() ? 0 : cost[0].size(), false);
  Score best{-1, 0.0};
  BruteForce(cost, 0, used, {}, best);
  return best;
}

}  // namespace forklane::allocation::testing

#endif  // FORKLANE_TESTS_CORE_ALLOCATION_ASSIGNMENT_BRUTE_FORCE_H_
