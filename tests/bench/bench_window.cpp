// The per-frame budget rows of issue 17 on real runs of the shipped `vips` method: the whole
// pipeline over a simulated drive, with the window solve ("optimization" stage: Ceres solve +
// the modules' afterSolve) as mean / p95 / max per frame, and the pipeline's real-time factor.
// Args: 0 = lot1/straight_0deg (24 s of data, quick), 1 = lot1/round (92 s, the row).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <map>
#include <numeric>

#include "vipsodom/experiments/method_config.h"
#include "vipsodom/experiments/run.h"

namespace {

namespace ex = vipsodom::experiments;

const vipsodom::datasets::Dataset& drive(int which) {
  static std::map<int, vipsodom::datasets::Dataset> cache;
  auto it = cache.find(which);
  if (it == cache.end()) {
    const char* name = which == 0 ? "lot1/straight_0deg" : "lot1/round";
    it = cache.emplace(which, ex::loadDataSource(ex::simulationSource(name, 1))).first;
  }
  return it->second;
}

void BM_VipsPipeline(benchmark::State& state) {
  const vipsodom::datasets::Dataset& dataset = drive(static_cast<int>(state.range(0)));
  const ex::MethodConfig method = ex::loadMethodConfig("vips");
  std::vector<double> solve_ms;
  double data_s = 0.0, wall_s = 0.0;
  for (auto _ : state) {
    ex::RunRequest request;
    request.method = method;
    const ex::RunResult result = ex::executeRun(request, dataset);
    const auto& names = result.output.stage_names;
    const auto stage = std::find(names.begin(), names.end(), "optimization") - names.begin();
    for (const auto& frame : result.output.frame_timings) {
      if (static_cast<std::size_t>(stage) < frame.stage_s.size())
        solve_ms.push_back(1e3 * frame.stage_s[stage]);
    }
    const auto& trajectory = result.output.trajectory;
    data_s += trajectory.empty() ? 0.0 : trajectory.back().t - trajectory.front().t;
    wall_s += result.estimator_seconds;
  }
  std::sort(solve_ms.begin(), solve_ms.end());
  const double n = static_cast<double>(solve_ms.size());
  state.counters["solve_mean_ms"] =
      n > 0 ? std::accumulate(solve_ms.begin(), solve_ms.end(), 0.0) / n : 0.0;
  state.counters["solve_p95_ms"] = n > 0 ? solve_ms[static_cast<std::size_t>(0.95 * (n - 1))] : 0.0;
  state.counters["solve_max_ms"] = n > 0 ? solve_ms.back() : 0.0;
  state.counters["x_real_time"] = wall_s > 0 ? data_s / wall_s : 0.0;
}
BENCHMARK(BM_VipsPipeline)->Arg(0)->Arg(1)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace
