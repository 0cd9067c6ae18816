#include "vipsodom/factors/ps_registration_factor.h"
#include "vipsodom/factors/pose_yaml.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <cmath>
#include <set>
#include <stdexcept>

#include "vipsodom/graph/so3.h"

namespace vipsodom::factors {
namespace {

bool readBool(const YAML::Node& node, const std::string& context) {
  try {
    return node.as<bool>();
  } catch (const YAML::Exception&) {
    throw std::invalid_argument(context + ": expected true or false");
  }
}

double readNumber(const YAML::Node& node, const std::string& context, const char* expected) {
  double value = 0.0;
  try {
    value = node.as<double>();
  } catch (const YAML::Exception&) {
    throw std::invalid_argument(context + ": expected " + expected);
  }
  if (!std::isfinite(value)) throw std::invalid_argument(context + ": expected " + expected);
  return value;
}

double readPositive(const YAML::Node& node, const std::string& context) {
  const double value = readNumber(node, context, "a positive number");
  if (!(value > 0.0)) {
    throw std::invalid_argument(context + ": expected a positive number, got " +
                                std::to_string(value));
  }
  return value;
}

template <int N>
Eigen::Matrix<double, N, 1> readFixedVector(const YAML::Node& node, const std::string& context) {
  const std::string expected = "a list of " + std::to_string(N) + " numbers";
  if (!node || !node.IsSequence() || static_cast<int>(node.size()) != N) {
    throw std::invalid_argument(context + ": expected " + expected);
  }
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) v[i] = readNumber(node[i], context, expected.c_str());
  return v;
}

template <int N>
std::array<Eigen::Matrix<double, N, 1>, 4> readFourPoints(const YAML::Node& node,
                                                          const std::string& context) {
  if (!node || !node.IsSequence() || node.size() != 4) {
    throw std::invalid_argument(context + ": expected 4 corners, each a list of " +
                                std::to_string(N) + " numbers");
  }
  std::array<Eigen::Matrix<double, N, 1>, 4> points;
  for (std::size_t c = 0; c < 4; ++c) {
    points[c] = readFixedVector<N>(node[c], context + "[" + std::to_string(c) + "]");
  }
  return points;
}

void checkFinite(const Eigen::Ref<const Eigen::VectorXd>& v, const std::string& what) {
  if (!v.allFinite()) throw std::invalid_argument("ps_registration: " + what + " is not finite");
}

Eigen::Matrix2d planarRotation(double yaw) { return Eigen::Rotation2Dd(yaw).toRotationMatrix(); }

}  // namespace

PsRegistrationConfig PsRegistrationConfig::fromYaml(const YAML::Node& node,
                                                    const std::string& context) {
  PsRegistrationConfig config;
  if (!node || node.IsNull()) return config;
  checkAllowedKeys(node, context,
                   {"enabled", "sigma", "sigma_z", "loss", "reweight", "use_corners"});
  if (node["enabled"]) config.enabled = readBool(node["enabled"], context + ".enabled");
  if (node["sigma"]) {
    config.sigma = readPositive(node["sigma"], context + ".sigma");
    config.sigma_z = config.sigma;
  }
  if (node["sigma_z"]) config.sigma_z = readPositive(node["sigma_z"], context + ".sigma_z");
  config.loss = parseRobustLoss(node["loss"], context + ".loss", config.loss);
  if (node["reweight"]) config.reweight = readBool(node["reweight"], context + ".reweight");
  if (node["use_corners"]) {
    config.use_corners = readBool(node["use_corners"], context + ".use_corners");
  }
  return config;
}

NoiseModel PsRegistrationConfig::centreNoise(double alpha) const {
  return NoiseModel::diagonal(Eigen::Vector3d(sigma, sigma, sigma_z)).scaled(alpha);
}

NoiseModel PsRegistrationConfig::cornerNoise(double alpha) const {
  return NoiseModel::isotropic(8, sigma).scaled(alpha);
}

// ---- centre variant ----------------------------------------------------------------------

PsRegistrationFactor::PsRegistrationFactor(Key pose, Key slot, const Eigen::Vector3d& centre_b,
                                           NoiseModel noise, RobustLoss loss)
    : Factor({pose, slot}, std::move(noise), loss), centre_b_(centre_b) {
  checkFinite(centre_b_, "slot centre");
  if (residualDimension() != 3) {
    throw std::invalid_argument("ps_registration factor on " + keysToString(keys()) +
                                ": noise model must be 3-D, got " +
                                std::to_string(residualDimension()));
  }
}

bool PsRegistrationFactor::evaluateUnwhitened(double const* const* parameters, double* residual,
                                              double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p_w_b(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q_w_b(parameters[0] + 3);
  const Eigen::Map<const Eigen::Vector3d> o_w(parameters[1]);
  const Eigen::Matrix3d R_w_b = q_w_b.toRotationMatrix();
  Eigen::Map<Eigen::Vector3d> r(residual);
  r = R_w_b * centre_b_ + p_w_b - o_w;
  if (!jacobians) return true;
  if (jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 3, 7, Eigen::RowMajor>> J(jacobians[0]);
    J.leftCols<3>().setIdentity();
    J.rightCols<4>() = -R_w_b * so3::skew(centre_b_) * so3::rightTangentFromQuaternion(q_w_b);
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[1]);
    J = -Eigen::Matrix3d::Identity();
  }
  return true;
}

// ---- corner variant ----------------------------------------------------------------------

PsCornerRegistrationFactor::PsCornerRegistrationFactor(
    Key pose, Key slot, const std::array<Eigen::Vector3d, 4>& corners_b,
    const std::array<Eigen::Vector2d, 4>& corners_s, NoiseModel noise, RobustLoss loss)
    : Factor({pose, slot}, std::move(noise), loss), corners_b_(corners_b), corners_s_(corners_s) {
  for (int c = 0; c < 4; ++c) {
    checkFinite(corners_b_[c], "corner " + std::to_string(c) + " (body frame)");
    checkFinite(corners_s_[c], "corner " + std::to_string(c) + " (slot frame)");
  }
  if (residualDimension() != 8) {
    throw std::invalid_argument("ps_registration corner factor on " + keysToString(keys()) +
                                ": noise model must be 8-D, got " +
                                std::to_string(residualDimension()));
  }
}

bool PsCornerRegistrationFactor::evaluateUnwhitened(double const* const* parameters,
                                                    double* residual, double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p_w_b(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q_w_b(parameters[0] + 3);
  const Eigen::Vector2d o_w(parameters[1][0], parameters[1][1]);
  const double yaw = parameters[1][2];
  const Eigen::Matrix3d R_w_b = q_w_b.toRotationMatrix();
  const Eigen::Matrix2d R_w_s = planarRotation(yaw);
  // d R(yaw) / d yaw = R(yaw) · [0 −1; 1 0]
  Eigen::Matrix2d dR_dyaw;
  dR_dyaw << -std::sin(yaw), -std::cos(yaw), std::cos(yaw), -std::sin(yaw);
  const Eigen::Matrix<double, 3, 4> dtheta_dq = so3::rightTangentFromQuaternion(q_w_b);

  for (int c = 0; c < 4; ++c) {
    const Eigen::Vector3d corner_w = R_w_b * corners_b_[c] + p_w_b;
    Eigen::Map<Eigen::Vector2d> r(residual + 2 * c);
    r = corner_w.head<2>() - (o_w + R_w_s * corners_s_[c]);
    if (!jacobians) continue;
    if (jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 8, 7, Eigen::RowMajor>> J(jacobians[0]);
      J.block<2, 3>(2 * c, 0) = Eigen::Matrix<double, 2, 3>::Identity();
      J.block<2, 4>(2 * c, 3) = -(R_w_b * so3::skew(corners_b_[c])).topRows<2>() * dtheta_dq;
    }
    if (jacobians[1]) {
      Eigen::Map<Eigen::Matrix<double, 8, 3, Eigen::RowMajor>> J(jacobians[1]);
      J.block<2, 2>(2 * c, 0) = -Eigen::Matrix2d::Identity();
      J.block<2, 1>(2 * c, 2) = -dR_dyaw * corners_s_[c];
    }
  }
  return true;
}

Eigen::Vector3d slotFrameFromCorners(const std::array<Eigen::Vector2d, 4>& corners_f,
                                     std::array<Eigen::Vector2d, 4>* corners_s) {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& c : corners_f) centre += 0.25 * c;
  const Eigen::Vector2d entrance = corners_f[1] - corners_f[0];
  if (!(entrance.norm() > 1e-9)) {
    throw std::invalid_argument("slotFrameFromCorners: entrance corners 0 and 1 coincide");
  }
  const double yaw = std::atan2(entrance.y(), entrance.x());
  const Eigen::Matrix2d R_s_f = planarRotation(yaw).transpose();
  if (corners_s) {
    for (int c = 0; c < 4; ++c) (*corners_s)[c] = R_s_f * (corners_f[c] - centre);
  }
  return Eigen::Vector3d(centre.x(), centre.y(), yaw);
}

// ---- YAML / registry ---------------------------------------------------------------------

std::shared_ptr<Factor> psRegistrationFromYaml(const YAML::Node& spec) {
  const std::string context = "ps_registration";
  checkAllowedKeys(
      spec, context,
      {"keys", "centre_b", "corners_b", "corners_s", "alpha", "sigma", "sigma_z", "noise", "loss"});
  const std::vector<Key> keys = parseKeys(spec["keys"], 2, context + ".keys ([pose, slot])");
  const bool corners = static_cast<bool>(spec["corners_b"]);
  if (corners == static_cast<bool>(spec["centre_b"])) {
    throw std::invalid_argument(context +
                                ": give exactly one of centre_b (centre variant) or corners_b + "
                                "corners_s (corner variant)");
  }
  if (corners != static_cast<bool>(spec["corners_s"])) {
    throw std::invalid_argument(context + ".corners_s: required with corners_b, only with it");
  }
  if (corners && spec["sigma_z"]) {
    throw std::invalid_argument(context + ".sigma_z: only for the centre variant");
  }
  double alpha = 1.0;
  if (spec["alpha"]) {
    alpha = readNumber(spec["alpha"], context + ".alpha", "a number >= 0");
    if (alpha < 0.0) throw std::invalid_argument(context + ".alpha: expected a number >= 0");
  }
  PsRegistrationConfig config;
  if (spec["noise"] && (spec["sigma"] || spec["sigma_z"])) {
    throw std::invalid_argument(context + ".noise: give either noise or sigma/sigma_z");
  }
  if (spec["sigma"])
    config.sigma = config.sigma_z = readPositive(spec["sigma"], context + ".sigma");
  if (spec["sigma_z"]) config.sigma_z = readPositive(spec["sigma_z"], context + ".sigma_z");
  const RobustLoss loss = parseRobustLoss(spec["loss"], context + ".loss", config.loss);
  const int dim = corners ? 8 : 3;
  const NoiseModel noise =
      spec["noise"] ? parseNoiseModel(spec["noise"], dim, context + ".noise").scaled(alpha)
                    : (corners ? config.cornerNoise(alpha) : config.centreNoise(alpha));
  if (corners) {
    return std::make_shared<PsCornerRegistrationFactor>(
        keys[0], keys[1], readFourPoints<3>(spec["corners_b"], context + ".corners_b"),
        readFourPoints<2>(spec["corners_s"], context + ".corners_s"), noise, loss);
  }
  return std::make_shared<PsRegistrationFactor>(
      keys[0], keys[1], readFixedVector<3>(spec["centre_b"], context + ".centre_b"), noise, loss);
}

FactorKind psRegistrationKind() {
  return {"ps_registration",
          "weighted parking-slot registration T_w_b · L − O (3-D centre, Point3 slot) or its "
          "4-corner variant (8-D, planar slot pose x, y, yaw as Point3)",
          psRegistrationFromYaml};
}

}  // namespace vipsodom::factors
