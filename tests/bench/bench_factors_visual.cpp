// Visual-factor benchmarks: one reprojection evaluation (residual only, residual + analytic
// Jacobians, and through the whitening Ceres cost function), one PS registration evaluation,
// and the synthetic bundle adjustment of the factor tests (12 poses, 250 points, Cauchy).
#include <benchmark/benchmark.h>

#include <array>

#include "factors/test_reprojection_scene.h"
#include "vipsodom/factors/ps_registration_factor.h"
#include "vipsodom/graph/ceres_backend.h"

namespace {

using vipsodom::Key;
using vipsodom::Pose3;

struct ReprojectionFixture {
  std::shared_ptr<const vipsodom::Factor> factor;
  vipsodom::Values values;
  std::vector<const double*> blocks;
};

ReprojectionFixture makeReprojectionFixture(bool estimate_extrinsic) {
  vipsodom::testing::BundleAdjustmentSpec spec;
  spec.num_points = 20;
  auto problem = vipsodom::testing::makeBundleAdjustmentProblem(spec);
  ReprojectionFixture fixture;
  const auto& first = static_cast<const vipsodom::factors::ReprojectionFactor&>(
      *problem.graph.factors().begin()->second);
  const Key extrinsic = vipsodom::X(1000);
  if (estimate_extrinsic) {
    fixture.factor = std::make_shared<vipsodom::factors::ReprojectionFactor>(
        first.keys()[0], first.keys()[1], first.keys()[2], extrinsic, first.anchorBearing(),
        first.observedBearing(), first.noiseModel(), first.robustLoss());
    problem.initial.insert(extrinsic, problem.T_b_c);
  } else {
    fixture.factor = problem.graph.factors().begin()->second;
  }
  fixture.values = problem.initial;
  const auto types = fixture.factor->variableTypes();
  for (std::size_t i = 0; i < types.size(); ++i) {
    fixture.blocks.push_back(fixture.values.data(fixture.factor->keys()[i], types[i]));
  }
  return fixture;
}

void BM_ReprojectionResidual(benchmark::State& state) {
  const auto fixture = makeReprojectionFixture(false);
  double residual[2];
  for (auto _ : state) {
    fixture.factor->evaluateUnwhitened(fixture.blocks.data(), residual, nullptr);
    benchmark::DoNotOptimize(residual);
  }
}
BENCHMARK(BM_ReprojectionResidual);

void BM_ReprojectionResidualAndJacobians(benchmark::State& state) {
  const bool extrinsic = state.range(0) != 0;
  const auto fixture = makeReprojectionFixture(extrinsic);
  double residual[2];
  std::array<std::array<double, 14>, 4> storage{};
  std::array<double*, 4> jacobians = {storage[0].data(), storage[1].data(), storage[2].data(),
                                      storage[3].data()};
  for (auto _ : state) {
    fixture.factor->evaluateUnwhitened(fixture.blocks.data(), residual, jacobians.data());
    benchmark::DoNotOptimize(residual);
    benchmark::DoNotOptimize(storage);
  }
  state.SetLabel(extrinsic ? "estimated T_b_c (4 blocks)" : "fixed T_b_c (3 blocks)");
}
BENCHMARK(BM_ReprojectionResidualAndJacobians)->Arg(0)->Arg(1);

// What Ceres calls per residual block per iteration: factor + whitening wrapper.
void BM_ReprojectionCostFunction(benchmark::State& state) {
  const auto fixture = makeReprojectionFixture(false);
  std::unique_ptr<ceres::CostFunction> cost(vipsodom::Factor::makeCostFunction(fixture.factor));
  double residual[2];
  std::array<std::array<double, 14>, 3> storage{};
  std::array<double*, 3> jacobians = {storage[0].data(), storage[1].data(), storage[2].data()};
  for (auto _ : state) {
    cost->Evaluate(fixture.blocks.data(), residual, jacobians.data());
    benchmark::DoNotOptimize(residual);
    benchmark::DoNotOptimize(storage);
  }
}
BENCHMARK(BM_ReprojectionCostFunction);

void BM_PsRegistrationResidualAndJacobians(benchmark::State& state) {
  const bool corners = state.range(0) != 0;
  vipsodom::factors::PsRegistrationConfig config;
  const Pose3 T_w_b = Pose3::fromYaw(0.3, Eigen::Vector3d(1.0, 2.0, 0.0));
  std::shared_ptr<vipsodom::Factor> factor;
  const std::array<Eigen::Vector3d, 4> corners_b = {
      Eigen::Vector3d(1, 3, -0.4), Eigen::Vector3d(3.5, 3, -0.4), Eigen::Vector3d(3.5, 8.3, -0.4),
      Eigen::Vector3d(1, 8.3, -0.4)};
  const std::array<Eigen::Vector2d, 4> shape = {
      Eigen::Vector2d(-1.25, -2.65), Eigen::Vector2d(1.25, -2.65), Eigen::Vector2d(1.25, 2.65),
      Eigen::Vector2d(-1.25, 2.65)};
  if (corners) {
    factor = std::make_shared<vipsodom::factors::PsCornerRegistrationFactor>(
        vipsodom::X(0), vipsodom::S(0), corners_b, shape, config.cornerNoise(1.2), config.loss);
  } else {
    factor = std::make_shared<vipsodom::factors::PsRegistrationFactor>(
        vipsodom::X(0), vipsodom::S(0), Eigen::Vector3d(2.2, 5.6, -0.4), config.centreNoise(1.2),
        config.loss);
  }
  double pose[7], slot[3] = {3.0, 7.0, 0.3};
  vipsodom::VariableTraits<Pose3>::toBlock(T_w_b, pose);
  const double* blocks[2] = {pose, slot};
  double residual[8];
  double j_pose[8 * 7], j_slot[8 * 3];
  double* jacobians[2] = {j_pose, j_slot};
  for (auto _ : state) {
    factor->evaluateUnwhitened(blocks, residual, jacobians);
    benchmark::DoNotOptimize(residual);
    benchmark::DoNotOptimize(j_pose);
  }
  state.SetLabel(corners ? "corners (8-D)" : "centre (3-D)");
}
BENCHMARK(BM_PsRegistrationResidualAndJacobians)->Arg(0)->Arg(1);

void BM_ReprojectionBundleAdjustment(benchmark::State& state) {
  vipsodom::testing::BundleAdjustmentSpec spec;
  spec.num_points = static_cast<int>(state.range(0));
  const auto problem = vipsodom::testing::makeBundleAdjustmentProblem(spec);
  vipsodom::SolverOptions options;
  options.linear_solver = "SPARSE_SCHUR";
  options.max_iterations = 100;
  options.function_tolerance = 1e-10;
  int iterations = 0;
  for (auto _ : state) {
    vipsodom::Values values = problem.initial;
    vipsodom::CeresBackend backend(options);
    const auto summary =
        backend.solve(problem.graph, values, {vipsodom::X(0), vipsodom::X(spec.num_poses - 1)});
    iterations = summary.iterations;
    benchmark::DoNotOptimize(summary.final_cost);
  }
  state.SetLabel(std::to_string(problem.num_observations) + " observations, " +
                 std::to_string(iterations) + " iterations");
}
BENCHMARK(BM_ReprojectionBundleAdjustment)->Arg(400)->Arg(1000)->Unit(benchmark::kMillisecond);

}  // namespace
