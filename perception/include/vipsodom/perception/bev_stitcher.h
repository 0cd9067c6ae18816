// Bird's-eye-view synthesis by inverse perspective mapping (IPM, paper §III-B, eq. 1):
// every BEV pixel is a ground point (BevGeometry), which each camera of the rig sees at some
// pixel (T_c_b then the camera model). The lookup tables are computed once per rig and BEV
// geometry; stitching a frame is one cv::remap per camera over the part of the BEV that
// camera contributes to.
//
// Camera choice: per BEV pixel, among the cameras that see the ground point inside their
// image and within max_incidence_deg of their optical axis, the one with the smallest
// incidence angle (least stretched, least affected by the flat-ground assumption) wins.
// With blend_band_deg > 0 the cameras are instead feathered at the seams: camera i gets
// weight max(0, 1 − (θ_i − θ_min)/band), normalised over the cameras, so the weights are
// 50/50 on the seam and the best camera alone beyond `band` of angle difference.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "vipsodom/perception/bev_geometry.h"
#include "vipsodom/perception/camera_rig.h"

namespace vipsodom::perception {

struct BevStitcherOptions {
  double max_incidence_deg = 90.0;  // rays further off-axis are not used
  double blend_band_deg = 0.0;      // 0: per-pixel best camera; > 0: feathered seams
  double image_margin_px = 1.0;     // source pixels closer to the image border are unused
  // Ground region left empty (black, invalid), e.g. the vehicle's own footprint.
  std::optional<Eigen::AlignedBox2d> masked_region_b;
  // Fixed-point remap tables (cv::convertMaps, 1/32 px): about 2x faster than float maps.
  bool fixed_point_maps = true;
};

class BevStitcher {
 public:
  static constexpr std::uint8_t kNoCamera = 255;

  // Precomputes the tables. The rig's T_b_c must be in the body frame of `bev` (whose ground
  // plane is z = bev.groundHeight()). Throws std::invalid_argument for an empty rig, more
  // than 254 cameras or invalid options.
  BevStitcher(const CameraRig& rig, const BevGeometry& bev,
              const BevStitcherOptions& options = BevStitcherOptions());

  // Builds the BEV from one image per rig camera (rig order; all of the same type, each of
  // its camera's size). Pixels no camera sees are 0. Throws std::invalid_argument naming the
  // camera on a size/type mismatch.
  void stitch(const std::vector<cv::Mat>& images, cv::Mat& bev_image) const;

  // CV_8U, 255 where at least one camera contributes, 0 elsewhere.
  const cv::Mat& validMask() const { return valid_mask_; }
  // CV_8U, index of the camera with the smallest incidence angle per BEV pixel, kNoCamera
  // where none sees it.
  const cv::Mat& cameraIndexMap() const { return camera_index_; }
  // CV_32F, per camera: its blending weight over the whole BEV (0 where unused; with
  // blend_band_deg = 0 exactly the indicator of cameraIndexMap() == i).
  cv::Mat cameraWeight(std::size_t camera_index) const;
  // Source pixel of camera i for BEV pixel uv (exact, not from the tables); nullopt when
  // that camera does not see the ground point inside its image and incidence limit.
  std::optional<Eigen::Vector2d> sourcePixel(std::size_t camera_index,
                                             const Eigen::Vector2d& uv_bev) const;

  const BevGeometry& geometry() const { return bev_; }
  const CameraRig& rig() const { return rig_; }
  const BevStitcherOptions& options() const { return options_; }

 private:
  struct CameraTables {
    cv::Rect roi;        // part of the BEV this camera contributes to
    cv::Mat map1, map2;  // remap tables over roi (fixed point: CV_16SC2 + CV_16UC1)
    cv::Mat mask;        // CV_8U over roi, hard selection
    cv::Mat weight;      // CV_32F over roi, blending
  };

  // Incidence angle and source pixel of camera i for body ground point p_b.
  bool look(std::size_t camera_index, const Eigen::Vector3d& p_b, double* theta,
            Eigen::Vector2d* uv) const;

  CameraRig rig_;
  BevGeometry bev_;
  BevStitcherOptions options_;
  std::vector<Eigen::Isometry3d> T_c_b_;
  std::vector<CameraTables> tables_;
  cv::Mat valid_mask_;
  cv::Mat camera_index_;
};

}  // namespace vipsodom::perception
