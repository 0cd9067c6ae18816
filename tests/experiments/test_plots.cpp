// gnuplot script emitters: the scripts and data files must say what the figures show; if
// gnuplot is installed, one test renders PNGs.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "test_table_fixture.h"
#include "vipsodom/experiments/plots.h"

namespace {

namespace fs = std::filesystem;
using namespace vipsodom::experiments;
using vipsodom::datasets::StampedPose;
using vipsodom::datasets::Trajectory;
using vipsodom::testing::addRun;
using vipsodom::testing::kFail;
using vipsodom::testing::TemporaryDirectory;

Trajectory line(double offset_y, int n = 5) {
  Trajectory poses;
  for (int i = 0; i < n; ++i) {
    StampedPose pose;
    pose.t = 10.0 + 0.5 * i;
    pose.p = {1.0 * i, offset_y, 0.0};
    poses.push_back(pose);
  }
  return poses;
}

const std::string& dataOf(const GnuplotPlot& plot, const std::string& file) {
  for (const auto& [name, content] : plot.data_files) {
    if (name == file) return content;
  }
  ADD_FAILURE() << "no data file " << file;
  static const std::string empty;
  return empty;
}

TEST(Plots, TopViewHasGroundTruthAndOneCurvePerMethod) {
  const GnuplotPlot plot = topViewPlot("top_lot1_round", "round (#1): it's a top view", line(0.0),
                                       {{"vins", line(0.5)}, {"vips", line(0.25)}});
  EXPECT_EQ(plot.pngName(), "top_lot1_round.png");
  ASSERT_EQ(plot.data_files.size(), 3u);
  EXPECT_EQ(plot.data_files[0].first, "top_lot1_round_0.dat");
  EXPECT_EQ(dataOf(plot, "top_lot1_round_0.dat"),
            "# t x y z\n10 0 0 0\n10.5 1 0 0\n11 2 0 0\n11.5 3 0 0\n12 4 0 0\n");
  EXPECT_NE(dataOf(plot, "top_lot1_round_2.dat").find("\n10.5 1 0.25 0\n"), std::string::npos);
  const std::string& s = plot.script;
  EXPECT_NE(s.find("set terminal pngcairo noenhanced"), std::string::npos);
  EXPECT_NE(s.find("set output 'top_lot1_round.png'"), std::string::npos);
  EXPECT_NE(s.find("set title 'round (#1): it''s a top view'"), std::string::npos) << s;
  EXPECT_NE(s.find("set size ratio -1"), std::string::npos);  // metres equal in x and y
  EXPECT_NE(s.find("'top_lot1_round_0.dat' using 2:3 with lines lw 3 lc rgb '#999999' title "
                   "'ground truth'"),
            std::string::npos)
      << s;
  EXPECT_NE(s.find("'top_lot1_round_1.dat' using 2:3 with lines"), std::string::npos);
  EXPECT_NE(s.find("title 'vips'"), std::string::npos);
  EXPECT_THROW(topViewPlot("x", "t", {}, {}), std::invalid_argument);
  EXPECT_THROW(topViewPlot("a/b", "t", line(0.0), {}), std::invalid_argument);
}

TEST(Plots, RmseVsParameterWritesMeanAndMinMaxBandSortedByValue) {
  ParameterSeries vins{"vins", {{200, {2.4, 2.6}}, {50, {2.0, 2.2, 1.8}}, {110, {}}}};
  const GnuplotPlot plot =
      rmseVsParameterPlot("sens_N", "N", "frontend.max_features", {vins, {"vips", {{50, {1.0}}}}});
  ASSERT_EQ(plot.data_files.size(), 2u);
  // 110 had no successful seed: left out, not plotted as 0.
  EXPECT_EQ(dataOf(plot, "sens_N_0.dat"),
            "# parameter mean min max seeds\n50 2 1.8 2.2 3\n200 2.5 2.4 2.6 2\n");
  EXPECT_NE(plot.script.find("'sens_N_0.dat' using 1:3:4 with filledcurves"), std::string::npos);
  EXPECT_NE(plot.script.find("'sens_N_0.dat' using 1:2 with linespoints"), std::string::npos);
  EXPECT_NE(plot.script.find("set xlabel 'frontend.max_features'"), std::string::npos);
  EXPECT_NE(plot.script.find("title 'vips (mean, min-max over seeds)'"), std::string::npos);
}

TEST(Plots, BoxPlotHasOneBoxPerMethodAndItsSeeds) {
  const GnuplotPlot plot =
      seedBoxPlot("box_round", "seeds", {{"vins", {2.0, 2.2, 1.9}}, {"vips", {1.0, 1.1}}});
  ASSERT_EQ(plot.data_files.size(), 4u);
  EXPECT_EQ(dataOf(plot, "box_round_0.dat"), "# rmse (one line per seed)\n2\n2.2\n1.9\n");
  std::istringstream stats(dataOf(plot, "box_round_1_stats.dat"));
  std::string header;
  std::getline(stats, header);
  double x, min, q1, median, q3, max;
  ASSERT_TRUE(stats >> x >> min >> q1 >> median >> q3 >> max);
  EXPECT_EQ(x, 2.0);
  EXPECT_NEAR(min, 1.0, 1e-12);
  EXPECT_NEAR(q1, 1.025, 1e-12);
  EXPECT_NEAR(median, 1.05, 1e-12);
  EXPECT_NEAR(q3, 1.075, 1e-12);
  EXPECT_NEAR(max, 1.1, 1e-12);
  EXPECT_NE(plot.script.find("set xtics ('vins' 1, 'vips' 2)"), std::string::npos) << plot.script;
  EXPECT_NE(plot.script.find("'box_round_0_stats.dat' using 1:3:2:6:5 with candlesticks"),
            std::string::npos);
  EXPECT_NE(plot.script.find("'box_round_1.dat' using (2):1 with points"), std::string::npos);
  EXPECT_NE(plot.script.find("set xrange [0.5:2.5]"), std::string::npos);
  // numpy.percentile(.., [25, 50, 75]) of {1.9, 2.0, 2.2, 3.0}: 1.975, 2.1, 2.4.
  const BoxStatistics box = boxStatistics({3.0, 2.2, 1.9, 2.0});
  EXPECT_NEAR(box.q1, 1.975, 1e-12);
  EXPECT_NEAR(box.median, 2.1, 1e-12);
  EXPECT_NEAR(box.q3, 2.4, 1e-12);
  EXPECT_NEAR(boxStatistics({4.0}).q3, 4.0, 0.0);
  EXPECT_THROW(boxStatistics({}), std::invalid_argument);
}

TEST(Plots, AteOverTimeRejectsMismatchedSeries) {
  const GnuplotPlot plot = ateOverTimePlot("ate", "t", {{"vins", {0.0, 0.5}, {0.1, 0.2}}});
  EXPECT_EQ(dataOf(plot, "ate_0.dat"), "# t error\n0 0.1\n0.5 0.2\n");
  EXPECT_NE(plot.script.find("set xlabel 'time [s]'"), std::string::npos);
  EXPECT_THROW(ateOverTimePlot("ate", "t", {{"vins", {0.0}, {0.1, 0.2}}}), std::invalid_argument);
}

TEST(Plots, DataFromAResultsTree) {
  TemporaryDirectory dir("plots_tree");
  const fs::path root = dir.path();
  for (int seed = 1; seed <= 3; ++seed) {
    addRun(root, "sensitivity", "vins@frontend.max_features=50", "lot1", "round", seed,
           2.0 + 0.1 * seed);
    addRun(root, "sensitivity", "vins", "lot1", "round", seed, seed == 3 ? kFail : 1.5);
  }
  addRun(root, "sensitivity", "vins@frontend.max_features=200", "lot1", "round", 1, 3.0);
  addRun(root, "sensitivity", "vins@backend.window_size=7", "lot1", "round", 1, 9.0);  // other key
  addRun(root, "sensitivity", "vins@frontend.max_features=50", "lot2", "round", 1, 9.0);
  const ResultsScan scan = scanResults(root);
  const auto series = parameterSeriesFromResults(scan, "sensitivity", "frontend.max_features",
                                                 "lot1", "round", "110");
  ASSERT_EQ(series.size(), 1u);
  EXPECT_EQ(series[0].label, "vins");
  ASSERT_EQ(series[0].points.size(), 3u);
  EXPECT_EQ(series[0].points[0].parameter, 50);
  EXPECT_EQ(series[0].points[0].rmse_over_seeds.size(), 3u);
  EXPECT_EQ(series[0].points[1].parameter, 110);
  EXPECT_EQ(series[0].points[1].rmse_over_seeds, (std::vector<double>{1.5, 1.5}));
  EXPECT_EQ(series[0].points[2].rmse_over_seeds, (std::vector<double>{3.0}));

  const auto samples = seedSamplesFromResults(scan, "sensitivity", "lot1", "round");
  ASSERT_EQ(samples.size(), 4u);  // one per method folder
  EXPECT_EQ(samples[0].label, "vins");
  EXPECT_EQ(samples[0].rmse.size(), 2u);  // the failed seed is not a sample
}

TEST(Plots, RunErrorsFollowTheStoredAlignment) {
  TemporaryDirectory dir("plots_run");
  const Trajectory gt = line(0.0, 10);
  RunMetrics metrics;
  metrics.ate_rmse = 0.3;
  metrics.alignment = "none";
  const RunId id{"main", "vins", "lot1", "round", 1};
  writeRunResults(dir.path(), id, line(0.3, 10), "", metrics);
  const ResultsScan scan = scanResults(dir.path());
  ASSERT_EQ(scan.runs.size(), 1u);
  const RunPlotData data = evaluateRunForPlots(scan.runs[0], gt, "VINS");
  ASSERT_EQ(data.error.error.size(), 10u);
  for (const double e : data.error.error) EXPECT_NEAR(e, 0.3, 1e-12);
  EXPECT_NEAR(data.error.t.back(), 4.5, 1e-12);
  EXPECT_NEAR(data.aligned.poses[2].p.y(), 0.3, 1e-12);  // alignment none: unchanged
}

TEST(Plots, GnuplotRendersNonEmptyPngs) {
  if (!gnuplotAvailable()) GTEST_SKIP() << "gnuplot not installed";
  TemporaryDirectory dir("plots_png");
  const fs::path out = dir.path() / "figures";
  for (const GnuplotPlot& plot :
       {topViewPlot("top", "top view", line(0.0), {{"vins", line(0.2)}}),
        seedBoxPlot("box", "seeds", {{"vins", {2.0, 2.2, 1.9}}, {"vips", {1.0, 1.1, 1.3}}}),
        rmseVsParameterPlot("sens", "N", "N", {{"vins", {{50, {1, 2}}, {110, {2, 3}}}}})}) {
    const fs::path png = renderPlot(plot, out);
    ASSERT_TRUE(fs::exists(png)) << png;
    EXPECT_GT(fs::file_size(png), 1000u);
    std::ifstream in(png, std::ios::binary);
    char magic[8] = {};
    in.read(magic, 8);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  }
}

}  // namespace
