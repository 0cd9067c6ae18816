// The gauge of the window (x, y, z and yaw, which no window measurement observes) stays held
// after the first marginalization, with or without the marginalization prior
// (odometry/src/modules/priors.cpp), measured by a probe module as the window's curvature
// along a global translation and a global yaw rotation.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <limits>

#include "common/sim_fixtures.h"
#include "vipsodom/graph/factor_registry.h"
#include "vipsodom/graph/so3.h"
#include "vipsodom/odometry/estimator.h"
#include "vipsodom/odometry/window/module_registry.h"

namespace vipsodom::odometry {
namespace {

// Smallest curvature ‖J δ‖² seen over the solves after the first frame left, for δ a unit
// global translation along x, y, z and a unit global yaw; solves counted.
struct GaugeCurvature {
  double translation = std::numeric_limits<double>::infinity();
  double yaw = std::numeric_limits<double>::infinity();
  int solves = 0;
};
GaugeCurvature g_curvature;

// ‖Σ_k J_k δ_k‖² over the window's factors, δ_k the tangent of key k under the global motion:
// Pose3 (p, δ) with δ = ½ θ_w (Ceres' left quaternion manifold), SpeedBias (v, b_a, b_g),
// everything else (anchored inverse depths) invariant.
double curvature(const WindowGraph& graph, const Eigen::Vector3d& translation,
                 const Eigen::Vector3d& rotation_w) {
  const Values& values = graph.values();
  double sum = 0.0;
  for (const FactorHandle handle : graph.graph().handles()) {
    const Factor& factor = *graph.graph().at(handle);
    Eigen::VectorXd r;
    std::vector<Eigen::MatrixXd> J;
    factor.linearize(values, &r, &J);
    Eigen::VectorXd change = Eigen::VectorXd::Zero(r.size());
    for (std::size_t k = 0; k < factor.keys().size(); ++k) {
      const Key key = factor.keys()[k];
      const std::string& type = values.type(key).name;
      Eigen::VectorXd delta = Eigen::VectorXd::Zero(J[k].cols());
      if (type == "Pose3") {
        const Pose3 pose = values.at<Pose3>(key);
        delta.head<3>() = translation + rotation_w.cross(pose.translation);
        delta.segment<3>(3) = 0.5 * rotation_w;
      } else if (type == "SpeedBias") {
        delta.head<3>() = rotation_w.cross(values.at<SpeedBias>(key).velocity);
      }
      change += J[k] * delta;
    }
    sum += change.squaredNorm();
  }
  return sum;
}

class GaugeProbe final : public WindowModule {
 public:
  std::string name() const override { return "test_gauge_probe"; }
  void afterSolve(WindowContext& window) override {
    if (window.frames.front().id == 0) return;  // the first frame and its prior are there
    ++g_curvature.solves;
    const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
    for (int axis = 0; axis < 3; ++axis)
      g_curvature.translation = std::min(
          g_curvature.translation, curvature(window.graph, Eigen::Vector3d::Unit(axis), zero));
    g_curvature.yaw =
        std::min(g_curvature.yaw, curvature(window.graph, zero, Eigen::Vector3d::UnitZ()));
  }
};

const FactorRegistration kGaugeProbeFactor{
    {"test_gauge_probe", "no factor (a window-gauge test)",
     [](const YAML::Node&) -> std::shared_ptr<Factor> { return nullptr; }}};

WindowModuleKind gaugeProbeKind() {
  WindowModuleKind kind;
  kind.name = "test_gauge_probe";
  kind.description = "measures the window's gauge curvature";
  kind.order = 50;
  kind.create = [](const ModuleSetup&) { return std::make_unique<GaugeProbe>(); };
  return kind;
}

const WindowModuleRegistration kGaugeProbeModule{gaugeProbeKind()};

GaugeCurvature runWithMarginalization(bool marginalization_prior) {
  datasets::Dataset dataset = testing::cachedSimulation("lot1", "left_90deg").dataset;
  auto& times = dataset.camera_frame_times;  // the first 6 s: several marginalizations
  times.erase(std::upper_bound(times.begin(), times.end(), times.front() + 6.0), times.end());
  YAML::Node config =
      YAML::LoadFile(std::string(VIPSODOM_SOURCE_DIR) + "/experiments/configs/methods/vins.yaml");
  config["backend"]["window_size"] = 4;
  config["factors"]["marginalization_prior"]["enabled"] = marginalization_prior;
  config["factors"]["test_gauge_probe"] = YAML::Load("{}");
  g_curvature = GaugeCurvature{};
  const RunOutput out = makeEstimator(config, "vins")->run(dataset);
  EXPECT_FALSE(out.failed) << out.failure_reason;
  return g_curvature;
}

// A held gauge has curvature 1/σ² along it (σ = 1e-3 m and rad for the first frame's prior);
// a free one has none (every window factor is invariant under a global translation and yaw).
// Before the fix the window without a marginalization prior had curvature ~0 along both.
constexpr double kMinCurvature = 1e4;  // σ < 1 cm, 0.01 rad

TEST(WindowGauge, HeldWithoutMarginalizationPrior) {
  const GaugeCurvature curvature = runWithMarginalization(false);
  ASSERT_GT(curvature.solves, 10);
  EXPECT_GT(curvature.translation, kMinCurvature);
  EXPECT_GT(curvature.yaw, kMinCurvature);
}

TEST(WindowGauge, HeldByTheMarginalizationPrior) {
  const GaugeCurvature curvature = runWithMarginalization(true);
  ASSERT_GT(curvature.solves, 10);
  EXPECT_GT(curvature.translation, kMinCurvature);
  EXPECT_GT(curvature.yaw, kMinCurvature);
}

}  // namespace
}  // namespace vipsodom::odometry
