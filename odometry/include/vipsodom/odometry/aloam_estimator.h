// A-LOAM (the paper's LiDAR baseline): LOAM (Zhang & Singh, RSS 2014) as re-implemented on Ceres
// by A-LOAM (HKUST-Aerial-Robotics), LiDAR only, on Dataset::lidar_scan.
//
//   1. features (frontend/loam_features.h) of every scan;
//   2. scan-to-scan odometry at the scan rate: the sharp / flat points of the new scan, de-skewed
//      into its end frame by the constant-velocity motion of the current estimate, matched to
//      the previous scan's less-sharp / less-flat points (a line through the nearest point and
//      the nearest one of a neighbouring ring; a plane through the nearest, one of the same or a
//      lower ring and one of a higher ring), lidar_edge / lidar_plane factors with a Huber loss
//      on the relative pose, re-associated `odometry.iterations` times;
//   3. scan-to-map refinement every `mapping.every_n_scans` scans on a local voxel map (edge and
//      planar points in the world within `mapping.map_radius` of the sensor): k nearest
//      neighbours (nanoflann k-d tree) of each downsampled feature, a line where the
//      neighbours' covariance has one dominant direction, a plane where they fit one.
// The trajectory is the mapped pose (odometry pose where the mapping did not run) at the end of
// every scan, T_w_b with w = the body frame at the first scan. LiDAR odometry has no gravity:
// the first body frame is level only as far as the car stands level.
#pragma once

#include <memory>
#include <string>

#include "vipsodom/frontend/loam_features.h"
#include "vipsodom/odometry/estimator.h"

namespace vipsodom::odometry {

struct AloamConfig {
  frontend::LoamFeatureOptions features;
  // Scan-to-scan odometry (A-LOAM laserOdometry).
  int odometry_iterations = 2;         // re-associations per scan (A-LOAM: 2)
  int odometry_solver_iterations = 4;  // Ceres iterations per association (A-LOAM: 4)
  double match_distance_sq = 25.0;     // m²: nearest neighbour farther: no match (A-LOAM)
  double nearby_rings = 2.5;           // line/plane partners within this ring distance (A-LOAM)
  bool deskew = true;                  // constant-velocity de-skewing of every point
  // Scan-to-map refinement (A-LOAM laserMapping).
  bool mapping = true;
  int mapping_every_n_scans = 1;
  int mapping_iterations = 2;                  // (A-LOAM: 2)
  int mapping_solver_iterations = 4;           // (A-LOAM: 4)
  double map_edge_voxel = 0.2;                 // m (A-LOAM VLP-16 launch: mapping_line_resolution)
  double map_plane_voxel = 0.4;                // m (A-LOAM VLP-16 launch: mapping_plane_resolution)
  double map_radius = 60.0;                    // m: map points farther from the sensor are dropped
  int map_neighbours = 5;                      // k of the kNN fits (A-LOAM)
  double map_max_neighbour_distance_sq = 1.0;  // m² (A-LOAM)
  double line_eigen_ratio = 3.0;               // largest / middle eigenvalue of a line (A-LOAM)
  double plane_max_distance = 0.2;  // m: every neighbour this close to the plane (A-LOAM)
  // Residual weighting: unit weight (A-LOAM) and Huber loss at this scale (A-LOAM: 0.1 m).
  double huber_scale = 0.1;

  // The `aloam` block (features under `aloam.features`); unknown keys are errors naming them.
  static AloamConfig fromYaml(const YAML::Node& node, const std::string& context = "aloam");
  YAML::Node toYaml() const;
};

class AloamEstimator : public Estimator {
 public:
  explicit AloamEstimator(AloamConfig config) : config_(std::move(config)) {}
  static std::unique_ptr<AloamEstimator> fromMethodConfig(const YAML::Node& method_config,
                                                          const std::string& context = "method");
  static YAML::Node resolvedConfig(const YAML::Node& method_config,
                                   const std::string& context = "method");
  std::string name() const override { return "aloam"; }
  // Throws std::invalid_argument for a dataset without LiDAR scans.
  RunOutput run(const datasets::Dataset& dataset) override;
  const AloamConfig& config() const { return config_; }

 private:
  AloamConfig config_;
};

}  // namespace vipsodom::odometry
