// Backend benchmarks: a full solve of the 120-pose helix pose graph, and one incremental
// re-solve after moving a sliding window (the pattern the odometry uses).
#include <benchmark/benchmark.h>

#include "common/pose_graph_fixtures.h"
#include "vipsodom/graph/ceres_backend.h"

namespace {

void BM_PoseGraphSolve(benchmark::State& state) {
  vipsodom::testing::PoseGraphSpec spec;
  spec.num_poses = static_cast<int>(state.range(0));
  const auto problem = vipsodom::testing::makeHelixPoseGraph(spec);
  vipsodom::SolverOptions options;
  options.linear_solver = "SPARSE_NORMAL_CHOLESKY";
  for (auto _ : state) {
    vipsodom::Values values = problem.initial;
    vipsodom::CeresBackend backend(options);
    const auto summary = backend.solve(problem.graph, values);
    benchmark::DoNotOptimize(summary.final_cost);
  }
  state.SetLabel(std::to_string(problem.graph.size()) + " factors");
}
BENCHMARK(BM_PoseGraphSolve)->Arg(120)->Arg(480)->Unit(benchmark::kMillisecond);

void BM_IncrementalResolve(benchmark::State& state) {
  vipsodom::testing::PoseGraphSpec spec;
  spec.num_poses = 120;
  auto problem = vipsodom::testing::makeHelixPoseGraph(spec);
  vipsodom::Values values = problem.initial;
  vipsodom::CeresBackend backend;
  backend.solve(problem.graph, values);
  auto loops = problem.loop_closures;  // handles change when a factor is re-added
  std::size_t next = 0;
  for (auto _ : state) {
    // Remove and re-add one loop closure, then re-solve the warm problem.
    auto& handle = loops[next++ % loops.size()];
    auto factor = problem.graph.at(handle);
    problem.graph.remove(handle);
    handle = problem.graph.add(factor);
    const auto summary = backend.solve(problem.graph, values);
    benchmark::DoNotOptimize(summary.final_cost);
  }
}
BENCHMARK(BM_IncrementalResolve)->Unit(benchmark::kMillisecond);

}  // namespace
