#include "vipsodom/factors/between_factor.h"

#include <yaml-cpp/yaml.h>

#include <stdexcept>

#include "vipsodom/factors/pose_yaml.h"
#include "vipsodom/graph/so3.h"

namespace vipsodom::factors {

Pose3BetweenFactor::Pose3BetweenFactor(Key key_i, Key key_j, const Pose3& T_i_j, NoiseModel noise,
                                       RobustLoss loss)
    : Factor({key_i, key_j}, std::move(noise), loss), T_i_j_(T_i_j) {
  if (residualDimension() != 6) throw std::invalid_argument("between needs a 6-D noise model");
}

bool Pose3BetweenFactor::evaluateUnwhitened(double const* const* parameters, double* residual,
                                            double** jacobians) const {
  const Pose3 T_w_i = VariableTraits<Pose3>::fromBlock(parameters[0]);
  const Pose3 T_w_j = VariableTraits<Pose3>::fromBlock(parameters[1]);
  const Eigen::Matrix3d R_w_i = T_w_i.R();
  const Eigen::Matrix3d R_m = T_i_j_.R();
  const Eigen::Vector3d p_i_j = R_w_i.transpose() * (T_w_j.translation - T_w_i.translation);
  const Eigen::Quaterniond q_err =
      T_i_j_.rotation.conjugate() * T_w_i.rotation.conjugate() * T_w_j.rotation;
  const Eigen::Vector3d r_rot = so3::log(q_err);
  Eigen::Map<Eigen::Matrix<double, 6, 1>> r(residual);
  r.head<3>() = R_m.transpose() * (p_i_j - T_i_j_.translation);
  r.tail<3>() = r_rot;
  if (!jacobians) return true;
  const Eigen::Matrix3d Jr_inv = so3::rightJacobianInverse(r_rot);
  if (jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> J(jacobians[0]);
    J.setZero();
    J.block<3, 3>(0, 0) = -R_m.transpose() * R_w_i.transpose();
    // Right perturbation of R_w_i: R_i⁻¹ d ≈ (I − [θ]×) R_i⁻¹ d = p + [p]× θ.
    const Eigen::Matrix<double, 3, 4> dtheta_dq = so3::rightTangentFromQuaternion(T_w_i.rotation);
    J.block<3, 4>(0, 3) = R_m.transpose() * so3::skew(p_i_j) * dtheta_dq;
    // q_m⁻¹ Exp(−θ) q_i⁻¹ q_j = E Exp(−R_Eᵀ R_mᵀ θ).
    J.block<3, 4>(3, 3) =
        -Jr_inv * q_err.toRotationMatrix().transpose() * R_m.transpose() * dtheta_dq;
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> J(jacobians[1]);
    J.setZero();
    J.block<3, 3>(0, 0) = R_m.transpose() * R_w_i.transpose();
    J.block<3, 4>(3, 3) = Jr_inv * so3::rightTangentFromQuaternion(T_w_j.rotation);
  }
  return true;
}

FactorKind betweenKind() {
  FactorKind kind;
  kind.name = "between";
  kind.description = "relative Pose3 measurement T_i_j between two poses";
  kind.from_yaml = [](const YAML::Node& spec) -> std::shared_ptr<Factor> {
    const auto keys = parseKeys(spec["keys"], 2, "between.keys");
    return std::make_shared<Pose3BetweenFactor>(
        keys[0], keys[1], parsePose3(spec["measurement"], "between.measurement"),
        parseNoiseModel(spec["noise"], 6, "between.noise"),
        parseRobustLoss(spec["loss"], "between.loss"));
  };
  return kind;
}

}  // namespace vipsodom::factors
