// Plot layout (issue 23): the top view of a straight maneuver keeps a readable aspect instead of
// collapsing into a sliver, and long legend labels (method folders with overrides) go below
// the plot instead of squeezing it.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <regex>

#include "test_table_fixture.h"
#include "vipsodom/experiments/plots.h"
#include "vipsodom/experiments/result_plots.h"
#include "vipsodom/experiments/results_tree.h"

namespace {

using namespace vipsodom::experiments;
using vipsodom::datasets::StampedPose;
using vipsodom::datasets::Trajectory;

Trajectory straight(double length, double offset_y) {
  Trajectory poses;
  for (int i = 0; i <= 10; ++i) {
    StampedPose pose;
    pose.t = i;
    pose.p = {length * i / 10.0, offset_y, 0.0};
    poses.push_back(pose);
  }
  return poses;
}

std::pair<double, double> range(const std::string& script, const std::string& axis) {
  std::smatch match;
  const std::regex pattern("set " + axis + "range \\[([-0-9.e]+):([-0-9.e]+)\\]");
  if (!std::regex_search(script, match, pattern)) {
    ADD_FAILURE() << "no " << axis << "range in\n" << script;
    return {0, 0};
  }
  return {std::stod(match[1]), std::stod(match[2])};
}

TEST(PlotLayout, TopViewOfAStraightManeuverDoesNotCollapse) {
  const GnuplotPlot plot =
      topViewPlot("top", "straight", straight(5.0, 0.0), {{"vins", straight(5.0, 0.02)}});
  const auto [x0, x1] = range(plot.script, "x");
  const auto [y0, y1] = range(plot.script, "y");
  EXPECT_LE(x0, 0.0);
  EXPECT_GE(x1, 5.0);
  // The 2 cm wide data get at least 40 % of the 5 m length across, centred on the data.
  EXPECT_GE(y1 - y0, 0.4 * 5.0);
  EXPECT_NEAR(0.5 * (y0 + y1), 0.01, 1e-9);
  EXPECT_NE(plot.script.find("set size ratio -1"), std::string::npos);
  // Fixed tic steps (2 m for a 5.4 m view): a handful of labels that cannot overlap.
  EXPECT_NE(plot.script.find("set xtics 2\n"), std::string::npos) << plot.script;
  EXPECT_NE(plot.script.find("set key outside right top"), std::string::npos);
}

TEST(PlotLayout, LongLegendLabelsGoBelowThePlot) {
  const GnuplotPlot plot = topViewPlot(
      "top", "t", straight(5.0, 0.0),
      {{"vips@frontend.max_features=200", straight(5.0, 0.1)}, {"vins", straight(5.0, 0.2)}});
  EXPECT_NE(plot.script.find("set key outside center bottom vertical maxrows 3"), std::string::npos)
      << plot.script;
  EXPECT_NE(plot.script.find("size 900,748"), std::string::npos) << plot.script;
}

// A sweep with a `set:` keeps plain method folders, so the RMSE-vs-key figure finds both the
// swept folder and the plain one, whose value comes from its resolved config.yaml (the method
// file need not mention the key).
TEST(PlotLayout, SweepWithSetKeepsThePerKeyFigure) {
  vipsodom::testing::TemporaryDirectory dir("plots_set");
  for (int seed = 1; seed <= 2; ++seed) {
    RunMetrics metrics;
    metrics.ate_rmse = metrics.ate_mean = metrics.ate_median = 0.1 * seed;
    metrics.ate_std = metrics.ate_min = metrics.ate_max = 0.1;
    metrics.id = {"s", "alpha@frontend.max_features=50", "lot1", "round", seed};
    writeRunResults(dir.path(), metrics.id, {}, "frontend: {max_features: 50}\n", metrics);
    metrics.id = {"s", "alpha", "lot1", "round", seed};
    writeRunResults(dir.path(), metrics.id, {},
                    "frontend: {max_features: 110}\nrun: {overrides: "
                    "[backend.solver.max_iterations=4]}\n",
                    metrics);
  }
  // The sweep's record, as `vipsodom sweep` writes it: its `set:` must reach every figure's title.
  std::ofstream(dir.path() / "s" / "sweep.yaml") << "set: [backend.solver.max_iterations=4]\n";
  ResultPlotsOptions options;
  options.render = false;
  const ResultPlotsReport report =
      plotResults(scanResults(dir.path()), dir.path() / "plots", options);
  bool per_key = false;
  for (const auto& script : report.scripts) {
    per_key = per_key || script.filename() == "lot1_round_frontend-max_features.gp";
    std::ifstream file(script);
    const std::string text((std::istreambuf_iterator<char>(file)),
                           std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("(backend.solver.max_iterations=4)"), std::string::npos) << script << ":\n"
                                                                                 << text;
  }
  EXPECT_TRUE(per_key);
}

}  // namespace
