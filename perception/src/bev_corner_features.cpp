#include "vipsodom/perception/bev_corner_features.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace vipsodom::perception {
namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr std::uint64_t kMaxSlotId = std::uint64_t{1} << 60;
}  // namespace

std::uint64_t slotCornerFeatureId(std::uint64_t slot_id, int corner_index) {
  if (corner_index < 0 || corner_index > 3) {
    throw std::invalid_argument("slotCornerFeatureId: corner index must be 0..3, got " +
                                std::to_string(corner_index));
  }
  if (slot_id >= kMaxSlotId) {
    throw std::invalid_argument("slotCornerFeatureId: slot id " + std::to_string(slot_id) +
                                " must be below 2^60");
  }
  return kSlotCornerFeatureIdBit | (slot_id << 2) | static_cast<std::uint64_t>(corner_index);
}

bool isSlotCornerFeatureId(std::uint64_t feature_id) {
  return (feature_id & kSlotCornerFeatureIdBit) != 0 && (feature_id >> 63) == 0;
}

std::optional<SlotCornerRef> decodeSlotCornerFeatureId(std::uint64_t feature_id) {
  if (!isSlotCornerFeatureId(feature_id)) return std::nullopt;
  const std::uint64_t payload = feature_id & ~kSlotCornerFeatureIdBit;
  return SlotCornerRef{payload >> 2, static_cast<int>(payload & 3u)};
}

std::optional<BevCornerFeature> projectBevCornerToCamera(const Eigen::Vector2d& uv_bev,
                                                         const BevGeometry& bev,
                                                         const CameraModel& camera,
                                                         const Eigen::Isometry3d& T_b_c,
                                                         std::uint64_t slot_id, int corner_index,
                                                         const CornerVisibility& visibility) {
  BevCornerFeature feature;
  feature.feature_id = slotCornerFeatureId(slot_id, corner_index);
  feature.p_b = bev.pixelToGroundPoint(uv_bev);
  const Eigen::Vector3d p_c = T_b_c.inverse() * feature.p_b;
  const double depth = p_c.norm();
  if (!(depth >= visibility.min_depth_m)) return std::nullopt;
  const double incidence = std::atan2(p_c.head<2>().norm(), p_c.z());
  if (incidence > visibility.max_incidence_deg * kPi / 180.0) return std::nullopt;
  if (!camera.project(p_c, &feature.uv)) return std::nullopt;
  if (!camera.isInImage(feature.uv, visibility.image_margin_px)) return std::nullopt;
  feature.bearing_c = p_c / depth;
  return feature;
}

}  // namespace vipsodom::perception
