#include "vipsodom/perception/polygon_iou.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace vipsodom::perception {
namespace {

std::vector<cv::Point2f> convexHullAround(const std::vector<Eigen::Vector2d>& polygon,
                                          const Eigen::Vector2d& origin) {
  std::vector<cv::Point2f> points;
  points.reserve(polygon.size());
  for (const Eigen::Vector2d& p : polygon) {
    const Eigen::Vector2d local = p - origin;
    points.emplace_back(static_cast<float>(local.x()), static_cast<float>(local.y()));
  }
  std::vector<cv::Point2f> hull;
  if (points.size() >= 3) cv::convexHull(points, hull, /*clockwise=*/false);
  return hull;
}

double hullArea(const std::vector<cv::Point2f>& hull) {
  return hull.size() >= 3 ? std::abs(cv::contourArea(hull)) : 0.0;
}

Eigen::Vector2d meanPoint(const std::vector<Eigen::Vector2d>& a,
                          const std::vector<Eigen::Vector2d>& b) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (const auto& p : a) sum += p;
  for (const auto& p : b) sum += p;
  const size_t n = a.size() + b.size();
  return n > 0 ? Eigen::Vector2d(sum / static_cast<double>(n)) : sum;
}

double intersectionOfHulls(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b) {
  if (a.size() < 3 || b.size() < 3) return 0.0;
  std::vector<cv::Point2f> overlap;
  const float area = cv::intersectConvexConvex(a, b, overlap, /*handleNested=*/true);
  return area > 0.0f ? static_cast<double>(area) : 0.0;
}

// Disjoint axis-aligned bounding boxes mean no overlap: the common case in a cost matrix
// (most track/detection pairs are far apart) skips the hull computations.
bool boundingBoxesDisjoint(const std::vector<Eigen::Vector2d>& a,
                           const std::vector<Eigen::Vector2d>& b) {
  if (a.empty() || b.empty()) return true;
  Eigen::Vector2d a_min = a[0], a_max = a[0], b_min = b[0], b_max = b[0];
  for (const auto& p : a) {
    a_min = a_min.cwiseMin(p);
    a_max = a_max.cwiseMax(p);
  }
  for (const auto& p : b) {
    b_min = b_min.cwiseMin(p);
    b_max = b_max.cwiseMax(p);
  }
  return (a_max.array() <= b_min.array()).any() || (b_max.array() <= a_min.array()).any();
}

std::vector<Eigen::Vector2d> cornersOf(const MetricSlot& slot) {
  return {slot.corners.begin(), slot.corners.end()};
}

}  // namespace

double polygonArea(const std::vector<Eigen::Vector2d>& polygon) {
  double twice_area = 0.0;
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Eigen::Vector2d& p = polygon[i];
    const Eigen::Vector2d& q = polygon[(i + 1) % polygon.size()];
    twice_area += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * std::abs(twice_area);
}

double convexIntersectionArea(const std::vector<Eigen::Vector2d>& a,
                              const std::vector<Eigen::Vector2d>& b) {
  if (boundingBoxesDisjoint(a, b)) return 0.0;
  const Eigen::Vector2d origin = meanPoint(a, b);
  return intersectionOfHulls(convexHullAround(a, origin), convexHullAround(b, origin));
}

double convexPolygonIoU(const std::vector<Eigen::Vector2d>& a,
                        const std::vector<Eigen::Vector2d>& b) {
  if (boundingBoxesDisjoint(a, b)) return 0.0;
  const Eigen::Vector2d origin = meanPoint(a, b);
  const std::vector<cv::Point2f> hull_a = convexHullAround(a, origin);
  const std::vector<cv::Point2f> hull_b = convexHullAround(b, origin);
  const double area_a = hullArea(hull_a);
  const double area_b = hullArea(hull_b);
  if (area_a <= 0.0 || area_b <= 0.0) return 0.0;
  const double inter = std::min({intersectionOfHulls(hull_a, hull_b), area_a, area_b});
  const double uni = area_a + area_b - inter;
  return uni > 0.0 ? std::clamp(inter / uni, 0.0, 1.0) : 0.0;
}

double slotIoU(const MetricSlot& a, const MetricSlot& b) {
  return convexPolygonIoU(cornersOf(a), cornersOf(b));
}

}  // namespace vipsodom::perception
