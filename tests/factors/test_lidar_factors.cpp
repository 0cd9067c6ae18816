// lidar_edge / lidar_plane (factors/lidar_factors.h): residuals are the point's distance from its
// line / plane, analytic Jacobians match numerical ones, and the registry builds them from YAML.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <random>

#include "common/factor_testing.h"
#include "vipsodom/factors/builtin_factors.h"
#include "vipsodom/factors/lidar_factors.h"
#include "vipsodom/graph/factor_registry.h"
#include "vipsodom/graph/key.h"

namespace vipsodom::factors {
namespace {

Eigen::Vector3d randomVector(std::mt19937& rng, double extent) {
  std::uniform_real_distribution<double> u(-extent, extent);
  return {u(rng), u(rng), u(rng)};
}

TEST(LidarFactors, EdgeResidualIsTheDistanceFromTheLine) {
  std::mt19937 rng(4);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose3 T = testing::randomPose(rng, 5.0);
    const Eigen::Vector3d p_s = randomVector(rng, 10.0), a = randomVector(rng, 10.0),
                          b = randomVector(rng, 10.0);
    LidarEdgeFactor factor(X(0), p_s, a, b, NoiseModel::unit(3));
    Values values;
    values.insert(X(0), T);
    const Eigen::Vector3d p = T * p_s;
    const Eigen::Vector3d u = (b - a).normalized();
    const double distance = ((p - a) - (p - a).dot(u) * u).norm();
    EXPECT_NEAR(factor.unwhitenedError(values).norm(), distance, 1e-9);
    EXPECT_CORRECT_FACTOR_JACOBIANS(factor, values, 1e-6);
  }
}

TEST(LidarFactors, PlaneResidualIsTheSignedDistance) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose3 T = testing::randomPose(rng, 5.0);
    const Eigen::Vector3d p_s = randomVector(rng, 10.0), n = randomVector(rng, 1.0);
    const double d = 2.5;
    LidarPlaneFactor factor(X(0), p_s, 3.0 * n, 3.0 * d, NoiseModel::isotropic(1, 0.05),
                            RobustLoss::huber(2.0));
    Values values;
    values.insert(X(0), T);
    EXPECT_NEAR(factor.unwhitenedError(values)[0], n.normalized().dot(T * p_s) + d / n.norm(),
                1e-9);
    EXPECT_CORRECT_FACTOR_JACOBIANS(factor, values, 1e-6);
  }
}

TEST(LidarFactors, BadGeometryIsRejected) {
  const Eigen::Vector3d p(1, 2, 3);
  EXPECT_THROW(LidarEdgeFactor(X(0), p, p, p, NoiseModel::unit(3)), std::invalid_argument);
  EXPECT_THROW(LidarEdgeFactor(X(0), p, p, 2 * p, NoiseModel::unit(1)), std::invalid_argument);
  EXPECT_THROW(LidarPlaneFactor(X(0), p, Eigen::Vector3d::Zero(), 1.0, NoiseModel::unit(1)),
               std::invalid_argument);
}

TEST(LidarFactors, RegistryBuildsBothKindsFromYaml) {
  registerBuiltinFactors();
  const auto edge = FactorRegistry::global().create(
      "lidar_edge", YAML::Load("{keys: [x0], point: [1, 0, 0], line_a: [0, 0, 0], line_b: [0, 0, "
                               "1], noise: {sigma: 0.1}, loss: {type: huber, scale: 1}}"));
  EXPECT_EQ(edge->kind(), "lidar_edge");
  EXPECT_EQ(edge->residualDimension(), 3);
  const auto plane = FactorRegistry::global().create(
      "lidar_plane",
      YAML::Load("{keys: [x0], point: [1, 0, 0], normal: [0, 0, 1], offset: -1, noise: {sigma: "
                 "0.1}}"));
  Values values;
  values.insert(X(0), Pose3());
  EXPECT_NEAR(plane->unwhitenedError(values)[0], -1.0, 1e-12);
  EXPECT_THROW(FactorRegistry::global().create("lidar_plane", YAML::Load("{keys: [x0], pont: 1}")),
               std::invalid_argument);
}

}  // namespace
}  // namespace vipsodom::factors
