#include "vipsodom/factors/prior_factor.h"

#include <yaml-cpp/yaml.h>

#include <stdexcept>

#include "vipsodom/factors/pose_yaml.h"
#include "vipsodom/graph/so3.h"

namespace vipsodom::factors {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

Pose3PriorFactor::Pose3PriorFactor(Key key, const Pose3& prior, NoiseModel noise, RobustLoss loss)
    : Factor({key}, std::move(noise), loss), prior_(prior) {
  if (residualDimension() != 6) throw std::invalid_argument("Pose3 prior needs a 6-D noise model");
}

bool Pose3PriorFactor::evaluateUnwhitened(double const* const* parameters, double* residual,
                                          double** jacobians) const {
  const Pose3 x = VariableTraits<Pose3>::fromBlock(parameters[0]);
  Eigen::Map<Eigen::Matrix<double, 6, 1>> r(residual);
  r.head<3>() = x.translation - prior_.translation;
  const Eigen::Vector3d r_rot = so3::log(prior_.rotation.conjugate() * x.rotation);
  r.tail<3>() = r_rot;
  if (jacobians && jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> J(jacobians[0]);
    J.setZero();
    J.block<3, 3>(0, 0).setIdentity();
    J.block<3, 4>(3, 3) =
        so3::rightJacobianInverse(r_rot) * so3::rightTangentFromQuaternion(x.rotation);
  }
  return true;
}

PositionYawPriorFactor::PositionYawPriorFactor(Key key, const Pose3& prior, NoiseModel noise)
    : Factor({key}, std::move(noise)), prior_(prior) {
  if (residualDimension() != 4)
    throw std::invalid_argument("position-yaw prior needs a 4-D noise model");
}

bool PositionYawPriorFactor::evaluateUnwhitened(double const* const* parameters, double* residual,
                                                double** jacobians) const {
  const Pose3 x = VariableTraits<Pose3>::fromBlock(parameters[0]);
  Eigen::Map<Eigen::Matrix<double, 4, 1>> r(residual);
  r.head<3>() = x.translation - prior_.translation;
  const Eigen::Vector3d r_rot = so3::log(prior_.rotation.conjugate() * x.rotation);
  const Eigen::RowVector3d yaw_row = prior_.R().row(2);  // e_zᵀ R0: world z of a body vector
  r(3) = yaw_row * r_rot;
  if (jacobians && jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 4, 7, Eigen::RowMajor>> J(jacobians[0]);
    J.setZero();
    J.block<3, 3>(0, 0).setIdentity();
    J.block<1, 4>(3, 3) =
        yaw_row * so3::rightJacobianInverse(r_rot) * so3::rightTangentFromQuaternion(x.rotation);
  }
  return true;
}

EuclideanPriorFactor::EuclideanPriorFactor(Key key, std::string type_name, Eigen::VectorXd prior,
                                           NoiseModel noise, RobustLoss loss)
    : Factor({key}, std::move(noise), loss),
      type_name_(std::move(type_name)),
      prior_(std::move(prior)) {
  const VariableType& type = VariableTypeRegistry::global().get(type_name_);
  if (type.ambient_size != type.tangent_size || type.ambient_size != prior_.size() ||
      residualDimension() != prior_.size()) {
    throw std::invalid_argument("prior on " + keyToString(key) + ": type " + type_name_ +
                                " (size " + std::to_string(type.ambient_size) +
                                ") needs a Euclidean prior and noise of that size");
  }
}

bool EuclideanPriorFactor::evaluateUnwhitened(double const* const* parameters, double* residual,
                                              double** jacobians) const {
  const int n = static_cast<int>(prior_.size());
  Eigen::Map<Eigen::VectorXd>(residual, n) =
      Eigen::Map<const Eigen::VectorXd>(parameters[0], n) - prior_;
  if (jacobians && jacobians[0]) {
    Eigen::Map<RowMajor>(jacobians[0], n, n).setIdentity();
  }
  return true;
}

FactorKind priorKind() {
  FactorKind kind;
  kind.name = "prior";
  kind.description = "prior on one variable (Pose3 on SE(3), Euclidean types x - x0)";
  kind.from_yaml = [](const YAML::Node& spec) -> std::shared_ptr<Factor> {
    const Key key = parseKeys(spec["keys"], 1, "prior.keys")[0];
    const std::string type = spec["type"] ? spec["type"].as<std::string>() : "Pose3";
    const RobustLoss loss = parseRobustLoss(spec["loss"], "prior.loss");
    if (type == "Pose3") {
      return std::make_shared<Pose3PriorFactor>(
          key, parsePose3(spec["measurement"], "prior.measurement"),
          parseNoiseModel(spec["noise"], 6, "prior.noise"), loss);
    }
    const int size = VariableTypeRegistry::global().get(type).tangent_size;
    std::vector<double> values;
    try {
      values = spec["measurement"].as<std::vector<double>>();
    } catch (const YAML::Exception&) {
      throw std::invalid_argument("prior.measurement: expected a list of " + std::to_string(size) +
                                  " numbers");
    }
    if (static_cast<int>(values.size()) != size) {
      throw std::invalid_argument("prior.measurement: expected " + std::to_string(size) +
                                  " numbers for type " + type);
    }
    return std::make_shared<EuclideanPriorFactor>(
        key, type, Eigen::Map<const Eigen::VectorXd>(values.data(), size),
        parseNoiseModel(spec["noise"], size, "prior.noise"), loss);
  };
  return kind;
}

}  // namespace vipsodom::factors
