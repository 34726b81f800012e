// -----------------------------------------------------------------------------
// File: sparse_assignment.h
// -----------------------------------------------------------------------------
//
// Minimum-cost assignment on a sparse bipartite graph: rows (orders) with a
// short list of candidate columns (forklifts) each. It is the scalable half of
// the assignment round (allocator.h, docs/allocation.md): the round prunes the
// order x forklift pairs to a few candidates by cost, and this solver finds
// the exact optimum over the candidates.
//
// Method: successive shortest augmenting paths with row and column potentials
// (the Hungarian method in the sparse form of Jonker and Volgenant, "A
// shortest augmenting path algorithm for dense and sparse linear assignment
// problems", Computing 38, 1987), i.e. min-cost flow by successive shortest
// paths on the bipartite graph. Each row gets a private "unassigned" column of
// cost `big` (more than the sum of all candidate costs), so that every row can
// always be covered and the row-by-row augmentation is exact: the result first
// maximizes the number of real pairs and then minimizes their total cost, over
// the candidate pairs given. One augmentation is one Dijkstra search over
// reduced costs, stopped at the first free column: O(E log V) at worst,
// E = the number of candidates, and in practice a few dozen steps.
//
// Deterministic: the same input gives the same output (ties go to the lower
// column index in the search).
#ifndef FORKLANE_CORE_ALLOCATION_SPARSE_ASSIGNMENT_H_
#define FORKLANE_CORE_ALLOCATION_SPARSE_ASSIGNMENT_H_

#include <vector>

namespace forklane::allocation {

// One allowed pair of a row: its column and its cost (finite, >= 0).
struct Candidate {
  int column = 0;
  double cost = 0.0;
};

// The assignment of rows to columns over `candidates` (one list per row) and
// `num_columns` columns: for each row its column, or -1. Among all
// assignments that use only candidate pairs, each row at most once and each
// column at most once, it has the most pairs and, among those, the least
// total cost. Candidates with a column outside [0, num_columns), a cost that
// is not finite or < 0, or a column listed twice for one row (after the
// first) are ignored.
std::vector<int> SolveSparseAssignment(const std::vector<std::vector<Candidate>>& candidates,
                                       int num_columns);

}  // namespace forklane::allocation

#endif  // FORKLANE_CORE_ALLOCATION_SPARSE_ASSIGNMENT_H_
