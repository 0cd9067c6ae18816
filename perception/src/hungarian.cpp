#include "vipsodom/perception/hungarian.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace vipsodom::perception {
namespace {

// Square-or-wide problem (n ≤ m) with finite costs: every row gets a distinct column.
// Shortest augmenting paths with dual potentials u (rows) and v (columns); index 0 is a
// virtual column used as the root of each search (1-based arrays keep the loop simple).
std::vector<int> solveWide(const Eigen::MatrixXd& c) {
  const int n = static_cast<int>(c.rows());
  const int m = static_cast<int>(c.cols());
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0.0), v(m + 1, 0.0);
  std::vector<int> row_of_col(m + 1, 0), prev_col(m + 1, 0);
  for (int row = 1; row <= n; ++row) {
    row_of_col[0] = row;
    int col0 = 0;
    std::vector<double> min_slack(m + 1, inf);
    std::vector<char> used(m + 1, 0);
    do {
      used[col0] = 1;
      const int i0 = row_of_col[col0];
      double delta = inf;
      int col1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double reduced = c(i0 - 1, j - 1) - u[i0] - v[j];
        if (reduced < min_slack[j]) {
          min_slack[j] = reduced;
          prev_col[j] = col0;
        }
        if (min_slack[j] < delta) {
          delta = min_slack[j];
          col1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[row_of_col[j]] += delta;
          v[j] -= delta;
        } else {
          min_slack[j] -= delta;
        }
      }
      col0 = col1;
    } while (row_of_col[col0] != 0);
    // Flip the augmenting path back to the root.
    do {
      const int col1 = prev_col[col0];
      row_of_col[col0] = row_of_col[col1];
      col0 = col1;
    } while (col0 != 0);
  }
  std::vector<int> row_to_col(n, -1);
  for (int j = 1; j <= m; ++j) {
    if (row_of_col[j] != 0) row_to_col[row_of_col[j] - 1] = j - 1;
  }
  return row_to_col;
}

}  // namespace

AssignmentResult solveAssignment(const Eigen::MatrixXd& cost) {
  const int rows = static_cast<int>(cost.rows());
  const int cols = static_cast<int>(cost.cols());
  AssignmentResult result;
  result.row_to_col.assign(rows, -1);
  result.col_to_row.assign(cols, -1);
  if (rows == 0 || cols == 0) return result;

  double lo = std::numeric_limits<double>::infinity();
  double hi = -lo;
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      const double c = cost(i, j);
      if (std::isnan(c) || c == -std::numeric_limits<double>::infinity()) {
        throw std::invalid_argument("solveAssignment: entry (" + std::to_string(i) + ", " +
                                    std::to_string(j) +
                                    ") is NaN or -inf; expected a finite cost or +inf "
                                    "(forbidden)");
      }
      if (std::isfinite(c)) {
        lo = std::min(lo, c);
        hi = std::max(hi, c);
      }
    }
  }
  if (!std::isfinite(lo)) return result;  // everything forbidden

  // Forbidden pairs get a finite penalty large enough that one more finite pair always
  // beats any cost saving: shifted costs lie in [0, range] and at most min(rows, cols)
  // pairs exist, so penalty > min(rows, cols) · range suffices.
  const bool transpose = rows > cols;
  const int n = transpose ? cols : rows;
  const double range = hi - lo;
  const double penalty = (n + 1) * range + 1.0;
  Eigen::MatrixXd shifted(n, transpose ? rows : cols);
  for (int i = 0; i < shifted.rows(); ++i) {
    for (int j = 0; j < shifted.cols(); ++j) {
      const double c = transpose ? cost(j, i) : cost(i, j);
      shifted(i, j) = std::isfinite(c) ? c - lo : penalty;
    }
  }

  const std::vector<int> assigned = solveWide(shifted);
  for (int i = 0; i < n; ++i) {
    const int row = transpose ? assigned[i] : i;
    const int col = transpose ? i : assigned[i];
    if (row < 0 || col < 0 || !std::isfinite(cost(row, col))) continue;
    result.row_to_col[row] = col;
    result.col_to_row[col] = row;
    result.total_cost += cost(row, col);
    ++result.num_assigned;
  }
  return result;
}

}  // namespace vipsodom::perception
