// A synthetic results tree with known numbers, shared by the table and CLI tests.
#pragma once

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "vipsodom/experiments/results_tree.h"

namespace vipsodom::testing {

namespace fs = std::filesystem;

// A fresh, empty temporary directory removed at the end of the test.
class TemporaryDirectory {
 public:
  explicit TemporaryDirectory(const std::string& name)
      : path_(fs::temp_directory_path() /
              (name + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter()++))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TemporaryDirectory() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  const fs::path& path() const { return path_; }

 private:
  static int& counter() {
    static int value = 0;
    return value;
  }
  fs::path path_;
};

constexpr double kFail = std::numeric_limits<double>::quiet_NaN();

// One run; `rmse` NaN writes a failed run.
inline fs::path addRun(const fs::path& root, const std::string& sweep, const std::string& method,
                       const std::string& lot, const std::string& trajectory, int seed, double rmse,
                       const std::string& alignment = "posyaw") {
  const experiments::RunId id{sweep, method, lot, trajectory, seed};
  experiments::RunMetrics metrics;
  if (std::isnan(rmse)) {
    metrics = experiments::failedRun(id, "tracking lost");
  } else {
    metrics.id = id;
    metrics.ate_rmse = rmse;
    metrics.ate_mean = rmse * 0.9;
    metrics.ate_median = rmse * 0.85;
    metrics.ate_std = rmse * 0.3;
    metrics.ate_min = 0.0;
    metrics.ate_max = rmse * 2.0;
    metrics.associated_poses = 100;
    metrics.trajectory_length_m = 5.0;
    metrics.duration_s = 24.0;
  }
  metrics.alignment = alignment;
  datasets::Trajectory trajectory_poses(2);
  trajectory_poses[1].t = 1.0;
  return experiments::writeRunResults(root, id,
                                      std::isnan(rmse) ? datasets::Trajectory{} : trajectory_poses,
                                      "method: " + method + "\n", metrics);
}

// Sweep "main" (seeds 1-3), numbers chosen so the expected table is known by hand:
//                     EKF    VISSLAM   VINS           VIPS-Odom
//   straight (#1)     0.12   0.30      0.08 (2nd)     0.05 (best)
//   straight (#2)     0.20   0.10 (b)  0.10 (b)       0.15
//   round (#1)        1.20   fail      2.00           1.00 (best), EKF 2nd
//   round (#2)        3.00   1.50 (2)  2.00‡ (1 fail) 1.10 (best)
// plus a half-written and a corrupt run (must be ignored) under vips.
inline void buildMainTree(const fs::path& root) {
  const auto seeds3 = [&](const std::string& method, const std::string& lot,
                          const std::string& trajectory, double a, double b, double c) {
    addRun(root, "main", method, lot, trajectory, 1, a);
    addRun(root, "main", method, lot, trajectory, 2, b);
    addRun(root, "main", method, lot, trajectory, 3, c);
  };
  seeds3("ekf", "lot1", "straight_0deg", 0.10, 0.12, 0.14);
  seeds3("ekf", "lot2", "straight_0deg", 0.20, 0.20, 0.20);
  seeds3("ekf", "lot1", "round", 1.0, 1.2, 1.4);
  seeds3("ekf", "lot2", "round", 3.0, 3.0, 3.0);
  seeds3("visslam", "lot1", "straight_0deg", 0.30, 0.30, 0.30);
  seeds3("visslam", "lot2", "straight_0deg", 0.10, 0.10, 0.10);
  seeds3("visslam", "lot1", "round", kFail, kFail, kFail);
  seeds3("visslam", "lot2", "round", 1.5, 1.5, 1.5);
  seeds3("vins", "lot1", "straight_0deg", 0.07, 0.08, 0.09);
  seeds3("vins", "lot2", "straight_0deg", 0.10, 0.10, 0.10);
  seeds3("vins", "lot1", "round", 2.0, 2.0, 2.0);
  seeds3("vins", "lot2", "round", 1.8, 2.2, kFail);
  seeds3("vips", "lot1", "straight_0deg", 0.05, 0.05, 0.05);
  seeds3("vips", "lot2", "straight_0deg", 0.15, 0.15, 0.15);
  seeds3("vips", "lot1", "round", 1.0, 1.0, 1.0);
  seeds3("vips", "lot2", "round", 1.0, 1.2, 1.1);
  // Interrupted run: files but no metrics.json; and a run whose metrics.json is cut short.
  const fs::path half = root / "main" / "vips" / "lot1" / "straight_0deg" / "seed4";
  fs::create_directories(half);
  std::ofstream(half / "trajectory.tum") << "0 0 0 0 0 0 0 1\n";
  const fs::path corrupt = root / "main" / "vips" / "lot1" / "round" / "seed5";
  fs::create_directories(corrupt);
  std::ofstream(corrupt / "metrics.json") << "{\n  \"status\": \"ok\",\n  \"ate_rmse\": 9";
}

}  // namespace vipsodom::testing
