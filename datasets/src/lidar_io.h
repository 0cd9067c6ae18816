// lidar.yaml (internal to datasets/src): the LidarCalib of a dataset directory that has scans.
// Keys: rings, vertical_min_deg, vertical_max_deg, scan_rate_hz, range_sigma (m), max_range (m),
// p_b_l [x, y, z] and q_b_l_xyzw (the sensor in the body frame).
#pragma once

#include <string>

#include "vipsodom/datasets/lidar_scan.h"

namespace vipsodom::datasets {

void writeLidarYaml(const std::string& path, const LidarCalib& calib);
// Throws DatasetFormatError naming the file (and line) on a missing, unknown or bad key.
LidarCalib readLidarYaml(const std::string& path);

}  // namespace vipsodom::datasets
