#include "vipsodom/factors/lidar_factors.h"

#include <yaml-cpp/yaml.h>

#include <stdexcept>

#include "vipsodom/factors/pose_yaml.h"
#include "vipsodom/graph/so3.h"

namespace vipsodom::factors {

namespace {

// p = R p_s + t with what the Jacobians need.
struct MappedPoint {
  Eigen::Vector3d p;
  Eigen::Matrix3d R;
  Eigen::Quaterniond q;
};

MappedPoint mapPoint(const double* pose_block, const Eigen::Vector3d& p_s) {
  const Pose3 T = VariableTraits<Pose3>::fromBlock(pose_block);
  return {T * p_s, T.R(), T.rotation};
}

// Writes the 7 ambient columns of a Jacobian row block from ∂r/∂p (rows × 3).
template <int Rows>
void writePoseJacobian(const Eigen::Matrix<double, Rows, 3>& dr_dp, const MappedPoint& m,
                       const Eigen::Vector3d& p_s, double* jacobian) {
  Eigen::Map<Eigen::Matrix<double, Rows, 7, Eigen::RowMajor>> J(jacobian);
  J.template leftCols<3>() = dr_dp;
  const Eigen::Matrix<double, Rows, 3> dr_dtheta = -dr_dp * m.R * so3::skew(p_s);
  J.template rightCols<4>() = dr_dtheta * so3::rightTangentFromQuaternion(m.q);
}

Eigen::Vector3d vector3(const YAML::Node& node, const std::string& context) {
  std::vector<double> v;
  try {
    if (node) v = node.as<std::vector<double>>();
  } catch (const YAML::Exception&) {
  }
  if (v.size() != 3) throw std::invalid_argument(context + ": expected [x, y, z]");
  return {v[0], v[1], v[2]};
}

}  // namespace

LidarEdgeFactor::LidarEdgeFactor(Key T_t_s, const Eigen::Vector3d& p_s, const Eigen::Vector3d& a_t,
                                 const Eigen::Vector3d& b_t, NoiseModel noise, RobustLoss loss)
    : Factor({T_t_s}, std::move(noise), loss), p_s_(p_s), a_t_(a_t), b_t_(b_t) {
  if (residualDimension() != 3) throw std::invalid_argument("lidar_edge needs a 3-D noise model");
  if (!((a_t - b_t).norm() > 1e-9))
    throw std::invalid_argument("lidar_edge: line_a and line_b must differ");
}

bool LidarEdgeFactor::evaluateUnwhitened(double const* const* parameters, double* residual,
                                         double** jacobians) const {
  const MappedPoint m = mapPoint(parameters[0], p_s_);
  const Eigen::Vector3d ab = b_t_ - a_t_;
  const double length = ab.norm();
  Eigen::Map<Eigen::Vector3d> r(residual);
  r = (m.p - a_t_).cross(m.p - b_t_) / length;
  if (jacobians && jacobians[0]) {
    // d((p − a) × (p − b)) = [b − a]× dp.
    const Eigen::Matrix3d dr_dp = so3::skew(ab) / length;
    writePoseJacobian<3>(dr_dp, m, p_s_, jacobians[0]);
  }
  return true;
}

LidarPlaneFactor::LidarPlaneFactor(Key T_t_s, const Eigen::Vector3d& p_s,
                                   const Eigen::Vector3d& n_t, double d, NoiseModel noise,
                                   RobustLoss loss)
    : Factor({T_t_s}, std::move(noise), loss), p_s_(p_s), d_(d) {
  if (residualDimension() != 1) throw std::invalid_argument("lidar_plane needs a 1-D noise model");
  const double norm = n_t.norm();
  if (!(norm > 1e-12)) throw std::invalid_argument("lidar_plane: the normal must not be zero");
  n_t_ = n_t / norm;
  d_ = d / norm;
}

bool LidarPlaneFactor::evaluateUnwhitened(double const* const* parameters, double* residual,
                                          double** jacobians) const {
  const MappedPoint m = mapPoint(parameters[0], p_s_);
  residual[0] = n_t_.dot(m.p) + d_;
  if (jacobians && jacobians[0]) {
    const Eigen::Matrix<double, 1, 3> dr_dp = n_t_.transpose();
    writePoseJacobian<1>(dr_dp, m, p_s_, jacobians[0]);
  }
  return true;
}

FactorKind lidarEdgeKind() {
  FactorKind kind;
  kind.name = "lidar_edge";
  kind.description = "LOAM point-to-line distance of a LiDAR edge point (Pose3 T_target_source)";
  kind.from_yaml = [](const YAML::Node& spec) -> std::shared_ptr<Factor> {
    checkAllowedKeys(spec, "lidar_edge", {"keys", "point", "line_a", "line_b", "noise", "loss"});
    return std::make_shared<LidarEdgeFactor>(parseKeys(spec["keys"], 1, "lidar_edge.keys")[0],
                                             vector3(spec["point"], "lidar_edge.point"),
                                             vector3(spec["line_a"], "lidar_edge.line_a"),
                                             vector3(spec["line_b"], "lidar_edge.line_b"),
                                             parseNoiseModel(spec["noise"], 3, "lidar_edge.noise"),
                                             parseRobustLoss(spec["loss"], "lidar_edge.loss"));
  };
  return kind;
}

FactorKind lidarPlaneKind() {
  FactorKind kind;
  kind.name = "lidar_plane";
  kind.description = "LOAM point-to-plane distance of a LiDAR planar point (Pose3 T_target_source)";
  kind.from_yaml = [](const YAML::Node& spec) -> std::shared_ptr<Factor> {
    checkAllowedKeys(spec, "lidar_plane", {"keys", "point", "normal", "offset", "noise", "loss"});
    double offset = 0.0;
    try {
      offset = spec["offset"].as<double>();
    } catch (const YAML::Exception&) {
      throw std::invalid_argument("lidar_plane.offset: expected a number");
    }
    return std::make_shared<LidarPlaneFactor>(
        parseKeys(spec["keys"], 1, "lidar_plane.keys")[0],
        vector3(spec["point"], "lidar_plane.point"), vector3(spec["normal"], "lidar_plane.normal"),
        offset, parseNoiseModel(spec["noise"], 1, "lidar_plane.noise"),
        parseRobustLoss(spec["loss"], "lidar_plane.loss"));
  };
  return kind;
}

}  // namespace vipsodom::factors
