// Synthetic bundle adjustment with the reprojection factor through CeresBackend: 12 poses,
// 400 points, 1 px noise, 5 % gross outliers (20–80 px). X(0) and X(11) are held constant at
// truth — two poses fix the 7-DoF gauge of monocular BA (pose and scale); taking the first and
// the last uses the longest baseline for the scale.
#include <gtest/gtest.h>

#include <cstdio>

#include "test_reprojection_scene.h"
#include "vipsodom/graph/ceres_backend.h"

namespace vipsodom::factors {
namespace {

SolverOptions bundleAdjustmentSolver() {
  SolverOptions options;
  options.linear_solver = "SPARSE_SCHUR";
  options.max_iterations = 100;
  options.function_tolerance = 1e-10;
  return options;
}

testing::PoseErrors solve(testing::BundleAdjustmentProblem& problem, SolveSummary* summary) {
  CeresBackend backend(bundleAdjustmentSolver());
  const Key last = X(problem.truth.size() - 1);
  *summary = backend.solve(problem.graph, problem.initial, {X(0), last});
  return testing::poseErrors(problem.initial, problem.truth);
}

class ReprojectionBundleAdjustmentSeeds : public ::testing::TestWithParam<unsigned> {};

TEST_P(ReprojectionBundleAdjustmentSeeds, CauchyConvergesToCentimetreWithOutliers) {
  testing::BundleAdjustmentSpec spec;
  spec.seed = GetParam();
  auto problem = testing::makeBundleAdjustmentProblem(spec);
  ASSERT_GE(problem.truth.size(), 10u);
  ASSERT_GE(problem.initial.size() - problem.truth.size(), 200u);  // landmarks
  ASSERT_GT(problem.num_outliers, 0.04 * problem.num_observations);
  const auto before = testing::poseErrors(problem.initial, problem.truth);
  SolveSummary summary;
  const auto after = solve(problem, &summary);
  std::printf(
      "BA (Cauchy 2, seed %u): %d observations, %d outliers; pose error before: max "
      "%.3f m; after: max %.4f m, rms %.4f m, max rotation %.4f deg; %d iterations, "
      "%.3f s\n",
      spec.seed, problem.num_observations, problem.num_outliers, before.max_position_m,
      after.max_position_m, after.rms_position_m, after.max_rotation_rad * 180.0 / M_PI,
      summary.iterations, summary.solve_time_s);
  ASSERT_TRUE(summary.usable) << summary.termination;
  EXPECT_GT(before.max_position_m, 0.1);
  EXPECT_LE(after.max_position_m, 0.01);
  EXPECT_LE(after.max_rotation_rad, 0.15 * M_PI / 180.0);
}

INSTANTIATE_TEST_SUITE_P(ThreeSeeds, ReprojectionBundleAdjustmentSeeds,
                         ::testing::Values(1u, 2u, 3u));

TEST(ReprojectionBundleAdjustment, WithoutRobustLossOutliersCostAccuracy) {
  // Same data without the robust loss: the outliers pull the solution away, which shows that
  // the Cauchy loss (not the data being easy) is what delivers the centimetre result above.
  testing::BundleAdjustmentSpec spec;
  spec.loss = RobustLoss::none();
  auto problem = testing::makeBundleAdjustmentProblem(spec);
  SolveSummary summary;
  const auto plain = solve(problem, &summary);
  spec.loss = testing::BundleAdjustmentSpec().loss;
  auto robust_problem = testing::makeBundleAdjustmentProblem(spec);
  const auto robust = solve(robust_problem, &summary);
  std::printf("BA without loss: max %.4f m, rms %.4f m (Cauchy: rms %.4f m)\n",
              plain.max_position_m, plain.rms_position_m, robust.rms_position_m);
  EXPECT_GT(plain.rms_position_m, 2.0 * robust.rms_position_m);
}

TEST(ReprojectionBundleAdjustment, NoiseFreeDataIsRecoveredExactly) {
  testing::BundleAdjustmentSpec spec;
  spec.pixel_noise_px = 1e-9;  // perturbBearing keeps the model; effectively exact data
  spec.outlier_share = 0.0;
  auto problem = testing::makeBundleAdjustmentProblem(spec);
  SolveSummary summary;
  const auto after = solve(problem, &summary);
  EXPECT_LT(after.max_position_m, 1e-6);
  EXPECT_LT(after.max_rotation_rad, 1e-7);
}

}  // namespace
}  // namespace vipsodom::factors
