#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <set>

#include "vipsodom/perception/bev_corner_features.h"

namespace vipsodom::perception {
namespace {

// The real front fisheye (hw.prototxt) in the vehicle frame (origin on the ground under the
// rear axle); BEV centred on the car.
struct FrontCameraSetup {
  KannalaBrandtCamera camera{1920,
                             1080,
                             470.145721,
                             470.931427,
                             949.934387,
                             542.910217,
                             {0.0637737662, -0.0107594291, 0.00140405376, -0.000608808594}};
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();
  BevGeometry bev;
  FrontCameraSetup() {
    T_b_c.linear() = Eigen::Quaterniond(-0.36211431, 0.618382394, -0.605988503, 0.345332325)
                         .normalized()
                         .toRotationMatrix();
    T_b_c.translation() << 3.90823197, 0.0178015232, 0.501123488;
    BevGeometryConfig config;
    config.center_b = Eigen::Vector2d(1.464, 0.0);
    bev = BevGeometry(config);
  }
};

TEST(SlotCornerFeatureId, StableDistinctAndInvertible) {
  std::set<std::uint64_t> ids;
  for (std::uint64_t slot : {0ull, 1ull, 2ull, 77ull, (1ull << 60) - 1}) {
    for (int corner = 0; corner < 4; ++corner) {
      const std::uint64_t id = slotCornerFeatureId(slot, corner);
      EXPECT_EQ(id, slotCornerFeatureId(slot, corner));  // stable
      EXPECT_TRUE(isSlotCornerFeatureId(id));
      EXPECT_GE(id, kSlotCornerFeatureIdBit);
      const auto ref = decodeSlotCornerFeatureId(id);
      ASSERT_TRUE(ref);
      EXPECT_EQ(ref->slot_id, slot);
      EXPECT_EQ(ref->corner_index, corner);
      ids.insert(id);
    }
  }
  EXPECT_EQ(ids.size(), 20u);
  // Ordinary front-end ids are not slot corners.
  EXPECT_FALSE(isSlotCornerFeatureId(0));
  EXPECT_FALSE(isSlotCornerFeatureId(123456));
  EXPECT_FALSE(decodeSlotCornerFeatureId(kSlotCornerFeatureIdBit - 1));
  EXPECT_THROW(slotCornerFeatureId(1, 4), std::invalid_argument);
  EXPECT_THROW(slotCornerFeatureId(1, -1), std::invalid_argument);
  EXPECT_THROW(slotCornerFeatureId(1ull << 60, 0), std::invalid_argument);
}

TEST(ProjectBevCornerToCamera, GroundPointAheadLandsWhereTheCameraSeesIt) {
  const FrontCameraSetup s;
  // 2.5 m ahead of the bumper, 1 m to the left.
  const Eigen::Vector2d xy_b(6.4, 1.0);
  const Eigen::Vector2d uv_bev = s.bev.bodyToPixel(xy_b);
  ASSERT_TRUE(s.bev.contains(uv_bev));
  const auto feature = projectBevCornerToCamera(uv_bev, s.bev, s.camera, s.T_b_c, 42, 1);
  ASSERT_TRUE(feature);
  EXPECT_EQ(feature->feature_id, slotCornerFeatureId(42, 1));
  EXPECT_LT((feature->p_b - Eigen::Vector3d(6.4, 1.0, 0.0)).norm(), 1e-9);
  // Independent check: project the ground point directly.
  Eigen::Vector2d expected;
  ASSERT_TRUE(s.camera.project(s.T_b_c.inverse() * Eigen::Vector3d(6.4, 1.0, 0.0), &expected));
  EXPECT_LT((feature->uv - expected).norm(), 1e-9);
  // The camera is pitched 30° down: ground 2.5 m ahead (11° below the horizon) appears
  // above the principal point, and left of it since it is on the left.
  EXPECT_LT(feature->uv.x(), s.camera.cx() - 100.0);
  EXPECT_LT(feature->uv.y(), s.camera.cy());
  // Ground 0.4 m ahead of the camera (51° below the horizon) appears below it.
  const auto near =
      projectBevCornerToCamera(s.bev.bodyToPixel({4.3, 0.0}), s.bev, s.camera, s.T_b_c, 42, 2);
  ASSERT_TRUE(near);
  EXPECT_GT(near->uv.y(), s.camera.cy() + 100.0);
  // The bearing is the unprojection of the pixel.
  Eigen::Vector3d f;
  ASSERT_TRUE(s.camera.unproject(feature->uv, &f));
  EXPECT_LT((f - feature->bearing_c).norm(), 1e-9);
}

TEST(ProjectBevCornerToCamera, VisibilityCheck) {
  const FrontCameraSetup s;
  auto project = [&](const Eigen::Vector2d& xy_b, const CornerVisibility& vis) {
    return projectBevCornerToCamera(s.bev.bodyToPixel(xy_b), s.bev, s.camera, s.T_b_c, 3, 0, vis);
  };
  const CornerVisibility defaults;
  EXPECT_TRUE(project({5.5, -1.5}, defaults));
  // Behind the rear axle: behind the front camera.
  EXPECT_FALSE(project({-0.5, 0.0}, defaults));
  // Beside the car, level with the camera: ~90° off-axis, beyond the 85° default.
  EXPECT_FALSE(project({3.5, 4.0}, defaults));
  CornerVisibility wide = defaults;
  wide.max_incidence_deg = 100.0;
  wide.image_margin_px = 0.0;
  const auto side = project({3.5, 4.0}, wide);
  EXPECT_TRUE(side);
  // A large margin rejects what lies near the image border.
  if (side) {
    CornerVisibility strict = wide;
    const double border =
        std::min({side->uv.x(), side->uv.y(), 1919.0 - side->uv.x(), 1079.0 - side->uv.y()});
    strict.image_margin_px = border + 1.0;
    EXPECT_FALSE(project({3.5, 4.0}, strict));
  }
  // Directly under the camera: too close (0.5 m) with min_depth 0.6.
  CornerVisibility near = wide;
  near.min_depth_m = 0.6;
  EXPECT_FALSE(project({3.908, 0.018}, near));
}

}  // namespace
}  // namespace vipsodom::perception
