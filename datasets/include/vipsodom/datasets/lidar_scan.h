// LiDAR scans of a spinning multi-beam sensor (issue 15), as the sensor delivers them: every
// point in the sensor frame l at its own firing time (no de-skewing), with its ring.
//
// Sensor frame l (Velodyne convention): x forward, y left, z up along the spin axis. A ring is
// one laser, numbered by elevation from the lowest (ring 0) upwards.
//
// On disk (dataset_format.h): `lidar_frames.csv` (one row `t` per scan: its start time),
// `lidar/NNNNNN.bin` (the scans, numbered as the rows) and the `lidar` block of calib.yaml
// (LidarCalib). A .bin file is little-endian: the 8 bytes "VPLIDAR1", uint32 point count, then
// per point float32 x, y, z (m, frame l), float32 dt (s since the scan start), uint16 ring and
// uint16 reserved (0): 20 bytes a point.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace vipsodom::datasets {

struct LidarPoint {
  Eigen::Vector3f p_l = Eigen::Vector3f::Zero();
  float dt = 0.0f;  // s since the scan start (firing time)
  std::uint16_t ring = 0;
};

struct LidarScan {
  double t = 0.0;  // scan start (s)
  std::vector<LidarPoint> points;
};

// What an estimator may know about the sensor (calib.yaml `lidar`).
struct LidarCalib {
  int rings = 16;
  double vertical_min_deg = -15.0;  // elevation of ring 0
  double vertical_max_deg = 15.0;   // elevation of the top ring
  double scan_rate_hz = 10.0;
  double range_sigma = 0.03;  // m
  double max_range = 100.0;   // m
  Eigen::Isometry3d T_b_l = Eigen::Isometry3d::Identity();
};

// Throws DatasetFormatError naming the file on a bad magic, a short file or a bad ring.
LidarScan readLidarScanBin(const std::string& path, double t, int rings);
// Writes atomically (a crash leaves no half file).
void writeLidarScanBin(const std::string& path, const LidarScan& scan);

}  // namespace vipsodom::datasets
