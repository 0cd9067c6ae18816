// LOAM feature extraction (frontend/loam_features.h) on a synthetic corner/plane scene: a
// closed box room scanned by the simulated VLP-16 (datasets/sim_lidar.h), noise free. The room's
// edges (where two walls, or a wall and the floor/ceiling, meet) are the only true edges.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "common/lidar_world_testing.h"
#include "vipsodom/datasets/sim_lidar.h"
#include "vipsodom/frontend/loam_features.h"

namespace vipsodom::frontend {
namespace {

using datasets::BoxKind;
using datasets::LidarScan;
using datasets::LidarSimConfig;
using datasets::LidarSimulator;
using datasets::LotWorld;
using datasets::WorldBox;

constexpr double kX = 16.0, kY = 10.0, kH = 3.0;

WorldBox box(double cx, double cy, double hx, double hy) {
  return vipsodom::testing::floorBox(BoxKind::kWall, cx, cy, hx, hy, kH);
}

std::shared_ptr<LotWorld> room() {
  auto world = std::make_shared<LotWorld>();
  world->ceiling_height = kH;
  vipsodom::testing::addEnclosingWalls(*world, kX, kY, kH);
  return world;
}

// Sensor at (5, 4, 1.2), level, standing still.
const Eigen::Isometry3d& sensorPose() {
  static const Eigen::Isometry3d T = [] {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.translation() = Eigen::Vector3d(5.0, 4.0, 1.2);
    return t;
  }();
  return T;
}

LidarScan scanOf(std::shared_ptr<LotWorld> world) {
  return LidarSimulator(
             world, LidarSimConfig{}, Eigen::Isometry3d::Identity(),
             [](double) { return sensorPose(); }, [](double) { return 0.0; }, true)
      .scan(0.0, 1);
}

// Distance of a world point from the nearest of the room's 12 edges.
double distanceToRoomEdge(const Eigen::Vector3d& p) {
  double best = 1e9;
  for (double x : {0.0, kX})
    for (double y : {0.0, kY}) best = std::min(best, std::hypot(p.x() - x, p.y() - y));
  for (double x : {0.0, kX})
    for (double z : {0.0, kH}) best = std::min(best, std::hypot(p.x() - x, p.z() - z));
  for (double y : {0.0, kY})
    for (double z : {0.0, kH}) best = std::min(best, std::hypot(p.y() - y, p.z() - z));
  return best;
}

double distanceToRoomSurface(const Eigen::Vector3d& p) {
  return std::min({std::abs(p.x()), std::abs(p.x() - kX), std::abs(p.y()), std::abs(p.y() - kY),
                   std::abs(p.z()), std::abs(p.z() - kH)});
}

TEST(LoamFeatures, EdgesOnTheRoomsCornersFlatPointsOnItsPlanes) {
  const LoamFeatures f = extractLoamFeatures(scanOf(room()), 16, LoamFeatureOptions{});
  ASSERT_FALSE(f.sharp.empty());
  ASSERT_GT(f.flat.size(), 200u);  // 16 rings × 6 sectors × up to 4
  // The four vertical corners are seen by every ring: each gets sharp points.
  int corners_with_edges = 0;
  for (double x : {0.0, kX}) {
    for (double y : {0.0, kY}) {
      const bool seen = std::any_of(f.sharp.begin(), f.sharp.end(), [&](const LoamPoint& p) {
        const Eigen::Vector3d w = sensorPose() * p.p;
        return std::hypot(w.x() - x, w.y() - y) < 0.3;
      });
      corners_with_edges += seen;
    }
  }
  EXPECT_EQ(corners_with_edges, 4);
  for (const LoamPoint& p : f.sharp) {
    const Eigen::Vector3d w = sensorPose() * p.p;
    // The ±5-point curvature window reaches ~0.25 m along a wall at these ranges.
    EXPECT_LT(distanceToRoomEdge(w), 0.6) << w.transpose();
  }
  // No flat point where a ring crosses a vertical corner. (A ring can run along a horizontal
  // edge entirely on one wall: those points are flat, rightly.)
  int flat_at_corners = 0;
  for (const LoamPoint& p : f.flat) {
    const Eigen::Vector3d w = sensorPose() * p.p;
    EXPECT_LT(distanceToRoomSurface(w), 1e-3);
    for (double x : {0.0, kX})
      for (double y : {0.0, kY}) flat_at_corners += std::hypot(w.x() - x, w.y() - y) < 0.1;
  }
  EXPECT_EQ(flat_at_corners, 0);
  // Less-sharp contains sharp; less-flat is voxel-downsampled (one point per 0.2 m cube).
  EXPECT_GE(f.less_sharp.size(), f.sharp.size());
  EXPECT_GT(f.less_flat.size(), f.flat.size());
}

TEST(LoamFeatures, OcclusionRejectionKeepsShadowBordersOutOfTheEdges) {
  // A pillar 3 m in front of the sensor casts a shadow on the wall behind it: the wall points at
  // the shadow's border are a depth jump, not a corner of the wall.
  auto world = room();
  world->boxes.push_back(box(8.0, 4.0, 0.3, 0.3));
  const LidarScan scan = scanOf(world);
  auto shadowEdges = [&](const LoamFeatures& f) {
    int n = 0;
    for (const LoamPoint& p : f.less_sharp) {
      const Eigen::Vector3d w = sensorPose() * p.p;
      n += std::abs(w.x() - kX) < 0.05 && distanceToRoomEdge(w) > 1.0;  // on the far wall
    }
    return n;
  };
  LoamFeatureOptions without;
  without.reject_occluded = false;
  EXPECT_GT(shadowEdges(extractLoamFeatures(scan, 16, without)), 0);
  EXPECT_EQ(shadowEdges(extractLoamFeatures(scan, 16, LoamFeatureOptions{})), 0);
}

TEST(LoamFeatures, VoxelDownsampleKeepsOneCentroidPerCube) {
  std::vector<LoamPoint> points(3);
  points[0].p = {0.01, 0.01, 0.01};
  points[1].p = {0.09, 0.05, 0.03};
  points[2].p = {0.31, 0.0, 0.0};
  const std::vector<LoamPoint> out = voxelDownsample(points, 0.2);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_TRUE(out[0].p.isApprox(Eigen::Vector3d(0.05, 0.03, 0.02)));
  EXPECT_THROW(voxelDownsample(points, 0.0), std::invalid_argument);
}

TEST(LoamFeatures, OptionsRoundTripAndRejectUnknownKeys) {
  LoamFeatureOptions o;
  o.max_sharp = 3;
  o.reject_parallel_beams = false;
  const LoamFeatureOptions back = LoamFeatureOptions::fromYaml(o.toYaml(), "f");
  EXPECT_EQ(back.max_sharp, 3);
  EXPECT_FALSE(back.reject_parallel_beams);
  EXPECT_THROW(LoamFeatureOptions::fromYaml(YAML::Load("{sektors: 6}"), "f"),
               std::invalid_argument);
}

}  // namespace
}  // namespace vipsodom::frontend
