// LOAM feature extraction (Zhang & Singh, RSS 2014, §V-A; the A-LOAM re-implementation's
// scanRegistration): what KLT is to images, this is to LiDAR scans.
//
// Per ring, points in firing (azimuth) order; the curvature of point i is
//   c_i = ‖Σ_{j=−k..k, j≠0} (p_{i+j} − p_i)‖²      (k = curvature_neighbours, LOAM: 5)
// and each ring is cut into `sectors` equal pieces. In every sector the points of largest c
// above edge_threshold become edges (the first max_sharp "sharp", up to max_less_sharp "less
// sharp"), the points of smallest c below plane_threshold become "flat" (up to max_flat); every
// other non-edge point is "less flat", voxel-downsampled. A chosen point blocks its k
// neighbours on either side when they are close to it (no two features on one spot).
// Unreliable points are excluded before selection, as the LOAM paper prescribes (A-LOAM
// dropped these two tests; we keep them):
//   - occlusion: at a depth jump between neighbours whose rays are nearly parallel, the k
//     points on the far side are the edge of an occluded surface, not a real edge;
//   - parallel beams: a point whose both neighbours are far from it relative to its range lies
//     on a surface nearly parallel to the beam.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "vipsodom/datasets/lidar_scan.h"

#include <yaml-cpp/yaml.h>

namespace vipsodom::frontend {

struct LoamFeatureOptions {
  int curvature_neighbours = 5;  // k (LOAM, A-LOAM)
  int sectors = 6;               // per ring (A-LOAM)
  double edge_threshold = 0.1;   // c above: edge candidate (A-LOAM)
  double plane_threshold = 0.1;  // c below: plane candidate (A-LOAM)
  int max_sharp = 2;             // per sector (A-LOAM)
  int max_less_sharp = 20;       // per sector, sharp included (A-LOAM)
  int max_flat = 4;              // per sector (A-LOAM)
  // m²: a chosen point blocks its neighbours while consecutive points are closer than this
  // squared distance (A-LOAM: 0.05 m², i.e. 0.22 m).
  double neighbour_block_distance_sq = 0.05;
  double less_flat_voxel = 0.2;  // m (A-LOAM downsamples less-flat points at 0.2 m)
  double minimum_range = 0.3;    // m: nearer points are dropped (A-LOAM `minimum_range`)
  // Occlusion test (LOAM §V-A; thresholds of the authors' loam_velodyne code): neighbours more
  // than √occlusion_gap_sq apart whose rays, scaled to the nearer depth, differ by less than
  // occlusion_angle (rad).
  bool reject_occluded = true;
  double occlusion_gap_sq = 0.1;
  double occlusion_angle = 0.1;
  // Parallel-beam test (loam_velodyne): both squared neighbour distances above
  // parallel_beam_ratio_sq × range².
  bool reject_parallel_beams = true;
  double parallel_beam_ratio_sq = 0.0002;

  // Reads the keys above; unknown keys are errors naming the key (`context` prefixes them).
  static LoamFeatureOptions fromYaml(const YAML::Node& node, const std::string& context);
  YAML::Node toYaml() const;  // every key with its value
};

struct LoamPoint {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  // sensor frame at its firing time
  double dt = 0.0;                              // s since the scan start
  int ring = 0;
  double curvature = 0.0;
};

struct LoamFeatures {
  std::vector<LoamPoint> sharp, less_sharp, flat, less_flat;  // less_sharp ⊇ sharp
};

LoamFeatures extractLoamFeatures(const datasets::LidarScan& scan, int rings,
                                 const LoamFeatureOptions& options);

// Voxel-grid downsampling: one point per occupied cube of edge `leaf` (the centroid of the
// points inside, with the dt and ring of the point nearest to it). Written here because
// nanoflann (our k-d tree) has no voxel filter and PCL is too heavy a dependency for one
// function; order of the output: by voxel index (deterministic).
std::vector<LoamPoint> voxelDownsample(const std::vector<LoamPoint>& points, double leaf);

}  // namespace vipsodom::frontend
