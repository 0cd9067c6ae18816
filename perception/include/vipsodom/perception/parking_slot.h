// Parking-slot types shared by the detector, the trackers, the simulator and the factors.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>

namespace vipsodom::perception {

enum class SlotType { kPerpendicular, kAngled, kParallel };
enum class SlotOccupancy { kVacant, kOccupied, kUnknown };

std::string toString(SlotType type);
std::string toString(SlotOccupancy occupancy);
// Throws std::invalid_argument naming the accepted values.
SlotType slotTypeFromString(const std::string& text);

// A slot detected in one BEV image. Corners are BEV pixels (u, v), entrance pair first
// (corners[0], corners[1]), then the two far corners so that the polygon 0-1-2-3 is simple.
struct SlotDetection {
  std::array<Eigen::Vector2d, 4> corners_px;
  std::array<bool, 4> corner_visible{{true, true, true, true}};
  SlotType type = SlotType::kPerpendicular;
  SlotOccupancy occupancy = SlotOccupancy::kUnknown;
  double confidence = 1.0;

  Eigen::Vector2d centerPx() const;
};

// A slot in metric coordinates of some frame (body or world), on the ground plane.
struct MetricSlot {
  std::array<Eigen::Vector2d, 4> corners;  // entrance pair first
  SlotType type = SlotType::kPerpendicular;
  SlotOccupancy occupancy = SlotOccupancy::kUnknown;
  // Added for the trackers: a corner flagged not visible (occluded or inferred by the
  // detector) gets a larger measurement noise; confidence is the detector's score.
  std::array<bool, 4> corner_visible{{true, true, true, true}};
  double confidence = 1.0;
  Eigen::Vector2d center() const;
};

}  // namespace vipsodom::perception
