// A EuRoC ASL sequence read as a whole: IMU, ground truth and the camera image indices.
// Layout (https://projects.asl.ethz.ch/datasets/doku.php?id=kmavvisualinertialdatasets):
//   <root>/mav0/{imu0,cam0,cam1,state_groundtruth_estimate0}/data.csv, images in camN/data/.
// <root> may also be the mav0 folder itself, and trimmed copies that keep ground truth in
// gt0/data.csv (as ../shared/data/euroc-v102-imu-gt) are accepted.
#pragma once

#include <string>
#include <vector>

#include "vipsodom/datasets/dataset_format.h"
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

// True when `path` holds a EuRoC sequence (imu0/data.csv here or under mav0/).
bool isEurocSequence(const std::string& path);

// A EuRoC sequence as a Dataset, for the estimators (`vipsodom run --dataset <euroc folder>`):
//  - calib: camN/sensor.yaml (`camera_model: pinhole`, `distortion_model: radial-tangential`,
//    `intrinsics`, `distortion_coefficients`, `resolution`, `T_BS`, `rate_hz`) and
//    imu0/sensor.yaml (noise densities and random walks, `rate_hz`, `T_BS`). The dataset's body
//    frame is the IMU frame: T_b_c = T_BS(imu0)⁻¹ · T_BS(camN). Gravity 9.81 m/s² (EuRoC
//    states none). No wheel.
//  - imu: imu0/data.csv. Times are seconds since the epoch, as the EuRoC stamps.
//  - ground truth: state_groundtruth_estimate0/data.csv (or gt0/), else a `groundtruth*.tum`
//    file beside mav0/ (the first in name order, e.g. euroc-imu-april's groundtruth_pnp.tum).
//  - camera frames: cam0/data.csv rows; camera images (Dataset::camera_image) read lazily
//    from camN/data/<filename> as grey.
//  - pre-tracked features: camN/features/<t_ns>.csv, one file per frame (euroc-imu-april:
//    `ts, tag_rows, tag_cols, tag_size, tag_spacing, kp_x, kp_y, p_x, p_y, p_z, tag_id,
//    corner_idx`), feature id tag_id·4 + corner_idx, uv = (kp_x, kp_y). The grid
//    coordinates p_* are not read (an estimator must not see them). When cam0/data.csv is
//    absent the frame times are the feature files' stamps.
// Throws DatasetFormatError naming the file (and line) for a missing or malformed file.
Dataset datasetFromEuroc(const std::string& path);

}  // namespace vipsodom::datasets
