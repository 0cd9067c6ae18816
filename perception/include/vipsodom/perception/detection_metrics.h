// Detection quality of marking points and slots against labels, the way PS2.0 results are
// reported: a detected marking point is correct within 10 px of a labelled one at 600 px
// image size (the tolerance scales with the image), a slot is correct when both entrance
// points are. Matching is one-to-one, nearest pairs first.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "vipsodom/perception/slot_detector.h"

namespace vipsodom::perception {

// Labels of one image, in pixels.
struct SlotGroundTruth {
  std::vector<Eigen::Vector2d> marking_points_px;
  std::vector<std::array<Eigen::Vector2d, 2>> slot_entrances_px;
};

// PS2.0 rule: 10 px at 600 px width.
double pointTolerancePx(int image_width_px);

struct DetectionMetrics {
  int images = 0;
  int labelled_points = 0, detected_points = 0, matched_points = 0;
  int labelled_slots = 0, detected_slots = 0, matched_slots = 0;
  double point_error_sum_px = 0.0;        // over matched points
  double slot_corner_error_sum_px = 0.0;  // over both entrance corners of matched slots

  double pointPrecision() const;
  double pointRecall() const;
  double slotPrecision() const;
  double slotRecall() const;
  double meanPointErrorPx() const;
  double meanSlotCornerErrorPx() const;

  // Adds one image's detections; `tolerance_px` from pointTolerancePx.
  void add(const SlotDetectionResult& detections, const SlotGroundTruth& truth,
           double tolerance_px);
  // Multi-line human-readable report.
  std::string report() const;
};

}  // namespace vipsodom::perception
