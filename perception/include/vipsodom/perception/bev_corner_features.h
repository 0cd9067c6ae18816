// Parking-slot corners as extra front-end features (paper §III-D, Fig. "front"): a corner
// detected in the BEV is a ground point (H_b^v), which is reprojected into the front fisheye
// and tracked there like a Shi–Tomasi corner, under a feature id derived from the slot's
// track id and the corner index so that the same physical corner keeps its id over frames.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>

#include "vipsodom/perception/bev_geometry.h"
#include "vipsodom/perception/camera_model.h"

namespace vipsodom::perception {

// Feature ids of slot corners have this bit set, so they never collide with the front end's
// own (sequential) feature ids, which must stay below it.
constexpr std::uint64_t kSlotCornerFeatureIdBit = std::uint64_t{1} << 62;

// (slot track id, corner index 0..3) ↔ feature id. slot_id must be < 2^60; throws
// std::invalid_argument otherwise or for a corner index outside 0..3.
std::uint64_t slotCornerFeatureId(std::uint64_t slot_id, int corner_index);
bool isSlotCornerFeatureId(std::uint64_t feature_id);
// Inverse of slotCornerFeatureId; nullopt when the id is not a slot-corner id.
struct SlotCornerRef {
  std::uint64_t slot_id = 0;
  int corner_index = 0;
};
std::optional<SlotCornerRef> decodeSlotCornerFeatureId(std::uint64_t feature_id);

struct CornerVisibility {
  double image_margin_px = 10.0;    // keep away from the border (KLT window)
  double max_incidence_deg = 85.0;  // reject grazing rays at the fisheye's rim
  double min_depth_m = 0.3;         // reject points (almost) at the camera
};

struct BevCornerFeature {
  std::uint64_t feature_id = 0;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();          // pixel in the camera image
  Eigen::Vector3d bearing_c = Eigen::Vector3d::UnitZ();  // unit ray in the camera frame
  Eigen::Vector3d p_b = Eigen::Vector3d::Zero();         // ground point, body frame
};

// BEV pixel → body ground point (bev.pixelToGroundPoint) → camera pixel through T_b_c and
// the camera model. nullopt when the point is behind the camera, closer than min_depth_m,
// beyond max_incidence_deg, outside the model's field of view or outside the image by the
// margin. The returned id is slotCornerFeatureId(slot_id, corner_index).
std::optional<BevCornerFeature> projectBevCornerToCamera(
    const Eigen::Vector2d& uv_bev, const BevGeometry& bev, const CameraModel& camera,
    const Eigen::Isometry3d& T_b_c, std::uint64_t slot_id, int corner_index,
    const CornerVisibility& visibility = CornerVisibility());

}  // namespace vipsodom::perception
