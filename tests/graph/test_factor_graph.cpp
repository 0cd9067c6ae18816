#include <gtest/gtest.h>

#include "common/factor_testing.h"
#include "vipsodom/factors/between_factor.h"
#include "vipsodom/factors/prior_factor.h"
#include "vipsodom/graph/factor_graph.h"

namespace vipsodom {
namespace {

using factors::EuclideanPriorFactor;
using factors::Pose3BetweenFactor;
using factors::Pose3PriorFactor;

TEST(FactorGraph, HandlesKeysKindsAndPerKindError) {
  FactorGraph graph;
  Values values;
  values.insert(X(0), Pose3::fromYaw(0.1, {0.5, 0, 0}));
  values.insert(X(1), Pose3::fromYaw(0.2, {1, 0, 0}));
  values.insert(V(0), SpeedBias{});
  const auto prior =
      graph.add(std::make_shared<Pose3PriorFactor>(X(0), Pose3(), NoiseModel::isotropic(6, 0.5)));
  const auto between = graph.add(std::make_shared<Pose3BetweenFactor>(
      X(0), X(1), Pose3::fromYaw(0, {1, 0, 0}), NoiseModel::isotropic(6, 0.1)));
  const auto speed_prior = graph.add(std::make_shared<EuclideanPriorFactor>(
      V(0), "SpeedBias", Eigen::VectorXd::Ones(9), NoiseModel::isotropic(9, 1.0)));
  EXPECT_EQ(graph.size(), 3u);
  EXPECT_EQ(graph.factorsTouching(X(0)), (std::vector<FactorHandle>{prior, between}));
  EXPECT_EQ(graph.factorsTouching(X(1)), (std::vector<FactorHandle>{between}));
  EXPECT_EQ(graph.factorsOfKind("prior"), (std::vector<FactorHandle>{prior, speed_prior}));
  EXPECT_EQ(graph.keys(), (std::set<Key>{X(0), X(1), V(0)}));

  const auto by_kind = graph.errorByKind(values);
  // SpeedBias prior: ½ · 9 · 1² exactly.
  EXPECT_NEAR(by_kind.at("prior") - graph.at(prior)->error(values), 4.5, 1e-12);
  // Prior on x0: ½ (0.5² + 0.1²) / 0.5².
  EXPECT_NEAR(graph.at(prior)->error(values), 0.5 * (0.25 + 0.01) / 0.25, 1e-12);
  EXPECT_NEAR(graph.error(values), by_kind.at("prior") + by_kind.at("between"), 1e-12);

  EXPECT_TRUE(graph.remove(between));
  EXPECT_FALSE(graph.remove(between));
  EXPECT_FALSE(graph.contains(between));
  EXPECT_TRUE(graph.factorsTouching(X(1)).empty());
  EXPECT_THROW(graph.at(between), std::out_of_range);
  const auto again = graph.add(graph.at(prior));
  EXPECT_NE(again, between) << "handles are never reused";
  EXPECT_EQ(graph.handles(), (std::vector<FactorHandle>{prior, speed_prior, again}));
}

TEST(FactorGraph, MissingVariableIsReportedByKey) {
  FactorGraph graph;
  graph.add(
      std::make_shared<Pose3BetweenFactor>(X(0), X(3), Pose3(), NoiseModel::isotropic(6, 1.0)));
  Values values;
  values.insert(X(0), Pose3());
  try {
    graph.error(values);
    FAIL();
  } catch (const ValuesError& e) {
    EXPECT_NE(std::string(e.what()).find("x3"), std::string::npos) << e.what();
  }
}

TEST(NoiseModel, WhiteningMatchesTheCovariance) {
  Eigen::Matrix3d covariance;
  covariance << 4, 1, 0, 1, 2, 0.5, 0, 0.5, 1;
  const NoiseModel noise = NoiseModel::fromCovariance(covariance);
  EXPECT_LT((noise.information() - covariance.inverse()).norm(), 1e-12);
  const Eigen::Vector3d r(1, -2, 3);
  EXPECT_NEAR(noise.whiten(r).squaredNorm(), r.dot(covariance.inverse() * r), 1e-12);
  EXPECT_NEAR(NoiseModel::diagonal(Eigen::Vector2d(2, 4)).whiten(Eigen::Vector2d(2, 4)).norm(),
              std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(NoiseModel::isotropic(2, 2.0).scaled(4.0).sqrtInformation()(0, 0), 1.0, 1e-12);
  EXPECT_THROW(NoiseModel::fromCovariance(-covariance), std::invalid_argument);
  EXPECT_THROW(NoiseModel::isotropic(3, 0.0), std::invalid_argument);
}

TEST(PriorAndBetween, AnalyticJacobiansMatchNumerical) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    Values values;
    values.insert(X(0), testing::randomPose(rng));
    values.insert(X(1), testing::randomPose(rng));
    Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity() * 0.04;
    covariance(0, 1) = covariance(1, 0) = 0.01;
    const NoiseModel noise = NoiseModel::fromCovariance(covariance);
    const Pose3PriorFactor prior(X(0), testing::randomPose(rng), noise);
    const Pose3BetweenFactor between(X(0), X(1), testing::randomPose(rng), noise);
    EXPECT_CORRECT_FACTOR_JACOBIANS(prior, values, 1e-5);
    EXPECT_CORRECT_FACTOR_JACOBIANS(between, values, 1e-5);
  }
}

}  // namespace
}  // namespace vipsodom
