#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <random>

#include "vipsodom/perception/bev_geometry.h"

namespace vipsodom::perception {
namespace {

TEST(BevGeometry, DefaultsAreThePapersBev) {
  const BevGeometry bev;
  EXPECT_EQ(bev.width(), 576);
  EXPECT_EQ(bev.height(), 576);
  EXPECT_DOUBLE_EQ(bev.metresPerPixel(), 11.32 / 576.0);
  EXPECT_DOUBLE_EQ(bev.centerPixel().x(), 287.5);
  EXPECT_DOUBLE_EQ(bev.centerPixel().y(), 287.5);
}

TEST(BevGeometry, AxisConventionForwardIsUpRightIsRight) {
  BevGeometryConfig config;
  config.center_b = Eigen::Vector2d(1.5, -0.25);
  const BevGeometry bev(config);
  const double m = bev.metresPerPixel();
  const Eigen::Vector2d c = bev.centerPixel();
  // The configured centre is the image centre.
  EXPECT_LT((bev.bodyToPixel(config.center_b) - c).norm(), 1e-12);
  // One metre forward (+x) is 1/m pixels up (−v).
  const Eigen::Vector2d forward = bev.bodyToPixel(config.center_b + Eigen::Vector2d(1.0, 0.0));
  EXPECT_NEAR(forward.x(), c.x(), 1e-9);
  EXPECT_NEAR(forward.y(), c.y() - 1.0 / m, 1e-9);
  // One metre to the left (+y) is 1/m pixels to the left (−u).
  const Eigen::Vector2d left = bev.bodyToPixel(config.center_b + Eigen::Vector2d(0.0, 1.0));
  EXPECT_NEAR(left.x(), c.x() - 1.0 / m, 1e-9);
  EXPECT_NEAR(left.y(), c.y(), 1e-9);
  // The image corner pixel (−0.5, −0.5) is the front-left corner of the covered square.
  const Eigen::Vector2d front_left = bev.pixelToBody(Eigen::Vector2d(-0.5, -0.5));
  EXPECT_NEAR(front_left.x(), 1.5 + 11.32 / 2, 1e-9);
  EXPECT_NEAR(front_left.y(), -0.25 + 11.32 / 2, 1e-9);
}

TEST(BevGeometry, BothDirectionsAndHomogeneousMatricesAgree) {
  BevGeometryConfig config;
  config.width_px = 600;
  config.height_px = 400;
  config.extent_m = 10.0;
  config.center_b = Eigen::Vector2d(-0.7, 2.1);
  config.ground_z_b = -0.35;
  const BevGeometry bev(config);
  EXPECT_DOUBLE_EQ(bev.metresPerPixel(), 10.0 / 600.0);
  const Eigen::Matrix3d H_b_v = bev.bodyFromPixel();
  const Eigen::Matrix3d H_v_b = bev.pixelFromBody();
  EXPECT_LT((H_b_v * H_v_b - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u_dist(-0.5, 599.5), v_dist(-0.5, 399.5);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector2d uv(u_dist(rng), v_dist(rng));
    EXPECT_TRUE(bev.contains(uv));
    const Eigen::Vector2d xy = bev.pixelToBody(uv);
    EXPECT_LT((bev.bodyToPixel(xy) - uv).norm(), 1e-9);
    EXPECT_LT(((H_b_v * uv.homogeneous()).head<2>() - xy).norm(), 1e-9);
    EXPECT_LT(((H_v_b * xy.homogeneous()).head<2>() - uv).norm(), 1e-9);
    const Eigen::Vector3d p_b = bev.pixelToGroundPoint(uv);
    EXPECT_DOUBLE_EQ(p_b.z(), -0.35);
    EXPECT_LT((p_b.head<2>() - xy).norm(), 1e-15);
  }
  // Distances are preserved up to the scale: 100 px along u are 100 m/px·px.
  const Eigen::Vector2d a = bev.pixelToBody({100.0, 50.0}), b = bev.pixelToBody({200.0, 50.0});
  EXPECT_NEAR((a - b).norm(), 100.0 * 10.0 / 600.0, 1e-12);
  EXPECT_FALSE(bev.contains({599.5, 10.0}));
  EXPECT_FALSE(bev.contains({10.0, -0.6}));
}

TEST(BevGeometry, FromYamlReadsKeysAndRejectsBadInput) {
  const BevGeometry bev = BevGeometry::fromYaml(
      YAML::Load("{width: 600, metres_per_pixel: 0.02, center_b: [1.4, 0.0], ground_z_b: -0.3}"));
  EXPECT_EQ(bev.width(), 600);
  EXPECT_EQ(bev.height(), 600);
  EXPECT_DOUBLE_EQ(bev.metresPerPixel(), 0.02);
  EXPECT_DOUBLE_EQ(bev.centerBody().x(), 1.4);
  EXPECT_DOUBLE_EQ(bev.groundHeight(), -0.3);
  const BevGeometry with_extent = BevGeometry::fromYaml(YAML::Load("{extent_m: 10}"));
  EXPECT_EQ(with_extent.width(), 576);
  EXPECT_DOUBLE_EQ(with_extent.metresPerPixel(), 10.0 / 576);

  auto expectMessage = [](const char* yaml, const char* needle) {
    try {
      BevGeometry::fromYaml(YAML::Load(yaml), "calib.yaml: bev");
      ADD_FAILURE() << "accepted " << yaml;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("calib.yaml: bev"), std::string::npos) << e.what();
    }
  };
  expectMessage("{widht: 600}", "widht");
  expectMessage("{extent_m: 10, metres_per_pixel: 0.02}", "not both");
  expectMessage("{center_b: [1, 2, 3]}", "center_b");
  expectMessage("{extent_m: -1}", "extent_m");
  expectMessage("{width: abc}", "bev");
}

}  // namespace
}  // namespace vipsodom::perception
