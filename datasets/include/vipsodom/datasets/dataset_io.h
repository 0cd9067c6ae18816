// Reader and writer of the dataset directory format (see dataset_format.h for the layout).
// Numbers are written in shortest round-trip form, so write → read gives identical doubles.
// The reader throws DatasetFormatError ("<file>:<line>: <problem>") on a malformed row, a
// non-finite value, an unknown calib key, or timestamps that go backwards (imu, wheel,
// ground truth and frame indices must strictly increase; features, slots and slot detections
// must not decrease). Measurement channels (`<name>.csv`, measurement_channel.h) are read on
// first use through Dataset::channel; writeDataset writes the in-memory Dataset::channels.
#pragma once

#include <string>

#include "vipsodom/datasets/dataset_format.h"

namespace vipsodom::datasets {

struct DatasetWriteOptions {
  bool write_bev_images = false;  // uses Dataset::bev_image for every BEV frame
  // lidar_frames.csv, lidar.yaml and lidar/NNNNNN.bin from Dataset::lidar_scan (a dataset
  // without LiDAR is an error).
  bool write_lidar = false;
  // Writes camK/NNNNNN.png for every camera frame of every camera the dataset has images of
  // (Dataset::camera_image; a camera whose first image is empty has none).
  bool write_camera_images = false;
};

// Creates `directory` (and parents) if needed and writes every file of the format.
void writeDataset(const std::string& directory, const Dataset& dataset,
                  const DatasetWriteOptions& options = {});
Dataset readDataset(const std::string& directory);

// Individual files, for tools and tests.
void writeCalibYaml(const std::string& path, const DatasetCalib& calib);
DatasetCalib readCalibYaml(const std::string& path);
// "NNNNNN.png" of camera frame `frame` (camK/ and bev/ numbering).
std::string cameraImageName(std::size_t frame);
// An image file as 8-bit grey; DatasetFormatError naming the file when it is missing or
// cannot be decoded.
cv::Mat readGreyImage(const std::string& path);

}  // namespace vipsodom::datasets
