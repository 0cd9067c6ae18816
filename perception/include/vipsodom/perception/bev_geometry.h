// Geometry of the bird's-eye-view (BEV) image: the mapping H_b^v between BEV pixels and
// ground points in the body frame (paper eq. 1).
//
// Axis convention (vehicle forward is up in the image, the usual BEV/PS2.0 layout):
//   u (columns, to the right) runs along −y_body (the vehicle's right side is on the right),
//   v (rows, downwards)       runs along −x_body (forward is up).
// Pixel (u, v) denotes the centre of a pixel (OpenCV convention): the image area spans
// [−0.5, W − 0.5] × [−0.5, H − 0.5] and its geometric centre ((W − 1)/2, (H − 1)/2) is the
// body point `center_b`. One pixel covers metresPerPixel() metres in both directions.
//
// The body frame of the VIPS pipeline is the IMU/vehicle frame, whose origin is generally not
// where the BEV should be centred (e.g. the real rig's origin is on the rear axle while the
// BEV is centred on the car), hence the configurable `center_b`. The ground plane is
// z_body = ground_z_b (the ground height in the body frame, e.g. −0.3 m for an IMU 0.3 m above
// the road, 0 for a frame on the ground).
#pragma once

#include <Eigen/Core>
#include <string>

namespace YAML {
class Node;
}

namespace vipsodom::perception {

struct BevGeometryConfig {
  int width_px = 576;
  int height_px = 576;
  double extent_m = 11.32;                             // metres covered by the image width
  Eigen::Vector2d center_b = Eigen::Vector2d::Zero();  // body (x, y) at the image centre
  double ground_z_b = 0.0;                             // z of the ground plane in body frame
};

class BevGeometry {
 public:
  BevGeometry() : BevGeometry(BevGeometryConfig{}) {}
  // Throws std::invalid_argument for non-positive sizes or extent.
  explicit BevGeometry(const BevGeometryConfig& config);

  // Reads {width, height, extent_m | metres_per_pixel, center_b: [x, y], ground_z_b}; every
  // key is optional (defaults above) but unknown keys and giving both extent_m and
  // metres_per_pixel are errors. Messages are prefixed with `context` (e.g. "calib.yaml: bev").
  static BevGeometry fromYaml(const YAML::Node& node, const std::string& context = "bev");

  const BevGeometryConfig& config() const { return config_; }
  int width() const { return config_.width_px; }
  int height() const { return config_.height_px; }
  double metresPerPixel() const { return metres_per_pixel_; }
  const Eigen::Vector2d& centerBody() const { return config_.center_b; }
  double groundHeight() const { return config_.ground_z_b; }
  // Pixel coordinates of the image centre, ((W − 1)/2, (H − 1)/2).
  Eigen::Vector2d centerPixel() const;

  // Body (x, y) on the ground → BEV pixel (u, v), and back. Exact inverses of each other.
  Eigen::Vector2d bodyToPixel(const Eigen::Vector2d& xy_b) const;
  Eigen::Vector2d pixelToBody(const Eigen::Vector2d& uv) const;
  // Pixel → 3-D ground point in the body frame (z = ground_z_b).
  Eigen::Vector3d pixelToGroundPoint(const Eigen::Vector2d& uv) const;

  // The paper's H_b^v: homogeneous BEV pixel (u, v, 1) → homogeneous body (x, y, 1); and its
  // inverse. Both are affine (last row 0 0 1).
  Eigen::Matrix3d bodyFromPixel() const;
  Eigen::Matrix3d pixelFromBody() const;

  // True when uv lies inside the image area [−0.5, W − 0.5) × [−0.5, H − 0.5).
  bool contains(const Eigen::Vector2d& uv) const;

 private:
  BevGeometryConfig config_;
  double metres_per_pixel_;
};

}  // namespace vipsodom::perception
