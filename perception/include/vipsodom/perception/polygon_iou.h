// Intersection-over-union of convex polygons (parking-slot quadrilaterals) on the plane.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "vipsodom/perception/parking_slot.h"

namespace vipsodom::perception {

// Area of a simple polygon (shoelace formula), independent of vertex order (CW/CCW).
double polygonArea(const std::vector<Eigen::Vector2d>& polygon);

// Area of the intersection of the convex hulls of `a` and `b` (cv::intersectConvexConvex).
// Taking hulls first makes the result independent of vertex order and keeps a detector's
// occasionally non-convex or self-intersecting quadrilateral usable. Coordinates are
// re-centred before OpenCV's float arithmetic, so world coordinates far from the origin
// keep ~1e-6 relative accuracy.
double convexIntersectionArea(const std::vector<Eigen::Vector2d>& a,
                              const std::vector<Eigen::Vector2d>& b);

// IoU of the convex hulls of `a` and `b`, in [0, 1]; 0 when either is degenerate.
double convexPolygonIoU(const std::vector<Eigen::Vector2d>& a,
                        const std::vector<Eigen::Vector2d>& b);

// IoU of two slots' quadrilaterals (same frame assumed).
double slotIoU(const MetricSlot& a, const MetricSlot& b);

}  // namespace vipsodom::perception
