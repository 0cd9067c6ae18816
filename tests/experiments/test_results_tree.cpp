// The results tree: folder naming, metrics JSON, atomic writes and the completed-run scanner.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "test_table_fixture.h"
#include "vipsodom/experiments/atomic_file.h"
#include "vipsodom/experiments/evaluation.h"
#include "vipsodom/experiments/results_tree.h"

namespace {

namespace fs = std::filesystem;
using namespace vipsodom::experiments;
using vipsodom::testing::TemporaryDirectory;

std::string readAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

std::vector<std::string> entries(const fs::path& directory) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(directory)) {
    names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

template <typename F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const std::exception& error) {
    return error.what();
  }
  return "";
}

TEST(AtomicFile, WritesAndReplacesWithoutLeavingTemporaries) {
  TemporaryDirectory dir("atomic");
  const fs::path file = dir.path() / "metrics.json";
  writeFileAtomically(file, std::string("first"));
  writeFileAtomically(file, [](std::ostream& out) { out << "second " << 2; });
  EXPECT_EQ(readAll(file), "second 2");
  EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"metrics.json"});
}

TEST(AtomicFile, ThrowingProducerLeavesOldContentAndNoPartialFile) {
  TemporaryDirectory dir("atomic_throw");
  const fs::path file = dir.path() / "metrics.json";
  writeFileAtomically(file, std::string("complete old content"));
  EXPECT_THROW(writeFileAtomically(file,
                                   [](std::ostream& out) {
                                     out << "{ \"half\": ";
                                     throw std::runtime_error("solver crashed");
                                   }),
               std::runtime_error);
  EXPECT_EQ(readAll(file), "complete old content");
  EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"metrics.json"});

  // A new file whose producer throws never appears.
  const fs::path fresh = dir.path() / "timings.csv";
  EXPECT_THROW(writeFileAtomically(fresh, [](std::ostream&) { throw std::logic_error("x"); }),
               std::logic_error);
  EXPECT_FALSE(fs::exists(fresh));
}

TEST(AtomicFile, FailedRenameRemovesTheTemporaryAndNamesTheFile) {
  TemporaryDirectory dir("atomic_rename");
  const fs::path blocked = dir.path() / "occupied";
  fs::create_directories(blocked / "child");  // rename(file, non-empty dir) fails
  const std::string message = errorOf([&] { writeFileAtomically(blocked, std::string("x")); });
  EXPECT_NE(message.find(blocked.string()), std::string::npos) << message;
  EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"occupied"});

  const std::string missing =
      errorOf([&] { writeFileAtomically(dir.path() / "no" / "file.txt", std::string("x")); });
  EXPECT_NE(missing.find("does not exist"), std::string::npos) << missing;
  EXPECT_TRUE(isAtomicWriteTemporary(".metrics.json.tmp.123.0"));
  EXPECT_FALSE(isAtomicWriteTemporary("metrics.json"));
}

TEST(ResultsTree, MethodFolderNamesRoundTripInCanonicalOrder) {
  EXPECT_EQ(methodFolderName("vins"), "vins");
  EXPECT_EQ(methodFolderName("vins", {{"frontend.max_features", "50"}}),
            "vins@frontend.max_features=50");
  // std::map sorts the keys: the name does not depend on the order a sweep lists them.
  const std::string both =
      methodFolderName("vips", {{"frontend.max_features", "110"}, {"backend.window_size", "7"}});
  EXPECT_EQ(both, "vips@backend.window_size=7,frontend.max_features=110");
  const MethodFolder parsed = parseMethodFolderName(both);
  EXPECT_EQ(parsed.method, "vips");
  ASSERT_EQ(parsed.overrides.size(), 2u);
  EXPECT_EQ(parsed.overrides.at("backend.window_size"), "7");
  EXPECT_EQ(parseMethodFolderName("vins@ps.sigma=1e-3").overrides.at("ps.sigma"), "1e-3");

  EXPECT_THROW(methodFolderName("vins", {{"frontend.mask", "a/b"}}), std::invalid_argument);
  EXPECT_THROW(methodFolderName("vins", {{"bad key", "1"}}), std::invalid_argument);
  EXPECT_THROW(methodFolderName("", {}), std::invalid_argument);
  // Not canonical (unsorted) or malformed names are rejected with the expected form.
  const std::string unsorted = errorOf(
      [] { parseMethodFolderName("vips@frontend.max_features=110,backend.window_size=7"); });
  EXPECT_NE(unsorted.find("vips@backend.window_size=7,frontend.max_features=110"),
            std::string::npos)
      << unsorted;
  EXPECT_THROW(parseMethodFolderName("vins@frontend.max_features"), std::invalid_argument);
}

TEST(ResultsTree, RunDirectoryLayoutAndSeedFolders) {
  const RunId id{"sensitivity", "vins@backend.window_size=7", "lot2", "left_90deg", 3};
  EXPECT_EQ(runDirectory("/r", id),
            fs::path("/r/sensitivity/vins@backend.window_size=7/lot2/left_90deg/seed3"));
  EXPECT_THROW(runDirectory("/r", {"main", "..", "lot1", "round", 1}), std::invalid_argument);
  EXPECT_THROW(runDirectory("/r", {"main", "vins", "lot1", "a/b", 1}), std::invalid_argument);
  EXPECT_EQ(parseSeedFolder("seed12"), 12);
  EXPECT_EQ(parseSeedFolder("seed0"), 0);
  EXPECT_FALSE(parseSeedFolder("seed"));
  EXPECT_FALSE(parseSeedFolder("seed01"));
  EXPECT_FALSE(parseSeedFolder("seedx"));
  EXPECT_FALSE(parseSeedFolder("run1"));
}

TEST(ResultsTree, MetricsJsonRoundTripsExactly) {
  RunMetrics metrics;
  metrics.id = {"main", "vips", "lot1", "round", 2};
  metrics.alignment = "se3";
  metrics.ate_rmse = 1.0912345678901234;
  metrics.ate_mean = 0.1 + 0.2;  // not exactly 0.3: round trip must keep every bit
  metrics.ate_median = 0.9;
  metrics.ate_std = 0.25;
  metrics.ate_min = 1e-9;
  metrics.ate_max = 3.5;
  metrics.associated_poses = 1840;
  metrics.trajectory_length_m = 121.62;
  metrics.duration_s = 92.0;
  metrics.wall_time_s = 12.5;
  metrics.timings = {{"frontend", 1840, 3.25, 0.01}, {"backend \"ceres\"", 920, 7.5, 0.05}};
  const RunMetrics back = parseRunMetricsJson(toJson(metrics), "metrics.json");
  EXPECT_EQ(back.id.method, "vips");
  EXPECT_EQ(back.id.seed, 2);
  EXPECT_EQ(back.status, RunStatus::kOk);
  EXPECT_EQ(back.alignment, "se3");
  EXPECT_EQ(back.ate_rmse, metrics.ate_rmse);
  EXPECT_EQ(back.ate_mean, metrics.ate_mean);
  EXPECT_EQ(back.ate_min, 1e-9);
  EXPECT_EQ(back.associated_poses, 1840);
  EXPECT_EQ(back.trajectory_length_m, 121.62);
  ASSERT_EQ(back.timings.size(), 2u);
  EXPECT_EQ(back.timings[1].stage, "backend \"ceres\"");
  EXPECT_EQ(back.timings[1].calls, 920);
  EXPECT_EQ(back.timings[1].total_s, 7.5);

  const RunMetrics failed = parseRunMetricsJson(
      toJson(failedRun({"main", "visslam", "lot1", "round", 1}, "no slots\nmatched")), "m.json");
  EXPECT_EQ(failed.status, RunStatus::kFail);
  EXPECT_EQ(failed.failure_reason, "no slots\nmatched");
  EXPECT_TRUE(std::isnan(failed.ate_rmse));
  EXPECT_NE(toJson(failedRun({"m", "v", "l", "t", 1}, "x")).find("\"ate_rmse\": null"),
            std::string::npos);
}

TEST(ResultsTree, MetricsParseErrorsNameTheFileAndKey) {
  RunMetrics metrics;
  metrics.ate_rmse = 0.5;
  const std::string good = toJson(metrics);
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string text = good;
    text.replace(text.find(from), from.size(), to);
    return text;
  };
  const std::string missing = errorOf(
      [&] { parseRunMetricsJson(replaced("\"alignment\"", "\"alignmnt\""), "run/metrics.json"); });
  EXPECT_NE(missing.find("run/metrics.json"), std::string::npos) << missing;
  EXPECT_NE(missing.find("'alignment'"), std::string::npos) << missing;
  const std::string status =
      errorOf([&] { parseRunMetricsJson(replaced("\"ok\"", "\"done\""), "a.json"); });
  EXPECT_NE(status.find("\"done\""), std::string::npos) << status;
  const std::string number = errorOf(
      [&] { parseRunMetricsJson(replaced("\"ate_rmse\": 0.5", "\"ate_rmse\": \"x\""), "a.json"); });
  EXPECT_NE(number.find("'ate_rmse'"), std::string::npos) << number;
  const std::string truncated =
      errorOf([&] { parseRunMetricsJson(good.substr(0, good.size() / 2), "cut.json"); });
  EXPECT_NE(truncated.find("cut.json"), std::string::npos) << truncated;
  EXPECT_NE(truncated.find("invalid JSON"), std::string::npos) << truncated;
  // "ok" without a usable RMSE is not a completed run.
  EXPECT_THROW(parseRunMetricsJson(replaced("\"ate_rmse\": 0.5", "\"ate_rmse\": null"), "a.json"),
               std::runtime_error);
}

TEST(ResultsTree, WriteRunResultsWritesAllFilesMetricsLast) {
  TemporaryDirectory dir("results_write");
  vipsodom::datasets::Trajectory trajectory(2);
  trajectory[0].t = 0.5;
  trajectory[1].t = 0.55;
  trajectory[1].p = {1.25, -2.0, 0.1};
  RunMetrics metrics;
  metrics.ate_rmse = 0.125;
  metrics.timings = {{"frontend", 3, 0.75, 0.5}};
  const fs::path run = writeRunResults(dir.path(), {"main", "vins", "lot1", "left_45deg", 1},
                                       trajectory, "backend:\n  window_size: 10\n", metrics);
  EXPECT_EQ(run, dir.path() / "main/vins/lot1/left_45deg/seed1");
  EXPECT_EQ(entries(run), (std::vector<std::string>{"config.yaml", "metrics.json", "timings.csv",
                                                    "trajectory.tum"}));
  EXPECT_EQ(readAll(run / "timings.csv"), "stage,calls,total_s,max_s\nfrontend,3,0.75,0.5\n");
  EXPECT_EQ(readAll(run / "config.yaml"), "backend:\n  window_size: 10\n");
  const auto poses = vipsodom::datasets::readTumTrajectory((run / "trajectory.tum").string());
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[1].t, 0.55);
  EXPECT_EQ(poses[1].p.x(), 1.25);
  const RunMetrics back = readRunMetrics(run / "metrics.json");
  EXPECT_EQ(back.id.lot, "lot1");  // the identity is stored too
  EXPECT_EQ(back.ate_rmse, 0.125);
  EXPECT_TRUE(isRunComplete(run));
  fs::remove(run / "metrics.json");
  EXPECT_FALSE(isRunComplete(run));
}

TEST(ResultsTree, ScannerCollectsCompletedRunsAndReportsHalfOnes) {
  TemporaryDirectory dir("results_scan");
  vipsodom::testing::buildMainTree(dir.path());
  vipsodom::testing::addRun(dir.path(), "main", "vins", "lot1", "round", 10, 2.0);
  std::ofstream(dir.path() / "README.txt") << "not a run";  // stray files are ignored
  fs::create_directories(dir.path() / "main/vins/lot1/round/old_seed2");
  const ResultsScan scan = scanResults(dir.path());
  EXPECT_EQ(scan.runs.size(), 16u * 3u + 1u);
  ASSERT_EQ(scan.incomplete.size(), 3u);
  EXPECT_EQ(scan.incomplete[0].directory.filename(), "old_seed2");
  EXPECT_NE(scan.incomplete[0].reason.find("seed<k>"), std::string::npos);
  EXPECT_EQ(scan.incomplete[1].directory.filename(), "seed5");  // vips/lot1/round
  EXPECT_NE(scan.incomplete[1].reason.find("metrics.json"), std::string::npos);
  EXPECT_NE(scan.incomplete[1].reason.find("invalid JSON"), std::string::npos);
  EXPECT_EQ(scan.incomplete[2].directory.filename(), "seed4");  // vips/lot1/straight_0deg
  EXPECT_NE(scan.incomplete[2].reason.find("missing"), std::string::npos);

  // Numeric seed order: seed10 after seed3.
  std::vector<int> vins_round_seeds;
  for (const CompletedRun& run : scan.runs) {
    if (run.id.method == "vins" && run.id.lot == "lot1" && run.id.trajectory == "round") {
      vins_round_seeds.push_back(run.id.seed);
    }
  }
  EXPECT_EQ(vins_round_seeds, (std::vector<int>{1, 2, 3, 10}));
  const auto failed = std::count_if(scan.runs.begin(), scan.runs.end(), [](const auto& run) {
    return run.metrics.status == RunStatus::kFail;
  });
  EXPECT_EQ(failed, 4);
  EXPECT_THROW(scanResults(dir.path() / "nope"), std::runtime_error);
}

TEST(ResultsTree, MetricsFromAnEvaluation) {
  // Estimate = ground truth shifted by 0.3 m in x; without alignment the ATE is exactly 0.3.
  vipsodom::datasets::Trajectory gt, est;
  for (int i = 0; i < 11; ++i) {
    vipsodom::datasets::StampedPose pose;
    pose.t = 0.1 * i;
    pose.p = {0.5 * i, 0.0, 0.0};
    gt.push_back(pose);
    pose.p.x() += 0.3;
    est.push_back(pose);
  }
  EvaluationOptions options;
  options.alignment = AlignmentMode::kNone;
  RunMetrics metrics;
  setEvaluation(metrics, evaluateTrajectory(gt, est, options));
  EXPECT_EQ(metrics.alignment, "none");
  EXPECT_NEAR(metrics.ate_rmse, 0.3, 1e-12);
  EXPECT_NEAR(metrics.ate_max, 0.3, 1e-12);
  EXPECT_NEAR(metrics.ate_std, 0.0, 1e-12);
  EXPECT_EQ(metrics.associated_poses, 11);
  EXPECT_NEAR(metrics.trajectory_length_m, 5.0, 1e-12);
  EXPECT_NEAR(metrics.duration_s, 1.0, 1e-12);
}

}  // namespace
