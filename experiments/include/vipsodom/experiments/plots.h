// Figures as gnuplot scripts (PNG via the pngcairo terminal): this code only writes text —
// a script and the data files it reads — so nothing here needs gnuplot to build or test;
// renderPlot() runs gnuplot when it is installed.
//
//   topViewPlot          x–y top view of the ground truth and each method (aligned estimates)
//   ateOverTimePlot      translation error over time per method
//   rmseVsParameterPlot  RMSE against a swept parameter: mean over seeds with a min–max band
//   seedBoxPlot          box plot of the RMSE over seeds, one box per method
//
// The *FromResults helpers gather the data of the last three from a results tree; the top
// view and error curves need ground truth: evaluateRunForPlots() reads a run's trajectory.tum
// and aligns it as its metrics.json says.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "vipsodom/datasets/trajectory_io.h"
#include "vipsodom/experiments/results_tree.h"

namespace vipsodom::experiments {

// A gnuplot script plus its data files, all placed in one directory: <name>.gp draws
// <name>.png from <name>_<k>.dat.
struct GnuplotPlot {
  std::string name;
  std::string script;
  std::vector<std::pair<std::string, std::string>> data_files;  // file name, content
  std::string pngName() const { return name + ".png"; }
  std::string scriptName() const { return name + ".gp"; }
};

struct TrajectorySeries {
  std::string label;
  datasets::Trajectory poses;
};
// Throws std::invalid_argument if the ground truth is empty.
GnuplotPlot topViewPlot(const std::string& name, const std::string& title,
                        const datasets::Trajectory& ground_truth,
                        const std::vector<TrajectorySeries>& estimates);

struct ErrorSeries {
  std::string label;
  std::vector<double> t;      // seconds (from the start of the run)
  std::vector<double> error;  // metres
};
GnuplotPlot ateOverTimePlot(const std::string& name, const std::string& title,
                            const std::vector<ErrorSeries>& series);

struct ParameterPoint {
  double parameter = 0.0;
  std::vector<double> rmse_over_seeds;  // successful seeds only
};
struct ParameterSeries {
  std::string label;
  std::vector<ParameterPoint> points;  // sorted by parameter by the plot
};
GnuplotPlot rmseVsParameterPlot(const std::string& name, const std::string& title,
                                const std::string& parameter_label,
                                const std::vector<ParameterSeries>& series);

struct SeedSamples {
  std::string label;
  std::vector<double> rmse;  // one per successful seed
};
// Box: quartiles by linear interpolation (numpy's default), whiskers at min and max, every
// seed drawn as a point. Data: <name>_<k>.dat (the seeds), <name>_<k>_stats.dat (the box).
GnuplotPlot seedBoxPlot(const std::string& name, const std::string& title,
                        const std::vector<SeedSamples>& samples);

struct BoxStatistics {
  double min, q1, median, q3, max;
};
// Throws std::invalid_argument for no values.
BoxStatistics boxStatistics(std::vector<double> values);

// --- From a results tree --------------------------------------------------------------------

// For each method of `sweep` with folders <method>@<key>=<number> (the key alone swept),
// the RMSE over seeds of (lot, trajectory) at each value. `default_value` (if not empty)
// also counts the plain <method> folder as that value.
std::vector<ParameterSeries> parameterSeriesFromResults(
    const ResultsScan& scan, const std::string& sweep, const std::string& key,
    const std::string& lot, const std::string& trajectory, const std::string& default_value = "");

// The RMSE of every successful seed of (lot, trajectory), per method folder of `sweep`.
std::vector<SeedSamples> seedSamplesFromResults(const ResultsScan& scan, const std::string& sweep,
                                                const std::string& lot,
                                                const std::string& trajectory);

struct RunPlotData {
  TrajectorySeries aligned;  // the estimate aligned to the ground truth
  ErrorSeries error;         // per associated pose, t from the first ground-truth stamp
};
// Reads the run's trajectory.tum and evaluates it against `ground_truth` with the alignment
// stored in its metrics. `label` names the series.
RunPlotData evaluateRunForPlots(const CompletedRun& run, const datasets::Trajectory& ground_truth,
                                const std::string& label);

// --- Output ---------------------------------------------------------------------------------

// Writes the script and data files into `directory` (created if needed), each atomically.
void writePlot(const GnuplotPlot& plot, const std::filesystem::path& directory);
// Writes the plot and runs `gnuplot <name>.gp` in `directory`; returns the PNG path. Throws
// std::runtime_error if gnuplot fails or is not installed.
std::filesystem::path renderPlot(const GnuplotPlot& plot, const std::filesystem::path& directory);
bool gnuplotAvailable();

}  // namespace vipsodom::experiments
