// Module `prior`: the gauge of a window. The first frame of every window (the run's start and
// each restart after a reset) gets a prior on its pose and speed/biases: position and yaw
// fixed (the world frame is defined there), roll and pitch as good as gravity told them
// (after a standstill jointly with the accel bias, see standstillPrior), velocity and biases
// from the initialization.
#include <yaml-cpp/yaml.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "builtin_modules.h"
#include "vipsodom/factors/pose_yaml.h"
#include "vipsodom/factors/prior_factor.h"
#include "vipsodom/graph/marginalizer.h"
#include "vipsodom/graph/so3.h"

namespace vipsodom::odometry {
namespace {

// A Gaussian prior r = L⁻¹ (x ⊟ x0) on a frame's pose and speed/biases with a full
// covariance P = L Lᵀ (the marginalization prior's form, reported as a "prior").
class JointStatePrior final : public MarginalizationPriorFactor {
 public:
  using MarginalizationPriorFactor::MarginalizationPriorFactor;
  std::string kind() const override { return "prior"; }
};

// The first frame after a standstill. At rest the accelerometer measures R_w_bᵀ g + b_a: a
// horizontal bias b_h is indistinguishable from a tilt of atan(|b_h| / g), so roll and pitch
// are only as good as the bias prior allows, while the combination [u]× δθ + δb_a (u = g·up in
// the body frame, δθ the body-frame tilt error) is as good as the averaged white noise. The
// covariance holds that correlation (δb_a = −[u]× δθ), as the EKF's initial covariance does:
//   P_θθ  = σ_h² (I − up upᵀ) + σ_yaw² up upᵀ,   σ_h = hypot(σ_ba / g, σ_tilt)
//   P_θba = P_θθ [u]×,   P_baba = [u]× P_θθ [u]×ᵀ + σ_free² I,   σ_free = max(σ_tilt g, 1e-3)
// with position and yaw fixed (1e-3), velocity and gyro bias independent.
std::shared_ptr<Factor> standstillPrior(const WindowStart& start, double gravity,
                                        double accel_bias_sigma, double velocity_sigma,
                                        double gyro_bias_sigma) {
  using Eigen::Matrix3d;
  constexpr double kGaugeSigma = 1e-3;
  const Pose3& pose = start.state.pose;
  const SpeedBias& speed_bias = start.state.speed_bias;
  const Eigen::Vector3d up_b = pose.rotation.conjugate() * Eigen::Vector3d::UnitZ();
  const Matrix3d vertical = up_b * up_b.transpose();
  const Matrix3d horizontal = Matrix3d::Identity() - vertical;
  const double sigma_h = std::hypot(accel_bias_sigma / gravity, start.init.tilt_sigma);
  const double sigma_free = std::max(start.init.tilt_sigma * gravity, 1e-3);
  const Matrix3d P_tilt = sigma_h * sigma_h * horizontal + kGaugeSigma * kGaugeSigma * vertical;
  const Matrix3d U = so3::skew(gravity * up_b);
  // Tangent order: X (p, θ), then V (v, b_a, b_g).
  Eigen::Matrix<double, 15, 15> P = Eigen::Matrix<double, 15, 15>::Zero();
  P.block<3, 3>(0, 0) = kGaugeSigma * kGaugeSigma * Matrix3d::Identity();
  P.block<3, 3>(3, 3) = P_tilt;
  P.block<3, 3>(6, 6) = velocity_sigma * velocity_sigma * Matrix3d::Identity();
  P.block<3, 3>(9, 9) = U * P_tilt * U.transpose() + sigma_free * sigma_free * Matrix3d::Identity();
  P.block<3, 3>(3, 9) = P_tilt * U;
  P.block<3, 3>(9, 3) = P.block<3, 3>(3, 9).transpose();
  P.block<3, 3>(12, 12) = gyro_bias_sigma * gyro_bias_sigma * Matrix3d::Identity();
  // P is written for the body-frame tilt error θ_b (R = R̂ Exp(θ_b)); the Pose3 manifold's
  // rotation tangent is δ = ½ θ_w = ½ R̂ θ_b (Ceres' EigenQuaternionManifold, left, half angle).
  Eigen::Matrix<double, 15, 15> T = Eigen::Matrix<double, 15, 15>::Identity();
  T.block<3, 3>(3, 3) = 0.5 * pose.R();
  P = (T * P * T.transpose()).eval();
  const Eigen::Matrix<double, 15, 15> L = P.llt().matrixL();
  const Eigen::MatrixXd sqrt_information = L.inverse();
  Eigen::VectorXd x0(7 + 9);
  x0 << pose.translation, pose.rotation.coeffs(), speed_bias.velocity, speed_bias.accel_bias,
      speed_bias.gyro_bias;
  return std::make_shared<JointStatePrior>(std::vector<Key>{X(start.frame.id), V(start.frame.id)},
                                           std::vector<std::string>{"Pose3", "SpeedBias"}, x0,
                                           sqrt_information, Eigen::VectorXd::Zero(15));
}

class PriorsModule final : public WindowModule {
 public:
  std::string name() const override { return "prior"; }

  void onWindowStart(WindowContext& window, const WindowStart& start) override {
    double position_sigma = 1e-3, rotation_sigma = 1e-3;
    double velocity_sigma = 0.05, accel_bias_sigma = 0.2, gyro_bias_sigma = 0.01;
    if (start.restart) {
      // Continuity after a reset: the restart pose is the last good estimate; its
      // uncertainty relative to the past does not matter for the odometry.
      velocity_sigma = 0.3;
    } else {
      // Roll and pitch come from gravity; the prior must not be tighter than that.
      rotation_sigma = std::max(1e-3, start.init.tilt_sigma);
      velocity_sigma = std::max(0.01, start.init.velocity_sigma);
      gyro_bias_sigma = std::max(1e-3, 3.0 * start.init.gyro_bias_sigma);
    }
    const Pose3& pose = start.state.pose;
    const SpeedBias& speed_bias = start.state.speed_bias;
    Eigen::VectorXd pose_sigmas(6);
    pose_sigmas << position_sigma, position_sigma, position_sigma, rotation_sigma, rotation_sigma,
        1e-3;
    auto pose_prior = std::make_shared<factors::Pose3PriorFactor>(
        X(start.frame.id), pose, NoiseModel::diagonal(pose_sigmas));
    Eigen::VectorXd speed_bias_value(9), speed_bias_sigmas(9);
    speed_bias_value << speed_bias.velocity, speed_bias.accel_bias, speed_bias.gyro_bias;
    speed_bias_sigmas << Eigen::Vector3d::Constant(velocity_sigma),
        Eigen::Vector3d::Constant(accel_bias_sigma), Eigen::Vector3d::Constant(gyro_bias_sigma);
    auto speed_bias_prior = std::make_shared<factors::EuclideanPriorFactor>(
        V(start.frame.id), "SpeedBias", speed_bias_value, NoiseModel::diagonal(speed_bias_sigmas));
    if (!start.restart && start.init.mode == "standstill") {
      window.graph.addFactor(standstillPrior(start, window.rig.gravity_w.norm(), accel_bias_sigma,
                                             velocity_sigma, gyro_bias_sigma));
      return;
    }
    window.graph.addFactor(pose_prior);
    window.graph.addFactor(speed_bias_prior);
  }

  // Without a marginalization prior (factors.marginalization_prior.enabled: false) the first
  // frame's prior leaves with the first marginalized frame, and nothing would hold x, y, z and
  // yaw, which no window measurement observes. The new oldest frame is held where the window
  // has it now (a gauge only: no jump, no information about roll, pitch, speed or biases),
  // which is what the dropped information would otherwise anchor. The factor is window-only:
  // the batch graph keeps the first frame's prior, its gauge.
  void afterMarginalize(WindowContext& window, const Departure& departure) override {
    if (departure.kind != Departure::Kind::kMarginalize || departure.marginalizer ||
        window.frames.empty())
      return;
    const Key oldest = X(window.frames.front().id);
    window.graph.graph().add(std::make_shared<factors::PositionYawPriorFactor>(
        oldest, window.graph.values().at<Pose3>(oldest), NoiseModel::isotropic(4, kGaugeSigma)));
  }

 private:
  static constexpr double kGaugeSigma = 1e-3;  // as the first frame's position and yaw
};

}  // namespace

WindowModuleKind priorModuleKind() {
  WindowModuleKind kind;
  kind.name = "prior";
  kind.description = "prior on the first frame of each window (pose gauge, speed and biases)";
  kind.order = 0;
  kind.check = [](const YAML::Node& block, const std::string& context) {
    factors::checkAllowedKeys(block, context, {"enabled"});
    blockEnabled(block, context);
  };
  // The gauge is on unless the config switches it off (factors.prior.enabled: false).
  kind.wanted = [](const SlidingWindowConfig&, const YAML::Node& block) {
    return blockEnabled(block, "factors.prior");
  };
  kind.create = [](const ModuleSetup&) { return std::make_unique<PriorsModule>(); };
  return kind;
}

}  // namespace vipsodom::odometry
