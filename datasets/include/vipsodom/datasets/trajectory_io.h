// Trajectory and ground-truth files: the TUM trajectory format (read/write) and the EuRoC
// ASL csv layout (ground truth and IMU), as used by evo, OpenVINS and the EuRoC/TUM data sets.
//
// Every reader throws DatasetFormatError naming the file and 1-based line of the first
// malformed row (wrong field count, non-numeric or non-finite value, degenerate quaternion)
// and rejects timestamps that do not strictly increase. Writers write a temporary file in the
// target directory and rename it, so an interrupted write never leaves a half file behind.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "vipsodom/datasets/measurements.h"

namespace vipsodom::datasets {

// A pose at a time: T_w_b with position p_w_b and orientation q_w_b (unit quaternion).
struct StampedPose {
  double t = 0.0;  // seconds
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
};

using Trajectory = std::vector<StampedPose>;

// One row of EuRoC ground truth (state_groundtruth_estimate0 / gt0): the body (IMU) state
// in the world frame, with the gyroscope and accelerometer biases of the IMU.
struct EurocGroundTruthSample {
  double t = 0.0;  // seconds (converted from integer nanoseconds)
  std::int64_t t_ns = 0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();            // p_w_b
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // q_w_b
  Eigen::Vector3d v = Eigen::Vector3d::Zero();            // v_w_b
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();
};

// A malformed data file; what() is "<file>:<line>: <problem>" (line 0 = whole file).
class DatasetFormatError : public std::runtime_error {
 public:
  DatasetFormatError(std::string file, int line, const std::string& problem);
  const std::string& file() const { return file_; }
  int line() const { return line_; }

 private:
  std::string file_;
  int line_;
};

// --- TUM: one pose per line, `timestamp tx ty tz qx qy qz qw`, blank lines and lines
// starting with '#' ignored, fields separated by spaces or tabs.
Trajectory readTumTrajectory(const std::string& path);
// Writes with shortest round-trip number formatting (read back gives identical doubles).
// `header` (optional) is written as '#' comment lines first.
void writeTumTrajectory(const std::string& path, const Trajectory& trajectory,
                        const std::string& header = "");

// --- EuRoC ASL csv: comma separated, '#' header, integer nanosecond timestamps.
// Ground truth `t_ns, px, py, pz, qw, qx, qy, qz, vx, vy, vz, bgx, bgy, bgz, bax, bay, baz`
// (state_groundtruth_estimate0/data.csv). Rows with only the first 8 columns (pose only,
// as in some EuRoC-style exports) are accepted, velocity and biases are then zero.
std::vector<EurocGroundTruthSample> readEurocGroundTruth(const std::string& path);
// IMU `t_ns, wx, wy, wz, ax, ay, az` (imu0/data.csv).
std::vector<ImuSample> readEurocImu(const std::string& path);
// Camera index `t_ns, filename` (cam0/data.csv); filenames are relative to cam0/data/.
struct EurocImageEntry {
  double t = 0.0;
  std::int64_t t_ns = 0;
  std::string filename;
};
std::vector<EurocImageEntry> readEurocImageIndex(const std::string& path);

// Drops velocity and biases.
Trajectory toTrajectory(const std::vector<EurocGroundTruthSample>& ground_truth);

// Resolves a EuRoC ground-truth location: a csv file itself, or a sequence directory
// (`mav0/` or its parent) containing state_groundtruth_estimate0/data.csv or gt0/data.csv.
std::string findEurocGroundTruthFile(const std::string& path);

enum class TrajectoryFileFormat { kTum, kEurocCsv };
// By extension (.csv → EuRoC, .txt/.tum → TUM), else by the first data line (commas →
// EuRoC, whitespace → TUM). Directories are EuRoC sequences.
TrajectoryFileFormat detectTrajectoryFormat(const std::string& path);
// Reads a TUM file, EuRoC ground-truth csv or EuRoC sequence directory as poses.
Trajectory readTrajectory(const std::string& path);

// Converts integer nanoseconds to seconds without losing the sub-second digits to the
// large epoch offset (split into whole seconds and remainder before converting).
double nanosecondsToSeconds(std::int64_t t_ns);

}  // namespace vipsodom::datasets
