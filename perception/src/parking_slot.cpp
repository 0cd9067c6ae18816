#include "vipsodom/perception/parking_slot.h"

#include <stdexcept>

namespace vipsodom::perception {

std::string toString(SlotType type) {
  switch (type) {
    case SlotType::kAngled:
      return "angled";
    case SlotType::kParallel:
      return "parallel";
    default:
      return "perpendicular";
  }
}

std::string toString(SlotOccupancy occupancy) {
  switch (occupancy) {
    case SlotOccupancy::kVacant:
      return "vacant";
    case SlotOccupancy::kOccupied:
      return "occupied";
    default:
      return "unknown";
  }
}

SlotType slotTypeFromString(const std::string& text) {
  if (text == "perpendicular") return SlotType::kPerpendicular;
  if (text == "angled") return SlotType::kAngled;
  if (text == "parallel") return SlotType::kParallel;
  throw std::invalid_argument("unknown slot type '" + text +
                              "'; accepted: perpendicular, angled, parallel");
}

Eigen::Vector2d SlotDetection::centerPx() const {
  return 0.25 * (corners_px[0] + corners_px[1] + corners_px[2] + corners_px[3]);
}

Eigen::Vector2d MetricSlot::center() const {
  return 0.25 * (corners[0] + corners[1] + corners[2] + corners[3]);
}

}  // namespace vipsodom::perception
