// Polygon IoU, frame transforms and options of the slot trackers.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>

#include "vipsodom/perception/polygon_iou.h"
#include "vipsodom/perception/slot_tracker.h"

namespace vipsodom::perception {
namespace {

using Poly = std::vector<Eigen::Vector2d>;

Poly rectangle(double x0, double y0, double x1, double y1) {
  return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
}

Poly shifted(Poly p, const Eigen::Vector2d& offset) {
  for (auto& v : p) v += offset;
  return p;
}

TEST(PolygonIoU, HandComputedCases) {
  const Poly unit = rectangle(0, 0, 1, 1);
  EXPECT_NEAR(convexPolygonIoU(unit, unit), 1.0, 1e-6);
  // Half overlap: intersection 0.5, union 1.5.
  EXPECT_NEAR(convexPolygonIoU(unit, rectangle(0.5, 0, 1.5, 1)), 1.0 / 3.0, 1e-6);
  // Quarter overlap of two unit squares shifted diagonally by (0.5, 0.5): 0.25 / 1.75.
  EXPECT_NEAR(convexPolygonIoU(unit, rectangle(0.5, 0.5, 1.5, 1.5)), 1.0 / 7.0, 1e-6);
  // Nested: 1×1 inside 2×2 → 1 / 4.
  EXPECT_NEAR(convexPolygonIoU(rectangle(-1, -1, 1, 1), rectangle(-0.5, -0.5, 0.5, 0.5)), 0.25,
              1e-6);
  // Cross of a 4×1 and a 1×4 bar: intersection 1, union 7.
  EXPECT_NEAR(convexPolygonIoU(rectangle(-2, -0.5, 2, 0.5), rectangle(-0.5, -2, 0.5, 2)), 1.0 / 7.0,
              1e-6);
  // Disjoint and edge-touching squares share no area.
  EXPECT_NEAR(convexPolygonIoU(unit, rectangle(3, 3, 4, 4)), 0.0, 1e-9);
  EXPECT_NEAR(convexPolygonIoU(unit, rectangle(1, 0, 2, 1)), 0.0, 1e-6);
}

TEST(PolygonIoU, RotatedSquareGivesRegularOctagon) {
  // Unit square and the same square turned 45° about its centre intersect in a regular
  // octagon of area 2(√2 − 1); IoU = 2(√2−1) / (2 − 2(√2−1)) = 1/√2.
  const double h = 0.5 * std::sqrt(2.0);
  const Poly square = rectangle(-0.5, -0.5, 0.5, 0.5);
  const Poly diamond = {{h, 0}, {0, h}, {-h, 0}, {0, -h}};
  EXPECT_NEAR(convexIntersectionArea(square, diamond), 2.0 * (std::sqrt(2.0) - 1.0), 1e-6);
  EXPECT_NEAR(convexPolygonIoU(square, diamond), 1.0 / std::sqrt(2.0), 1e-6);
}

TEST(PolygonIoU, IndependentOfOrderAndFarFromOrigin) {
  const Poly a = rectangle(0, 0, 2.5, 5.0);
  const Poly b = rectangle(0.5, 1.0, 3.0, 6.0);  // inter 2 × 4 = 8, union 12.5 + 12.5 − 8
  const double expected = 8.0 / 17.0;
  EXPECT_NEAR(convexPolygonIoU(a, b), expected, 1e-6);
  const Poly b_clockwise(b.rbegin(), b.rend());
  EXPECT_NEAR(convexPolygonIoU(a, b_clockwise), expected, 1e-6);
  // A self-intersecting corner order (bow tie) is read through its convex hull.
  const Poly b_bowtie = {b[0], b[2], b[1], b[3]};
  EXPECT_NEAR(convexPolygonIoU(a, b_bowtie), expected, 1e-6);
  // Kilometres from the origin the re-centring keeps float precision sufficient.
  const Eigen::Vector2d far(3.2e4, -1.7e4);
  EXPECT_NEAR(convexPolygonIoU(shifted(a, far), shifted(b, far)), expected, 1e-5);
  EXPECT_NEAR(polygonArea(a), 12.5, 1e-12);
  EXPECT_NEAR(polygonArea(b_clockwise), 12.5, 1e-12);
}

TEST(PolygonIoU, DegenerateGivesZero) {
  const Poly line = {{0, 0}, {1, 1}, {2, 2}, {3, 3}};
  EXPECT_EQ(convexPolygonIoU(line, rectangle(0, 0, 3, 3)), 0.0);
  EXPECT_EQ(convexPolygonIoU({}, rectangle(0, 0, 3, 3)), 0.0);
}

MetricSlot slotFrom(const Poly& p) {
  MetricSlot s;
  for (int k = 0; k < 4; ++k) s.corners[k] = p[k];
  return s;
}

TEST(SlotGeometry, AlignCornerOrderUndoesMirroring) {
  MetricSlot ref = slotFrom({{0, 0}, {2.5, 0}, {2.5, -5}, {0, -5}});
  MetricSlot mirrored = slotFrom({{2.6, 0.1}, {0.1, 0.1}, {0.1, -4.9}, {2.6, -4.9}});
  mirrored.corner_visible = {{true, false, false, true}};
  const MetricSlot aligned = alignCornerOrder(mirrored, ref);
  EXPECT_TRUE(aligned.corners[0].isApprox(Eigen::Vector2d(0.1, 0.1)));
  EXPECT_TRUE(aligned.corners[1].isApprox(Eigen::Vector2d(2.6, 0.1)));
  EXPECT_TRUE(aligned.corners[2].isApprox(Eigen::Vector2d(2.6, -4.9)));
  EXPECT_TRUE(aligned.corners[3].isApprox(Eigen::Vector2d(0.1, -4.9)));
  EXPECT_EQ(aligned.corner_visible, (std::array<bool, 4>{{false, true, true, false}}));
  const MetricSlot same = alignCornerOrder(ref, ref);
  EXPECT_TRUE(same.corners[1].isApprox(ref.corners[1]));
}

TEST(SlotGeometry, BevToBodyToWorldWithNearestKeyframe) {
  SlotDetection det;
  det.corners_px = {Eigen::Vector2d(100, 200), Eigen::Vector2d(150, 200), Eigen::Vector2d(150, 300),
                    Eigen::Vector2d(100, 300)};
  det.corner_visible = {{true, true, false, false}};
  det.confidence = 0.8;
  // A BEV of 0.02 m/px centred at pixel (288, 288), x forward = −v, y left = −u.
  const BevPixelToBody bev_to_body = [](const Eigen::Vector2d& uv) {
    return Eigen::Vector2d(-(uv.y() - 288.0) * 0.02, -(uv.x() - 288.0) * 0.02);
  };
  const MetricSlot slot_b = slotToBody(det, bev_to_body);
  EXPECT_TRUE(slot_b.corners[0].isApprox(Eigen::Vector2d(1.76, 3.76)));
  EXPECT_EQ(slot_b.corner_visible, det.corner_visible);
  EXPECT_DOUBLE_EQ(slot_b.confidence, 0.8);

  std::vector<StampedPose> keyframes(3);
  for (int i = 0; i < 3; ++i) {
    keyframes[i].t_s = 1.0 * i;
    keyframes[i].T_w_b = Eigen::Translation3d(10.0 * i, 0.0, 0.3) *
                         Eigen::AngleAxisd(M_PI / 2 * i, Eigen::Vector3d::UnitZ());
  }
  EXPECT_DOUBLE_EQ(nearestPose(keyframes, 1.4).t_s, 1.0);
  EXPECT_DOUBLE_EQ(nearestPose(keyframes, 1.6).t_s, 2.0);
  EXPECT_DOUBLE_EQ(nearestPose(keyframes, -5.0).t_s, 0.0);
  // Keyframe 1 at (10, 0) turned 90°: body (x, y) → world (10 − y, x).
  const std::vector<MetricSlot> slots_w = slotsToWorld({slot_b}, keyframes, 1.2);
  ASSERT_EQ(slots_w.size(), 1u);
  EXPECT_TRUE(slots_w[0].corners[0].isApprox(Eigen::Vector2d(10.0 - 3.76, 1.76)));
  // The 2-D overload agrees with the 3-D one.
  const Eigen::Isometry2d T_w_b2 = Eigen::Translation2d(10.0, 0.0) * Eigen::Rotation2Dd(M_PI / 2);
  EXPECT_TRUE(transformSlot(T_w_b2, slot_b).corners[2].isApprox(slots_w[0].corners[2]));
  EXPECT_THROW(nearestPose({}, 0.0), std::invalid_argument);
}

TEST(SlotTrackerOptions, YamlSelectsAssociationAndRejectsUnknown) {
  const SlotTrackerOptions hard = SlotTrackerOptions::fromYaml(
      YAML::Load("{association: hard_match, same_slot_distance_m: 0.4}"), "test");
  EXPECT_EQ(hard.association, SlotAssociation::kHardMatch);
  EXPECT_DOUBLE_EQ(hard.same_slot_distance_m, 0.4);
  EXPECT_EQ(makeSlotAssociator(hard)->name(), "hard_match");
  const SlotTrackerOptions sort =
      SlotTrackerOptions::fromYaml(YAML::Load("{max_age: 7, min_hits: 2}"), "test");
  EXPECT_EQ(makeSlotAssociator(sort)->name(), "sort");
  EXPECT_EQ(sort.max_age, 7);

  try {
    SlotTrackerOptions::fromYaml(YAML::Load("{association: greedy}"), "method.yaml: slots");
    FAIL() << "expected an exception";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("method.yaml: slots"), std::string::npos) << msg;
    EXPECT_NE(msg.find("greedy"), std::string::npos) << msg;
    EXPECT_NE(msg.find("sort, hard_match"), std::string::npos) << msg;
  }
  EXPECT_THROW(SlotTrackerOptions::fromYaml(YAML::Load("{max_agee: 3}"), "t"),
               std::invalid_argument);
  EXPECT_THROW(SlotTrackerOptions::fromYaml(YAML::Load("{max_age: many}"), "t"),
               std::invalid_argument);
  EXPECT_THROW(SlotTrackerOptions::fromYaml(YAML::Load("{min_iou: 1.5}"), "t"),
               std::invalid_argument);
  EXPECT_NE(sort.describe().find("max_age: 7"), std::string::npos);
}

}  // namespace
}  // namespace vipsodom::perception
