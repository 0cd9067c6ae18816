// A EuRoC ASL sequence read as a whole: IMU, ground truth and the camera image indices.
// Layout (https://projects.asl.ethz.ch/datasets/doku.php?id=kmavvisualinertialdatasets):
//   <root>/mav0/{imu0,cam0,cam1,state_groundtruth_estimate0}/data.csv, images in camN/data/.
// <root> may also be the mav0 folder itself, and trimmed copies that keep ground truth in
// gt0/data.csv (as ../shared/data/euroc-v102-imu-gt) are accepted.
#pragma once

#include <string>
#include <vector>

#include "vipsodom/datasets/measurements.h"
#include "vipsodom/datasets/trajectory_io.h"

namespace vipsodom::datasets {

struct EurocCamera {
  std::string name;       // "cam0", "cam1"
  std::string image_dir;  // absolute path of camN/data/
  std::vector<EurocImageEntry> images;
};

struct EurocSequence {
  std::string root;  // the folder holding imu0/ (mav0 or the sequence folder itself)
  std::vector<ImuSample> imu;
  std::vector<EurocGroundTruthSample> ground_truth;  // empty when the sequence has none
  std::vector<EurocCamera> cameras;                  // the camN folders present, in order
};

// Reads everything present; imu0/data.csv is required. Throws DatasetFormatError (naming the
// file and line) on malformed files and when `path` holds no EuRoC sequence.
EurocSequence readEurocSequence(const std::string& path);

}  // namespace vipsodom::datasets
