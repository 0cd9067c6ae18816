#include "vipsodom/perception/detection_metrics.h"

#include <algorithm>
#include <cstdio>
#include <functional>
#include <tuple>

namespace vipsodom::perception {

double pointTolerancePx(int image_width_px) { return 10.0 * image_width_px / 600.0; }

namespace {

double ratio(int num, int den) { return den > 0 ? static_cast<double>(num) / den : 1.0; }

// One-to-one matching of pairs with cost <= tol, cheapest first. Returns matched costs.
std::vector<double> greedyMatch(int n_det, int n_truth, const std::function<double(int, int)>& cost,
                                double tol) {
  std::vector<std::tuple<double, int, int>> pairs;
  for (int d = 0; d < n_det; ++d)
    for (int t = 0; t < n_truth; ++t) {
      const double c = cost(d, t);
      if (c <= tol) pairs.emplace_back(c, d, t);
    }
  std::sort(pairs.begin(), pairs.end());
  std::vector<bool> used_d(n_det, false), used_t(n_truth, false);
  std::vector<double> matched;
  for (const auto& [c, d, t] : pairs) {
    if (used_d[d] || used_t[t]) continue;
    used_d[d] = used_t[t] = true;
    matched.push_back(c);
  }
  return matched;
}

}  // namespace

double DetectionMetrics::pointPrecision() const { return ratio(matched_points, detected_points); }
double DetectionMetrics::pointRecall() const { return ratio(matched_points, labelled_points); }
double DetectionMetrics::slotPrecision() const { return ratio(matched_slots, detected_slots); }
double DetectionMetrics::slotRecall() const { return ratio(matched_slots, labelled_slots); }
double DetectionMetrics::meanPointErrorPx() const {
  return matched_points > 0 ? point_error_sum_px / matched_points : 0.0;
}
double DetectionMetrics::meanSlotCornerErrorPx() const {
  return matched_slots > 0 ? slot_corner_error_sum_px / (2.0 * matched_slots) : 0.0;
}

void DetectionMetrics::add(const SlotDetectionResult& detections, const SlotGroundTruth& truth,
                           double tolerance_px) {
  ++images;
  const auto& det_points = detections.marking_points;
  const auto& gt_points = truth.marking_points_px;
  detected_points += static_cast<int>(det_points.size());
  labelled_points += static_cast<int>(gt_points.size());
  const std::vector<double> point_errors = greedyMatch(
      static_cast<int>(det_points.size()), static_cast<int>(gt_points.size()),
      [&](int d, int t) { return (det_points[d].position_px - gt_points[t]).norm(); },
      tolerance_px);
  matched_points += static_cast<int>(point_errors.size());
  for (double e : point_errors) point_error_sum_px += e;

  const auto& det_slots = detections.slots;
  const auto& gt_slots = truth.slot_entrances_px;
  detected_slots += static_cast<int>(det_slots.size());
  labelled_slots += static_cast<int>(gt_slots.size());
  // Cost of a slot pair: the worse of its two entrance corners (either order), so that a
  // match within tolerance has both corners within it; the sum is kept for the mean error.
  auto corner_errors = [&](int d, int t) {
    const Eigen::Vector2d& a = det_slots[d].corners_px[0];
    const Eigen::Vector2d& b = det_slots[d].corners_px[1];
    const double straight_a = (a - gt_slots[t][0]).norm(), straight_b = (b - gt_slots[t][1]).norm();
    const double swapped_a = (a - gt_slots[t][1]).norm(), swapped_b = (b - gt_slots[t][0]).norm();
    if (std::max(straight_a, straight_b) <= std::max(swapped_a, swapped_b))
      return std::make_pair(std::max(straight_a, straight_b), straight_a + straight_b);
    return std::make_pair(std::max(swapped_a, swapped_b), swapped_a + swapped_b);
  };
  // Match on the worst corner, then accumulate the summed corner error of each match.
  std::vector<std::tuple<double, int, int>> pairs;
  for (int d = 0; d < static_cast<int>(det_slots.size()); ++d)
    for (int t = 0; t < static_cast<int>(gt_slots.size()); ++t)
      if (corner_errors(d, t).first <= tolerance_px)
        pairs.emplace_back(corner_errors(d, t).first, d, t);
  std::sort(pairs.begin(), pairs.end());
  std::vector<bool> used_d(det_slots.size(), false), used_t(gt_slots.size(), false);
  for (const auto& [c, d, t] : pairs) {
    if (used_d[d] || used_t[t]) continue;
    used_d[d] = used_t[t] = true;
    ++matched_slots;
    slot_corner_error_sum_px += corner_errors(d, t).second;
  }
}

std::string DetectionMetrics::report() const {
  char buffer[640];
  std::snprintf(buffer, sizeof(buffer),
                "images: %d\n"
                "marking points: labelled %d, detected %d, matched %d -> precision %.3f, "
                "recall %.3f, mean error %.2f px\n"
                "slots (both entrance points matched): labelled %d, detected %d, matched %d -> "
                "precision %.3f, recall %.3f, mean entrance-corner error %.2f px\n",
                images, labelled_points, detected_points, matched_points, pointPrecision(),
                pointRecall(), meanPointErrorPx(), labelled_slots, detected_slots, matched_slots,
                slotPrecision(), slotRecall(), meanSlotCornerErrorPx());
  return buffer;
}

}  // namespace vipsodom::perception
