// Direct BEV renderer of the simulated lot: what IPM of the four fisheye images would give,
// computed without rendering the fisheye images first.
//
// What it models:
// - the floor (concrete texture anchored in the world) and the painted markings with their
//   wear, seen from above at the BEV's metres-per-pixel;
// - the IPM stretching of everything above the ground: each BEV pixel belongs to one camera
//   (sectors split at the car's diagonals, as in the usual stitching), and a box (parked car,
//   pillar, wall) covers every ground point whose ray to that camera's centre passes through
//   it, i.e. the box's "shadow" from the camera centre onto the ground — exactly where IPM
//   paints the box's texture;
// - the ego car's footprint (black), the floor reflections of ceiling lights (bright smears at
//   the IPM image of each light's mirror point), per-camera exposure differences, and the loss
//   of sharpness towards the BEV border (fisheye resolution falls with incidence angle).
// What it does not model: lens vignetting and chromatic effects, the exact fisheye
// resampling blur, seam blending, dynamic objects, texture on the boxes (they are drawn in
// flat shades with height-dependent brightness).
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <vector>

#include "vipsodom/datasets/lot_world.h"
#include "vipsodom/perception/bev_geometry.h"
#include "vipsodom/perception/camera_rig.h"

namespace vipsodom::datasets {

class BevRenderer {
 public:
  // rig_body: the four surround cameras in the body frame; footprint_b: the car on the ground.
  BevRenderer(const LotWorld& world, const perception::CameraRig& rig_body,
              const perception::BevGeometry& bev, const Eigen::AlignedBox2d& footprint_b);

  // BGR image of the BEV at body pose T_w_b; `frame_seed` varies the exposure per frame.
  cv::Mat render(const Eigen::Isometry3d& T_w_b, std::uint64_t frame_seed) const;

  // True when the ground point (body frame) is covered by a box in the IPM of its camera or
  // by the ego car, i.e. a marking there is not visible in the BEV.
  bool groundPointHidden(const Eigen::Isometry3d& T_w_b, const Eigen::Vector2d& xy_b) const;

  const perception::BevGeometry& geometry() const { return bev_; }

 private:
  // Ground polygon (world frame) that box `box` covers when seen from camera centre c_w.
  std::vector<Eigen::Vector2d> shadowPolygon(const WorldBox& box, const Eigen::Vector3d& c_w) const;
  int cameraForBodyPoint(const Eigen::Vector2d& xy_b) const;

  const LotWorld& world_;
  perception::CameraRig rig_;
  perception::BevGeometry bev_;
  Eigen::AlignedBox2d footprint_b_;
  cv::Mat camera_index_;  // CV_8U, which camera each BEV pixel comes from
};

}  // namespace vipsodom::datasets
