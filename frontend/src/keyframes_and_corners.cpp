// Slot-corner injection and the keyframe decision.
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_set>

#include "vipsodom/frontend/frontend.h"

namespace vipsodom::frontend {

int injectSlotCorners(const FrontendConfig& config,
                      const std::vector<perception::BevCornerFeature>& corners,
                      FeatureFrame& frame) {
  if (!config.ps_features) return 0;
  std::unordered_set<std::uint64_t> ids;
  for (const TrackedFeature& f : frame.features) ids.insert(f.id);
  const double min_sq = config.ps_min_distance_px * config.ps_min_distance_px;
  int added = 0;
  for (const perception::BevCornerFeature& corner : corners) {
    if (!perception::isSlotCornerFeatureId(corner.feature_id))
      throw std::invalid_argument("injectSlotCorners: feature id " +
                                  std::to_string(corner.feature_id) +
                                  " is not a slot-corner id (use slotCornerFeatureId)");
    // The same corner twice (or already injected): the first one counts.
    if (!corner.uv.allFinite() || !(corner.bearing_c.norm() > 0.0) || ids.count(corner.feature_id))
      continue;
    // The corner is the better landmark (its slot is also in the back end): ordinary features
    // on top of it would be the same image point tracked twice.
    auto& features = frame.features;
    features.erase(std::remove_if(features.begin(), features.end(),
                                  [&](const TrackedFeature& f) {
                                    return !f.slot_corner &&
                                           (f.uv - corner.uv).squaredNorm() < min_sq;
                                  }),
                   features.end());
    TrackedFeature f;
    f.id = corner.feature_id;
    f.uv = corner.uv;
    f.bearing_c = corner.bearing_c.normalized();
    // The corner comes from this frame's BEV detection; the injector keeps no history.
    f.track_length = 1;
    f.slot_corner = true;
    features.push_back(f);
    ids.insert(f.id);
    ++added;
  }
  return added;
}

KeyframeSelector::KeyframeSelector(const FrontendConfig& config,
                                   const perception::CameraModel& camera)
    : config_(config), camera_(&camera) {}

void KeyframeSelector::reset() {
  has_reference_ = false;
  reference_.clear();
}

bool KeyframeSelector::decide(FeatureFrame& frame, const Eigen::Matrix3d* R_ck_clast) {
  frame.parallax_px = 0.0;
  if (has_reference_) {
    // Parallax of a feature = angle between its bearing now and its bearing in the last
    // keyframe (rotated into the current camera when the rotation is known, so that turning
    // on the spot creates no parallax), in pixel-equivalents of the focal length.
    const double fx = camera_->intrinsics()[0];
    int shared = 0;
    double sum = 0.0;
    for (const TrackedFeature& f : frame.features) {
      const auto it =
          std::lower_bound(reference_.begin(), reference_.end(), f.id,
                           [](const TrackedFeature& r, std::uint64_t id) { return r.id < id; });
      if (it == reference_.end() || it->id != f.id) continue;
      const Eigen::Vector3d ref =
          R_ck_clast ? Eigen::Vector3d(*R_ck_clast * it->bearing_c) : it->bearing_c;
      const Eigen::Vector3d cur = f.bearing_c;
      sum += fx * std::atan2(ref.cross(cur).norm(), ref.dot(cur));
      ++shared;
    }
    frame.parallax_px = shared > 0 ? sum / shared : 0.0;
    frame.keyframe =
        shared < config_.keyframe_min_tracked || frame.parallax_px >= config_.keyframe_parallax_px;
  } else {
    frame.keyframe = true;
  }
  if (frame.keyframe) {
    reference_ = frame.features;
    std::sort(reference_.begin(), reference_.end(),
              [](const TrackedFeature& a, const TrackedFeature& b) { return a.id < b.id; });
    has_reference_ = true;
  }
  return frame.keyframe;
}

}  // namespace vipsodom::frontend
