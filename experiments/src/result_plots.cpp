#include "vipsodom/experiments/result_plots.h"

#include <algorithm>
#include <map>
#include <set>
#include <stdexcept>
#include <tuple>

#include "vipsodom/experiments/method_config.h"
#include "vipsodom/experiments/run.h"
#include "vipsodom/experiments/sweep.h"

namespace vipsodom::experiments {
namespace fs = std::filesystem;

namespace {

// Folder-safe key text: "frontend.max_features" → "frontend-max_features".
std::string fileKey(std::string key) {
  std::replace(key.begin(), key.end(), '.', '-');
  return key;
}

std::string prettyTrajectory(const std::string& lot, const std::string& trajectory) {
  std::string name = trajectory;
  std::replace(name.begin(), name.end(), '_', ' ');
  return name + " (" + lot + ")";
}

// The value of `key` in the config.yaml of the plain folder `method` runs (first one found).
std::string defaultValueOf(const ResultsScan& scan, const std::string& sweep,
                           const std::string& key) {
  for (const CompletedRun& run : scan.runs) {
    if (run.id.sweep != sweep || run.id.method.find('@') != std::string::npos) continue;
    try {
      const YAML::Node value =
          lookupKey(YAML::LoadFile((run.directory / kConfigFile).string()), key);
      if (value.IsDefined() && value.IsScalar()) return value.Scalar();
    } catch (const std::exception&) {
      continue;  // no or unreadable config.yaml: try the next run
    }
  }
  return "";
}

}  // namespace

ResultPlotsReport plotResults(const ResultsScan& scan, const fs::path& out,
                              const ResultPlotsOptions& options) {
  ResultPlotsReport report;
  const bool render = options.render && gnuplotAvailable();
  if (options.render && !render) report.notes.push_back("gnuplot not found: scripts only, no PNG");
  const auto ground_truth_of =
      options.ground_truth ? options.ground_truth : [](const std::string& source) {
        return loadDataSource(parseDataSource(source)).groundtruth;
      };
  std::map<std::string, datasets::Trajectory> ground_truth_cache;
  const auto emit = [&](const GnuplotPlot& plot, const fs::path& directory) {
    if (render) {
      report.images.push_back(renderPlot(plot, directory));
    } else {
      writePlot(plot, directory);
    }
    report.scripts.push_back(directory / plot.scriptName());
  };

  // (sweep, lot, trajectory) → runs.
  std::map<std::tuple<std::string, std::string, std::string>, std::vector<const CompletedRun*>>
      groups;
  for (const CompletedRun& run : scan.runs) {
    if (!options.sweep.empty() && run.id.sweep != options.sweep) continue;
    groups[{run.id.sweep, run.id.lot, run.id.trajectory}].push_back(&run);
  }
  if (groups.empty()) {
    throw std::runtime_error("plot: no completed runs" + (options.sweep.empty()
                                                              ? std::string()
                                                              : " of sweep " + options.sweep));
  }

  // Swept keys per sweep: keys of folders with exactly one override.
  std::map<std::string, std::set<std::string>> swept_keys;
  for (const auto& [group_key, runs] : groups) {
    for (const CompletedRun* run : runs) {
      try {
        const MethodFolder folder = parseMethodFolderName(run->id.method);
        if (folder.overrides.size() == 1) {
          swept_keys[run->id.sweep].insert(folder.overrides.begin()->first);
        }
      } catch (const std::invalid_argument&) {
      }
    }
  }

  for (const auto& [group_key, runs] : groups) {
    const auto& [sweep, lot, trajectory] = group_key;
    const fs::path directory = out / sweep;
    const std::string base = lot + "_" + trajectory;
    // The sweep's `set:` applies to every run in it, so every figure says so, as table captions do.
    const fs::path sweep_directory =
        runs.front()->directory.parent_path().parent_path().parent_path().parent_path();
    std::string sweep_set;
    for (const std::string& item : readSweepSet(sweep_directory))
      sweep_set += (sweep_set.empty() ? " (" : ", ") + item;
    if (!sweep_set.empty()) sweep_set += ")";
    const std::string title = prettyTrajectory(lot, trajectory) + sweep_set;

    // Top view and error over time: the lowest seed that has runs, every ok method of it.
    int seed = runs.front()->id.seed;
    for (const CompletedRun* run : runs) seed = std::min(seed, run->id.seed);
    std::vector<TrajectorySeries> estimates;
    std::vector<ErrorSeries> errors;
    datasets::Trajectory ground_truth;
    for (const CompletedRun* run : runs) {
      if (run->id.seed != seed || run->metrics.status != RunStatus::kOk ||
          !run->metrics.evaluated) {
        continue;
      }
      if (run->metrics.data_source.empty()) {
        report.notes.push_back(run->directory.string() +
                               ": no data_source in metrics.json, "
                               "no ground truth for the top view");
        continue;
      }
      try {
        auto cached = ground_truth_cache.find(run->metrics.data_source);
        if (cached == ground_truth_cache.end()) {
          cached = ground_truth_cache
                       .emplace(run->metrics.data_source, ground_truth_of(run->metrics.data_source))
                       .first;
        }
        if (cached->second.empty()) continue;
        ground_truth = cached->second;
        const RunPlotData data = evaluateRunForPlots(*run, ground_truth, run->id.method);
        estimates.push_back(data.aligned);
        errors.push_back(data.error);
      } catch (const std::exception& error) {
        report.notes.push_back(run->directory.string() + ": " + error.what());
      }
    }
    const std::string seed_text = "seed " + std::to_string(seed);
    if (!estimates.empty()) {
      emit(topViewPlot(base + "_top", title + ", " + seed_text, ground_truth, estimates),
           directory);
      emit(ateOverTimePlot(base + "_ate", "ATE over time, " + title + ", " + seed_text, errors),
           directory);
    }

    // Seeds per method.
    const std::vector<SeedSamples> samples = seedSamplesFromResults(scan, sweep, lot, trajectory);
    const bool several_seeds = std::any_of(samples.begin(), samples.end(),
                                           [](const SeedSamples& s) { return s.rmse.size() >= 2; });
    if (several_seeds) {
      std::vector<SeedSamples> with_values;
      for (const SeedSamples& s : samples) {
        if (!s.rmse.empty()) with_values.push_back(s);
      }
      emit(seedBoxPlot(base + "_seeds", "RMSE over seeds, " + title, with_values), directory);
    }

    // RMSE against each swept parameter.
    for (const std::string& key : swept_keys[sweep]) {
      const std::vector<ParameterSeries> series = parameterSeriesFromResults(
          scan, sweep, key, lot, trajectory, defaultValueOf(scan, sweep, key));
      const bool enough = std::any_of(series.begin(), series.end(), [](const ParameterSeries& s) {
        return s.points.size() >= 2;
      });
      if (!enough) continue;
      emit(rmseVsParameterPlot(base + "_" + fileKey(key), "RMSE vs " + key + ", " + title, key,
                               series),
           directory);
    }
  }
  return report;
}

}  // namespace vipsodom::experiments
