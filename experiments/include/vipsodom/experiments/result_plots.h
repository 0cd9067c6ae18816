// All figures of a results tree (`vipsodom plot RESULTS --out DIR`), per sweep and trajectory:
//   OUT/<sweep>/<lot>_<trajectory>_top.png       top view: ground truth + every method (seed =
//                                                the lowest seed with runs), aligned as the run
//                                                was evaluated
//   OUT/<sweep>/<lot>_<trajectory>_ate.png       translation error over time, same runs
//   OUT/<sweep>/<lot>_<trajectory>_seeds.png     box plot of the RMSE over seeds per method
//                                                (only when some method has >= 2 seeds)
//   OUT/<sweep>/<lot>_<trajectory>_<key>.png     RMSE against a swept parameter, mean over seeds
//                                                with a min–max band (method folders
//                                                <method>@<key>=<number>; the plain method
//                                                folder counts with its config.yaml value)
// The ground truth comes from the run's data source (metrics.json "data_source"): simulated
// again (deterministic) or read from the dataset directory, once per source.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "vipsodom/experiments/plots.h"
#include "vipsodom/experiments/results_tree.h"

namespace vipsodom::experiments {

struct ResultPlotsOptions {
  std::string sweep;   // empty: every sweep of the tree
  bool render = true;  // run gnuplot (when available); false: scripts and data only
  // Ground truth of a data source text; default: simulate / read (loadDataSource).
  std::function<datasets::Trajectory(const std::string& data_source)> ground_truth;
};

struct ResultPlotsReport {
  std::vector<std::filesystem::path> scripts;  // every .gp written
  std::vector<std::filesystem::path> images;   // every PNG rendered
  std::vector<std::string> notes;              // skipped plots and why
};

ResultPlotsReport plotResults(const ResultsScan& scan, const std::filesystem::path& out,
                              const ResultPlotsOptions& options = {});

}  // namespace vipsodom::experiments
