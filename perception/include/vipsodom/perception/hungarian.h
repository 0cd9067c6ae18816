// Minimum-cost assignment (Hungarian / Kuhn–Munkres, shortest-augmenting-path form of
// Jonker–Volgenant) for rectangular cost matrices with forbidden entries.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <vector>

namespace vipsodom::perception {

// Marks a pair that must never be assigned (e.g. IoU below the gate).
inline constexpr double kForbiddenCost = std::numeric_limits<double>::infinity();

struct AssignmentResult {
  std::vector<int> row_to_col;  // size rows(); -1 = row left unassigned
  std::vector<int> col_to_row;  // size cols(); -1 = column left unassigned
  double total_cost = 0.0;      // sum over assigned pairs
  int num_assigned = 0;
};

// Solves the assignment problem on `cost` (rows × cols, either may be larger or zero).
// Semantics with forbidden (+inf) entries: among all partial matchings that use only
// finite entries, the result first maximizes the number of assigned pairs and then
// minimizes their total cost. Without forbidden entries this is the classical
// rectangular problem: min(rows, cols) pairs of minimum total cost.
// Throws std::invalid_argument on NaN or -inf entries. O(n² m) for n = min, m = max.
AssignmentResult solveAssignment(const Eigen::MatrixXd& cost);

}  // namespace vipsodom::perception
