// PositionYawPriorFactor (factors/prior_factor.h): the 4-DoF gauge on one pose.
#include <gtest/gtest.h>

#include <random>

#include "common/factor_testing.h"
#include "vipsodom/factors/prior_factor.h"

namespace vipsodom::factors {
namespace {

Eigen::Vector4d residualAt(const PositionYawPriorFactor& factor, const Pose3& pose) {
  Values values;
  values.insert(X(0), pose);
  Eigen::VectorXd r;
  std::vector<Eigen::MatrixXd> J;
  factor.linearize(values, &r, &J);
  return r;  // unit sigmas: whitened = unwhitened
}

TEST(PositionYawPrior, JacobiansMatchNumerical) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose3 prior = testing::randomPose(rng);
    const Pose3 x = testing::randomPose(rng);
    const PositionYawPriorFactor factor(X(0), prior, NoiseModel::isotropic(4, 0.01));
    Values values;
    values.insert(X(0), x);
    EXPECT_CORRECT_FACTOR_JACOBIANS(factor, values, 1e-6);
  }
}

// Roll and pitch (rotations about horizontal world axes) are free; yaw and position are held.
TEST(PositionYawPrior, HoldsYawAndPositionOnly) {
  std::mt19937 rng(3);
  const Pose3 prior = testing::randomPose(rng);
  const PositionYawPriorFactor factor(X(0), prior, NoiseModel::isotropic(4, 1.0));
  auto rotated = [&](const Eigen::Vector3d& axis_w, double angle) {
    Pose3 pose = prior;
    pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis_w)) * prior.rotation;
    return pose;
  };
  EXPECT_LT(residualAt(factor, rotated(Eigen::Vector3d::UnitX(), 0.2)).norm(), 1e-12);
  EXPECT_LT(residualAt(factor, rotated(Eigen::Vector3d(1, 1, 0).normalized(), -0.3)).norm(), 1e-12);
  const Eigen::Vector4d yawed = residualAt(factor, rotated(Eigen::Vector3d::UnitZ(), 0.05));
  EXPECT_NEAR(yawed(3), 0.05, 1e-9);
  EXPECT_LT(yawed.head<3>().norm(), 1e-12);
  Pose3 moved = prior;
  moved.translation += Eigen::Vector3d(0.1, -0.2, 0.3);
  EXPECT_TRUE(residualAt(factor, moved).head<3>().isApprox(Eigen::Vector3d(0.1, -0.2, 0.3)));
  EXPECT_THROW(PositionYawPriorFactor(X(0), prior, NoiseModel::isotropic(6, 1.0)),
               std::invalid_argument);
}

}  // namespace
}  // namespace vipsodom::factors
