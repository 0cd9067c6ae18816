// Unit tests of the parking-slot registration factors and the paper's α reweighting.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <numeric>
#include <random>

#include "common/factor_testing.h"
#include "vipsodom/factors/builtin_factors.h"
#include "vipsodom/factors/ps_registration_factor.h"
#include "vipsodom/factors/slot_weighting.h"
#include "vipsodom/graph/factor_registry.h"
#include "vipsodom/graph/so3.h"

namespace vipsodom::factors {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

// ---- α -------------------------------------------------------------------------------------

TEST(SlotAlpha, MatchesHandComputedValues) {
  // d = (0, 1): α = 2·(1, e⁻¹)/(1 + e⁻¹) = (2e/(e+1), 2/(e+1)).
  auto a = alpha({0.0, 250.0}, 250.0);
  ASSERT_EQ(a.size(), 2u);
  EXPECT_NEAR(a[0], 2.0 * M_E / (M_E + 1.0), 1e-12);
  EXPECT_NEAR(a[0], 1.4621171572600098, 1e-12);
  EXPECT_NEAR(a[1], 0.5378828427399902, 1e-12);
  // d = (0, 0.5, 1): weights 1, e^-0.5, e^-1 normalized to sum 3.
  a = alpha({0.0, 100.0, 200.0}, 200.0);
  ASSERT_EQ(a.size(), 3u);
  EXPECT_NEAR(a[0], 1.5194411731669621, 1e-12);
  EXPECT_NEAR(a[1], 0.9215876571554952, 1e-12);
  EXPECT_NEAR(a[2], 0.5589711696775428, 1e-12);
  // Order is kept and equal distances get equal weights.
  a = alpha({50.0, 150.0, 50.0, 300.0}, 200.0);
  EXPECT_NEAR(a[0], 1.382630824973891, 1e-12);
  EXPECT_NEAR(a[1], 0.8386079864104367, 1e-12);
  EXPECT_NEAR(a[2], a[0], 1e-15);
  EXPECT_NEAR(a[3], 0.39613036364178167, 1e-12);
}

TEST(SlotAlpha, NormalizedToTheNumberOfSlotsOfTheKeyframe) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> uniform(0.0, 400.0);
  for (int n = 1; n <= 8; ++n) {
    std::vector<double> d(n);
    for (double& x : d) x = uniform(rng);
    const auto a = alpha(d, 200.0);
    EXPECT_NEAR(std::accumulate(a.begin(), a.end(), 0.0), static_cast<double>(n), 1e-12);
  }
  // One slot: α = N · e^-d / e^-d = 1 wherever it is.
  EXPECT_DOUBLE_EQ(alpha({370.0}, 200.0)[0], 1.0);
  // All at the same distance: all 1.
  for (double w : alpha({80.0, 80.0, 80.0}, 200.0)) EXPECT_NEAR(w, 1.0, 1e-15);
  // Only the ratio d / half size matters; huge distances do not underflow.
  const auto small = alpha({10.0, 30.0}, 20.0);
  const auto large = alpha({1e4, 3e4}, 2e4);
  EXPECT_NEAR(small[0], large[0], 1e-12);
  const auto far = alpha({1e5, 1e5 + 200.0}, 200.0);
  EXPECT_NEAR(far[0], 2.0 * M_E / (M_E + 1.0), 1e-9);
  EXPECT_TRUE(alpha({}, 200.0).empty());
}

TEST(SlotAlpha, WeightsFromCentresAndReweightSwitch) {
  const Vector2d bev_centre(320.0, 320.0);
  const std::vector<Vector2d> centres = {Vector2d(320.0, 320.0),
                                         Vector2d(320.0 + 192.0, 320.0 + 256.0)};
  // Second slot at 320 px = one half size from the centre.
  const auto weighted = slotObservationWeights(centres, bev_centre, 320.0, true);
  EXPECT_NEAR(weighted[0], 1.4621171572600098, 1e-12);
  EXPECT_NEAR(weighted[1], 0.5378828427399902, 1e-12);
  for (double w : slotObservationWeights(centres, bev_centre, 320.0, false)) EXPECT_EQ(w, 1.0);
}

TEST(SlotAlpha, RejectsBadInput) {
  EXPECT_THROW(alpha({1.0}, 0.0), std::invalid_argument);
  EXPECT_THROW(alpha({1.0}, -5.0), std::invalid_argument);
  EXPECT_THROW(alpha({-1.0}, 100.0), std::invalid_argument);
  EXPECT_THROW(alpha({std::nan("")}, 100.0), std::invalid_argument);
}

// ---- centre factor -------------------------------------------------------------------------

Pose3 randomVehiclePose(std::mt19937& rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  Pose3 T_w_b =
      Pose3::fromYaw(3.0 * gauss(rng), Vector3d(5 * gauss(rng), 5 * gauss(rng), 0.2 * gauss(rng)));
  T_w_b.rotation = T_w_b.rotation * so3::exp(Vector3d(0.05 * gauss(rng), 0.05 * gauss(rng), 0));
  return T_w_b;
}

TEST(PsRegistrationFactor, ResidualIsWorldOffsetOfTheObservedCentre) {
  std::mt19937 rng(1);
  const Pose3 T_w_b = randomVehiclePose(rng);
  const Vector3d centre_b(3.2, -2.5, -0.4);
  Values values;
  values.insert(X(0), T_w_b);
  values.insert(S(0), Point3(T_w_b * centre_b));
  PsRegistrationConfig config;
  PsRegistrationFactor factor(X(0), S(0), centre_b, config.centreNoise(1.0), config.loss);
  EXPECT_LT(factor.unwhitenedError(values).norm(), 1e-12);
  const Vector3d shift(0.03, -0.04, 0.01);
  values.update(S(0), Point3(T_w_b * centre_b + shift));
  EXPECT_LT((factor.unwhitenedError(values) + shift).norm(), 1e-12);
  EXPECT_NEAR(factor.whitenedError(values).norm(), shift.norm() / config.sigma, 1e-12);
}

TEST(PsRegistrationFactor, AlphaScalesTheQuadraticCost) {
  std::mt19937 rng(2);
  const Pose3 T_w_b = randomVehiclePose(rng);
  const Vector3d centre_b(2.0, 1.0, -0.4);
  Values values;
  values.insert(X(0), T_w_b);
  values.insert(S(0), Point3(T_w_b * centre_b + Vector3d(0.05, 0.02, 0.0)));
  PsRegistrationConfig config;
  PsRegistrationFactor unit(X(0), S(0), centre_b, config.centreNoise(1.0), RobustLoss::none());
  PsRegistrationFactor heavy(X(0), S(0), centre_b, config.centreNoise(1.46), RobustLoss::none());
  EXPECT_NEAR(heavy.error(values), 1.46 * unit.error(values), 1e-12);
  // With Cauchy the cost is ρ(α eᵀΣ⁻¹e): ½ log(1 + α s).
  PsRegistrationFactor robust(X(0), S(0), centre_b, config.centreNoise(0.5), config.loss);
  const double s = 2.0 * unit.error(values);
  EXPECT_NEAR(robust.error(values), 0.5 * std::log1p(0.5 * s), 1e-12);
}

TEST(PsRegistrationFactor, Jacobians) {
  std::mt19937 rng(3);
  std::normal_distribution<double> gauss(0.0, 1.0);
  PsRegistrationConfig config;
  config.sigma_z = 0.3;
  for (int trial = 0; trial < 20; ++trial) {
    Values values;
    values.insert(X(3), randomVehiclePose(rng));
    values.insert(S(7), Point3(5 * gauss(rng), 5 * gauss(rng), gauss(rng)));
    const Vector3d centre_b(4 * gauss(rng), 4 * gauss(rng), -0.4);
    PsRegistrationFactor factor(X(3), S(7), centre_b, config.centreNoise(0.7), config.loss);
    SCOPED_TRACE("trial " + std::to_string(trial));
    testing::expectCorrectJacobians(factor, values, 1e-6);
  }
}

// ---- corner factor -------------------------------------------------------------------------

// A 2.5 m × 5.3 m slot whose entrance faces the vehicle's left side.
std::array<Vector2d, 4> slotCornersInWorld(const Vector3d& slot_pose) {
  const std::array<Vector2d, 4> shape = {Vector2d(-1.25, -2.65), Vector2d(1.25, -2.65),
                                         Vector2d(1.25, 2.65), Vector2d(-1.25, 2.65)};
  std::array<Vector2d, 4> corners;
  const Eigen::Matrix2d R = Eigen::Rotation2Dd(slot_pose.z()).toRotationMatrix();
  for (int c = 0; c < 4; ++c) corners[c] = slot_pose.head<2>() + R * shape[c];
  return corners;
}

std::array<Vector3d, 4> cornersInBody(const Pose3& T_w_b, const std::array<Vector2d, 4>& world,
                                      double ground_z) {
  std::array<Vector3d, 4> body;
  for (int c = 0; c < 4; ++c)
    body[c] = T_w_b.inverse() * Vector3d(world[c].x(), world[c].y(), ground_z);
  return body;
}

TEST(PsCornerRegistration, SlotFrameFromCornersRoundTrip) {
  const Vector3d slot_pose(4.0, -3.0, 0.7);
  std::array<Vector2d, 4> shape;
  const Vector3d recovered = slotFrameFromCorners(slotCornersInWorld(slot_pose), &shape);
  EXPECT_NEAR((recovered - slot_pose).norm(), 0.0, 1e-12);
  EXPECT_NEAR((shape[0] - Vector2d(-1.25, -2.65)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((shape[2] - Vector2d(1.25, 2.65)).norm(), 0.0, 1e-12);
  std::array<Vector2d, 4> degenerate = {Vector2d(1, 1), Vector2d(1, 1), Vector2d(2, 2),
                                        Vector2d(0, 2)};
  EXPECT_THROW(slotFrameFromCorners(degenerate, nullptr), std::invalid_argument);
}

TEST(PsCornerRegistration, ZeroAtTruthAndSensitiveToYaw) {
  std::mt19937 rng(5);
  const Pose3 T_w_b = randomVehiclePose(rng);
  const Vector3d slot_pose(T_w_b.translation.x() + 2.0, T_w_b.translation.y() - 3.0, 1.1);
  const auto world = slotCornersInWorld(slot_pose);
  std::array<Vector2d, 4> shape;
  slotFrameFromCorners(world, &shape);
  const double ground_z = T_w_b.translation.z() - 0.4;
  PsRegistrationConfig config;
  PsCornerRegistrationFactor factor(X(0), S(0), cornersInBody(T_w_b, world, ground_z), shape,
                                    config.cornerNoise(1.0), config.loss);
  Values values;
  values.insert(X(0), T_w_b);
  values.insert(S(0), Point3(slot_pose));
  EXPECT_EQ(factor.residualDimension(), 8);
  EXPECT_LT(factor.unwhitenedError(values).norm(), 1e-12);
  // A yaw error δ moves each corner (all at radius |s| from the centre) by the chord
  // 2|s| sin(δ/2); the 8-D residual has norm √4 times that.
  const double delta = 0.05;
  values.update(S(0), Point3(slot_pose + Vector3d(0, 0, delta)));
  EXPECT_NEAR(factor.unwhitenedError(values).norm(),
              2.0 * 2.0 * std::hypot(1.25, 2.65) * std::sin(0.5 * delta), 1e-12);
  // Yaw wraps: +2π is the same slot.
  values.update(S(0), Point3(slot_pose + Vector3d(0, 0, 2.0 * M_PI)));
  EXPECT_LT(factor.unwhitenedError(values).norm(), 1e-12);
}

TEST(PsCornerRegistration, Jacobians) {
  std::mt19937 rng(6);
  std::normal_distribution<double> gauss(0.0, 1.0);
  PsRegistrationConfig config;
  for (int trial = 0; trial < 20; ++trial) {
    const Pose3 T_w_b = randomVehiclePose(rng);
    const Vector3d slot_pose(5 * gauss(rng), 5 * gauss(rng), 3 * gauss(rng));
    const auto world = slotCornersInWorld(slot_pose);
    std::array<Vector2d, 4> shape;
    slotFrameFromCorners(world, &shape);
    PsCornerRegistrationFactor factor(X(1), S(2), cornersInBody(T_w_b, world, -0.4), shape,
                                      config.cornerNoise(1.3), config.loss);
    Values values;
    values.insert(X(1), randomVehiclePose(rng));  // away from truth: residual ≠ 0
    values.insert(S(2), Point3(slot_pose + Vector3d(0.2 * gauss(rng), 0.2 * gauss(rng), 0.1)));
    SCOPED_TRACE("trial " + std::to_string(trial));
    testing::expectCorrectJacobians(factor, values, 1e-6);
  }
}

// ---- config and registry -------------------------------------------------------------------

TEST(PsRegistrationConfig, DefaultsAndParsing) {
  const auto defaults = PsRegistrationConfig::fromYaml(YAML::Node());
  EXPECT_TRUE(defaults.enabled);
  EXPECT_TRUE(defaults.reweight);
  EXPECT_FALSE(defaults.use_corners);
  EXPECT_EQ(defaults.loss.type, RobustLossType::kCauchy);
  const auto config = PsRegistrationConfig::fromYaml(
      YAML::Load("{enabled: true, sigma: 0.05, loss: {type: cauchy, scale: 2.5}, reweight: false, "
                 "use_corners: true}"));
  EXPECT_DOUBLE_EQ(config.sigma, 0.05);
  EXPECT_DOUBLE_EQ(config.sigma_z, 0.05);  // follows sigma
  EXPECT_DOUBLE_EQ(config.loss.scale, 2.5);
  EXPECT_FALSE(config.reweight);
  EXPECT_TRUE(config.use_corners);
  const auto with_z = PsRegistrationConfig::fromYaml(YAML::Load("{sigma: 0.05, sigma_z: 0.2}"));
  const Eigen::MatrixXd W = with_z.centreNoise(4.0).sqrtInformation();
  EXPECT_NEAR(W(0, 0), 2.0 / 0.05, 1e-9);  // √α / σ
  EXPECT_NEAR(W(2, 2), 2.0 / 0.2, 1e-9);
}

TEST(PsRegistrationConfig, ErrorsNameTheKey) {
  const auto expectError = [](const std::string& yaml, const std::string& expected) {
    try {
      PsRegistrationConfig::fromYaml(YAML::Load(yaml));
      ADD_FAILURE() << "no error for " << yaml;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
  };
  expectError("{sigma: 0}", "factors.ps_registration.sigma");
  expectError("{sigma_z: -1}", "factors.ps_registration.sigma_z");
  expectError("{reweight: often}", "factors.ps_registration.reweight");
  expectError("{loss: {type: cauchy, scale: -1}}", "factors.ps_registration.loss");
  expectError("{alpha: 1}", "factors.ps_registration.alpha");
}

TEST(PsRegistrationKind, CreatesBothVariantsFromYaml) {
  registerBuiltinFactors();
  ASSERT_TRUE(FactorRegistry::global().contains("ps_registration"));
  std::mt19937 rng(8);
  const Pose3 T_w_b = randomVehiclePose(rng);
  Values values;
  values.insert(X(4), T_w_b);
  values.insert(S(1), Point3(T_w_b * Vector3d(3.0, 2.0, -0.4) + Vector3d(0.1, 0, 0)));

  const auto centre = FactorRegistry::global().create(
      "ps_registration",
      YAML::Load("{keys: [x4, s1], centre_b: [3.0, 2.0, -0.4], alpha: 0.5, sigma: 0.1}"));
  ASSERT_EQ(centre->residualDimension(), 3);
  PsRegistrationConfig config;
  PsRegistrationFactor direct(X(4), S(1), Vector3d(3.0, 2.0, -0.4), config.centreNoise(0.5),
                              config.loss);
  EXPECT_NEAR(centre->error(values), direct.error(values), 1e-12);
  EXPECT_GT(centre->error(values), 0.0);

  const auto corners = FactorRegistry::global().create(
      "ps_registration",
      YAML::Load("{keys: [x4, s1], corners_b: [[1, 1, -0.4], [3.5, 1, -0.4], [3.5, 6.3, -0.4], "
                 "[1, 6.3, -0.4]], corners_s: [[-1.25, -2.65], [1.25, -2.65], [1.25, 2.65], "
                 "[-1.25, 2.65]], loss: {type: none}}"));
  EXPECT_EQ(corners->residualDimension(), 8);
  EXPECT_EQ(corners->robustLoss().type, RobustLossType::kNone);

  const auto expectError = [](const std::string& yaml, const std::string& expected) {
    try {
      FactorRegistry::global().create("ps_registration", YAML::Load(yaml));
      ADD_FAILURE() << "no error for " << yaml;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
  };
  expectError("{keys: [x4], centre_b: [0, 0, 0]}", "ps_registration.keys");
  expectError("{keys: [x4, s1]}", "ps_registration");
  expectError("{keys: [x4, s1], centre_b: [0, 0]}", "ps_registration.centre_b");
  expectError("{keys: [x4, s1], centre_b: [0, 0, 0], alpha: -1}", "ps_registration.alpha");
  expectError("{keys: [x4, s1], corners_b: [[0, 0, 0]]}", "ps_registration.corners_s");
}

}  // namespace
}  // namespace vipsodom::factors
