// Ray-cast renderer of the four surround-view fisheye images of the simulated lot (issue 4,
// "Surround view"): for every pixel of every camera the ray of the Kannala–Brandt model
// (perception/camera_model.h) is cast into the world and shaded by the first thing it hits:
//   - the floor (z = 0): concrete texture anchored in the world plus the painted markings
//     with their wear, looked up in a world-frame paint map rasterised once (anti-aliased,
//     paint_texel_m per texel);
//   - an above-ground box (parked car, pillar, wall, core) or the ego car: flat-shaded faces
//     (a fixed light direction, one colour per car) that occlude the ground behind them;
//   - the ceiling (z = world.ceiling_height), plain.
// Each camera gets an exposure gain per frame (drawn from the frame seed). IPM of these
// images (perception/bev_stitcher.h) then shows the real stretching of everything above the
// ground, which the direct BEV renderer (sim_bev.h) only approximates.
//
// Not modelled: lens vignetting, blur/defocus, noise, reflections, texture on the boxes,
// ceiling lights. Rows are rendered in parallel with cv::parallel_for_.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "vipsodom/datasets/lot_world.h"
#include "vipsodom/perception/camera_rig.h"

namespace vipsodom::datasets {

struct SurroundRenderOptions {
  // Image size of every camera; the rig's intrinsics are scaled from its own size (the real
  // rig: 1920×1080), which must have the same aspect ratio.
  int width_px = 960;
  int height_px = 540;
  int supersampling = 2;        // n×n rays per pixel, averaged (anti-aliasing)
  double paint_texel_m = 0.01;  // resolution of the world paint map
  double max_range_m = 40.0;    // boxes further from a camera are not tested
  bool parallel = true;         // cv::parallel_for_ over rows
};

class SurroundRenderer {
 public:
  // rig_body: the surround cameras in the body frame (e.g. Simulation::rig_body);
  // footprint_b: the ego car on the ground (body frame); ground_z_b: the floor's z in the body
  // frame. The world is copied. Throws std::invalid_argument on an empty rig, non-positive
  // sizes or an aspect ratio that differs from the rig's images.
  SurroundRenderer(const LotWorld& world, const perception::CameraRig& rig_body,
                   const Eigen::AlignedBox2d& footprint_b, double ground_z_b,
                   const SurroundRenderOptions& options = {});

  // The rig at the render resolution (body frame): what IPM of the rendered images needs.
  const perception::CameraRig& rig() const { return rig_; }
  const SurroundRenderOptions& options() const { return options_; }

  // BGR images of every camera (rig order) at body pose T_w_b.
  std::vector<cv::Mat> render(const Eigen::Isometry3d& T_w_b, std::uint64_t frame_seed) const;
  cv::Mat renderCamera(std::size_t camera, const Eigen::Isometry3d& T_w_b,
                       std::uint64_t frame_seed) const;

  // Paint at a world ground point: coverage × brightness in [0, 1] (0 = bare floor),
  // bilinear in the paint map. This is the marking layout the images are rendered from.
  double paintAt(const Eigen::Vector2d& p_w) const;
  // True when the segment from camera `camera`'s centre to the world ground point p_w passes
  // through a box or the ego car (the camera does not see that ground point).
  bool groundPointOccluded(std::size_t camera, const Eigen::Isometry3d& T_w_b,
                           const Eigen::Vector2d& p_w) const;

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
  perception::CameraRig rig_;
  SurroundRenderOptions options_;
};

}  // namespace vipsodom::datasets
