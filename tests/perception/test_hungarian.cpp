#include <gtest/gtest.h>

#include <random>
#include <stdexcept>

#include "vipsodom/perception/hungarian.h"

namespace vipsodom::perception {
namespace {

struct Best {
  int count = 0;
  double cost = 0.0;
};

// Exhaustive search over all partial matchings that use finite entries only; ranks by
// (more pairs, then lower cost), the documented semantics of solveAssignment.
void bruteForce(const Eigen::MatrixXd& c, int row, std::vector<char>& col_used, int count,
                double cost, Best& best) {
  if (row == c.rows()) {
    if (count > best.count || (count == best.count && cost < best.cost)) best = {count, cost};
    return;
  }
  bruteForce(c, row + 1, col_used, count, cost, best);  // row left unassigned
  for (int j = 0; j < c.cols(); ++j) {
    if (col_used[j] || !std::isfinite(c(row, j))) continue;
    col_used[j] = 1;
    bruteForce(c, row + 1, col_used, count + 1, cost + c(row, j), best);
    col_used[j] = 0;
  }
}

Best bruteForce(const Eigen::MatrixXd& c) {
  Best best;
  best.cost = std::numeric_limits<double>::infinity();
  std::vector<char> used(c.cols(), 0);
  bruteForce(c, 0, used, 0, 0.0, best);
  if (best.count == 0) best.cost = 0.0;
  return best;
}

void expectConsistent(const Eigen::MatrixXd& c, const AssignmentResult& r) {
  ASSERT_EQ(r.row_to_col.size(), static_cast<size_t>(c.rows()));
  ASSERT_EQ(r.col_to_row.size(), static_cast<size_t>(c.cols()));
  double cost = 0.0;
  int count = 0;
  for (int i = 0; i < c.rows(); ++i) {
    const int j = r.row_to_col[i];
    if (j < 0) continue;
    ASSERT_LT(j, c.cols());
    EXPECT_EQ(r.col_to_row[j], i);
    EXPECT_TRUE(std::isfinite(c(i, j))) << "forbidden pair assigned";
    cost += c(i, j);
    ++count;
  }
  for (int j = 0; j < c.cols(); ++j) {
    if (r.col_to_row[j] >= 0) {
      EXPECT_EQ(r.row_to_col[r.col_to_row[j]], j);
    }
  }
  EXPECT_EQ(count, r.num_assigned);
  EXPECT_NEAR(cost, r.total_cost, 1e-9);
}

Eigen::MatrixXd randomMatrix(int rows, int cols, double forbidden_fraction, std::mt19937& rng) {
  std::uniform_real_distribution<double> value(-5.0, 20.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_int_distribution<int> small_int(0, 3);
  Eigen::MatrixXd c(rows, cols);
  const bool integer_costs = unit(rng) < 0.3;  // many ties exercise degenerate pivots
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      c(i, j) = unit(rng) < forbidden_fraction ? kForbiddenCost
                : integer_costs                ? small_int(rng)
                                               : value(rng);
    }
  }
  return c;
}

TEST(Hungarian, MatchesBruteForceOnRandomSquareAndRectangular) {
  std::mt19937 rng(12345);
  int cases = 0;
  for (int rows = 0; rows <= 7; ++rows) {
    for (int cols = 0; cols <= 7; ++cols) {
      for (int trial = 0; trial < 12; ++trial, ++cases) {
        const Eigen::MatrixXd c = randomMatrix(rows, cols, 0.0, rng);
        const AssignmentResult r = solveAssignment(c);
        expectConsistent(c, r);
        const Best best = bruteForce(c);
        EXPECT_EQ(r.num_assigned, std::min(rows, cols));
        EXPECT_NEAR(r.total_cost, best.cost, 1e-9) << rows << "x" << cols << "\n" << c;
      }
    }
  }
  EXPECT_EQ(cases, 8 * 8 * 12);
}

TEST(Hungarian, MatchesBruteForceWithForbiddenEntries) {
  std::mt19937 rng(777);
  for (double fraction : {0.2, 0.5, 0.8}) {
    for (int rows = 1; rows <= 7; ++rows) {
      for (int cols = 1; cols <= 7; ++cols) {
        for (int trial = 0; trial < 8; ++trial) {
          const Eigen::MatrixXd c = randomMatrix(rows, cols, fraction, rng);
          const AssignmentResult r = solveAssignment(c);
          expectConsistent(c, r);
          const Best best = bruteForce(c);
          EXPECT_EQ(r.num_assigned, best.count) << c;
          EXPECT_NEAR(r.total_cost, best.cost, 1e-9) << c;
        }
      }
    }
  }
}

TEST(Hungarian, PrefersMorePairsOverCheaperFewerPairs) {
  // Diagonal costs 100 + 100 (two pairs) beat the single cheap pair (0, 1) = 0, whose
  // choice would leave row 1 without an allowed column.
  Eigen::MatrixXd c(2, 2);
  c << 100.0, 0.0, kForbiddenCost, 100.0;
  const AssignmentResult r = solveAssignment(c);
  EXPECT_EQ(r.num_assigned, 2);
  EXPECT_EQ(r.row_to_col[0], 0);
  EXPECT_EQ(r.row_to_col[1], 1);
  EXPECT_DOUBLE_EQ(r.total_cost, 200.0);
}

TEST(Hungarian, KnownThreeByThree) {
  Eigen::MatrixXd c(3, 3);
  c << 4, 1, 3,  //
      2, 0, 5,   //
      3, 2, 2;
  const AssignmentResult r = solveAssignment(c);
  // By hand, the six permutations cost (0,1,2) 6, (0,2,1) 11, (1,0,2) 5, (1,2,0) 9,
  // (2,0,1) 7, (2,1,0) 6: the unique optimum is rows→cols (1, 0, 2).
  EXPECT_EQ(r.row_to_col, (std::vector<int>{1, 0, 2}));
  EXPECT_DOUBLE_EQ(r.total_cost, 5.0);
}

TEST(Hungarian, AllForbiddenAndEmpty) {
  Eigen::MatrixXd c = Eigen::MatrixXd::Constant(3, 2, kForbiddenCost);
  AssignmentResult r = solveAssignment(c);
  EXPECT_EQ(r.num_assigned, 0);
  EXPECT_EQ(r.row_to_col, (std::vector<int>{-1, -1, -1}));
  r = solveAssignment(Eigen::MatrixXd(0, 4));
  EXPECT_EQ(r.col_to_row, (std::vector<int>{-1, -1, -1, -1}));
}

TEST(Hungarian, RejectsNaNAndMinusInfinity) {
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(2, 2);
  c(1, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(solveAssignment(c), std::invalid_argument);
  c(1, 0) = -std::numeric_limits<double>::infinity();
  EXPECT_THROW(solveAssignment(c), std::invalid_argument);
}

}  // namespace
}  // namespace vipsodom::perception
