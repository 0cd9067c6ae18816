// The wheel's noise and rotation in the sliding window come from the data set's calib.yaml
// (odometry/src/modules/imu_wss.cpp), read back from the IMU–WSS factors of a short run by a
// probe module.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <optional>

#include "common/sim_fixtures.h"
#include "vipsodom/factors/imu_wss_factor.h"
#include "vipsodom/graph/factor_registry.h"
#include "vipsodom/odometry/estimator.h"
#include "vipsodom/odometry/sliding_window_config.h"
#include "vipsodom/odometry/window/module_registry.h"

namespace vipsodom::odometry {
namespace {

// The preintegration options of the first IMU–WSS factor seen after a solve.
std::optional<factors::ImuWssPreintegrationOptions> g_options;

class ImuWssOptionsProbe final : public WindowModule {
 public:
  std::string name() const override { return "test_imu_wss_options_probe"; }
  void afterSolve(WindowContext& window) override {
    if (g_options) return;
    for (const FactorHandle handle : window.graph.graph().handles()) {
      const auto* factor =
          dynamic_cast<const factors::ImuWssFactor*>(window.graph.graph().at(handle).get());
      if (factor) {
        g_options = factor->preintegration().options();
        return;
      }
    }
  }
};

const FactorRegistration kProbeFactor{
    {"test_imu_wss_options_probe", "no factor (a wheel-noise test)",
     [](const YAML::Node&) -> std::shared_ptr<Factor> { return nullptr; }}};

WindowModuleKind probeKind() {
  WindowModuleKind kind;
  kind.name = "test_imu_wss_options_probe";
  kind.description = "reads the IMU-WSS factors' noise";
  kind.order = 50;
  kind.create = [](const ModuleSetup&) { return std::make_unique<ImuWssOptionsProbe>(); };
  return kind;
}

const WindowModuleRegistration kProbeModule{probeKind()};

// The first 2 s of a simulated run with the given wheel calibration.
datasets::Dataset shortRun(double speed_noise_sigma, const Eigen::Matrix3d& R_b_o) {
  datasets::Dataset dataset = testing::cachedSimulation("lot1", "straight_0deg").dataset;
  dataset.calib.wheel.speed_noise_sigma = speed_noise_sigma;
  dataset.calib.wheel.R_b_o = R_b_o;
  auto& times = dataset.camera_frame_times;
  times.erase(std::upper_bound(times.begin(), times.end(), times.front() + 2.0), times.end());
  return dataset;
}

factors::ImuWssPreintegrationOptions optionsOf(const YAML::Node& config,
                                               const datasets::Dataset& dataset) {
  g_options.reset();
  YAML::Node probed = YAML::Clone(config);
  probed["factors"]["test_imu_wss_options_probe"] = YAML::Load("{}");
  const RunOutput out = makeEstimator(probed, "vins")->run(dataset);
  EXPECT_FALSE(out.failed) << out.failure_reason;
  EXPECT_TRUE(g_options.has_value());
  return g_options.value_or(factors::ImuWssPreintegrationOptions{});
}

YAML::Node vins() {
  return YAML::LoadFile(std::string(VIPSODOM_SOURCE_DIR) +
                        "/experiments/configs/methods/vins.yaml");
}

// Before, the density was the method's fixed 0.02 m/s/√Hz whatever calib.yaml said, and R_b_o
// was the identity.
TEST(WindowWheelNoise, DensityAndRotationComeFromCalib) {
  const Eigen::Matrix3d R_b_o =
      Eigen::AngleAxisd(0.03, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const datasets::Dataset dataset = shortRun(0.03, R_b_o);
  const double rate = dataset.calib.wheel_rate_hz;
  const auto options = optionsOf(vins(), dataset);
  // White density σ/√rate, times the documented inflation for the unestimated tyre scale.
  EXPECT_NEAR(options.noise.wheel_speed_noise_density, 20.0 * 0.03 / std::sqrt(rate), 1e-12);
  EXPECT_TRUE(options.wheel.R_b_o.isApprox(R_b_o, 1e-12));
  EXPECT_TRUE(options.wheel.p_b_o.isApprox(dataset.calib.wheel.p_b_o, 1e-12));

  YAML::Node uninflated = vins();
  uninflated["factors"]["imu_wss"]["wheel_noise_inflation"] = 1.0;
  EXPECT_NEAR(optionsOf(uninflated, dataset).noise.wheel_speed_noise_density,
              0.03 / std::sqrt(rate), 1e-12);
}

TEST(WindowWheelNoise, AMethodDensityIsAnExplicitOverride) {
  const datasets::Dataset dataset = shortRun(0.03, Eigen::Matrix3d::Identity());
  YAML::Node config = vins();
  config["factors"]["imu_wss"]["noise"]["wheel_speed_noise_density"] = 0.05;
  EXPECT_DOUBLE_EQ(optionsOf(config, dataset).noise.wheel_speed_noise_density, 0.05);
  // A data set without a stated wheel noise keeps the method's default.
  EXPECT_DOUBLE_EQ(
      optionsOf(vins(), shortRun(0.0, Eigen::Matrix3d::Identity())).noise.wheel_speed_noise_density,
      factors::ImuWssNoise{}.wheel_speed_noise_density);
}

TEST(WindowWheelNoise, ResolvedConfigKeepsTheOverrideAndTheInflation) {
  const auto from_dataset = SlidingWindowConfig::fromYaml(vins(), "vins");
  EXPECT_TRUE(from_dataset.wheel_noise_from_dataset);
  const YAML::Node resolved = from_dataset.toYaml();
  EXPECT_FALSE(resolved["factors"]["imu_wss"]["noise"]["wheel_speed_noise_density"]);
  EXPECT_DOUBLE_EQ(resolved["factors"]["imu_wss"]["wheel_noise_inflation"].as<double>(), 20.0);
  EXPECT_TRUE(SlidingWindowConfig::fromYaml(resolved, "resolved").wheel_noise_from_dataset);

  YAML::Node config = vins();
  config["factors"]["imu_wss"]["noise"]["wheel_speed_noise_density"] = 0.05;
  const auto overridden = SlidingWindowConfig::fromYaml(config, "vins");
  EXPECT_FALSE(overridden.wheel_noise_from_dataset);
  const auto again = SlidingWindowConfig::fromYaml(overridden.toYaml(), "resolved");
  EXPECT_FALSE(again.wheel_noise_from_dataset);
  EXPECT_DOUBLE_EQ(again.imu_wss.noise.wheel_speed_noise_density, 0.05);

  config["factors"]["imu_wss"]["wheel_noise_inflation"] = -1.0;
  EXPECT_THROW(SlidingWindowConfig::fromYaml(config, "vins"), std::invalid_argument);
}

}  // namespace
}  // namespace vipsodom::odometry
