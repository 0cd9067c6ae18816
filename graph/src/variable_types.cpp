#include "vipsodom/graph/variable_types.h"

#include <ceres/jet.h>
#include <ceres/product_manifold.h>

#include <sstream>
#include <stdexcept>

namespace vipsodom {
namespace {

using PoseManifold =
    ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::EigenQuaternionManifold>;

// Ceres' EigenQuaternionManifold: Plus(q, δ) = [sin|δ| δ/|δ|, cos|δ|] ⊗ q, so
// Minus(y, x) = log_c(y ⊗ x⁻¹) with log_c(z) = atan2(|z_v|, z_w) z_v / |z_v|.
// Templated so that its exact Jacobian comes from ceres::Jet.
template <typename T>
void quaternionMinus(const T* y, const double* x, T* delta) {
  // z = y ⊗ x⁻¹ (Eigen order x, y, z, w)
  const T yw = y[3], yx = y[0], yy = y[1], yz = y[2];
  const double xw = x[3], xx = -x[0], xy = -x[1], xz = -x[2];
  const T zw = yw * xw - yx * xx - yy * xy - yz * xz;
  const T zx = yw * xx + yx * xw + yy * xz - yz * xy;
  const T zy = yw * xy - yx * xz + yy * xw + yz * xx;
  const T zz = yw * xz + yx * xy - yy * xx + yz * xw;
  const T sin_sq = zx * zx + zy * zy + zz * zz;
  using std::atan2;
  using std::sqrt;
  T scale;
  if (sin_sq > T(1e-24)) {
    const T sin_norm = sqrt(sin_sq);
    scale = atan2(sin_norm, zw) / sin_norm;
  } else {
    scale = T(1.0) / zw;
  }
  delta[0] = scale * zx;
  delta[1] = scale * zy;
  delta[2] = scale * zz;
}

void poseMinusJacobian(const double* y, const double* x0, double* jacobian) {
  Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> J(jacobian);
  J.setZero();
  J.block<3, 3>(0, 0).setIdentity();
  using Jet = ceres::Jet<double, 4>;
  Jet yq[4];
  for (int i = 0; i < 4; ++i) yq[i] = Jet(y[3 + i], i);
  Jet delta[3];
  quaternionMinus(yq, x0 + 3, delta);
  for (int r = 0; r < 3; ++r) J.block<1, 4>(3 + r, 3) = delta[r].v.transpose();
}

VariableType makeType(const std::string& name, std::shared_ptr<const ceres::Manifold> manifold,
                      std::vector<double> identity) {
  VariableType type;
  type.name = name;
  type.ambient_size = manifold->AmbientSize();
  type.tangent_size = manifold->TangentSize();
  type.manifold = std::move(manifold);
  type.identity = std::move(identity);
  return type;
}

}  // namespace

Eigen::VectorXd VariableType::minus(const double* y, const double* x) const {
  Eigen::VectorXd delta(tangent_size);
  manifold->Minus(y, x, delta.data());
  return delta;
}

Eigen::VectorXd VariableType::plus(const double* x, const Eigen::VectorXd& delta) const {
  Eigen::VectorXd out(ambient_size);
  manifold->Plus(x, delta.data(), out.data());
  return out;
}

Eigen::MatrixXd VariableType::minusJacobianAt(const double* y, const double* x0) const {
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> J(tangent_size,
                                                                           ambient_size);
  if (minus_jacobian) {
    minus_jacobian(y, x0, J.data());
  } else {
    manifold->MinusJacobian(y, J.data());
  }
  return J;
}

Eigen::MatrixXd VariableType::plusJacobian(const double* x) const {
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> J(ambient_size,
                                                                           tangent_size);
  manifold->PlusJacobian(x, J.data());
  return J;
}

VariableTypeRegistry::VariableTypeRegistry() {
  VariableType pose =
      makeType("Pose3", std::make_shared<PoseManifold>(), {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0});
  pose.minus_jacobian = poseMinusJacobian;
  add(std::move(pose));
  add(makeType("SpeedBias", std::make_shared<ceres::EuclideanManifold<9>>(),
               std::vector<double>(9, 0.0)));
  add(makeType("InverseDepth", std::make_shared<ceres::EuclideanManifold<1>>(), {1.0}));
  add(makeType("Point3", std::make_shared<ceres::EuclideanManifold<3>>(), {0.0, 0.0, 0.0}));
  add(makeType("Point2", std::make_shared<ceres::EuclideanManifold<2>>(), {0.0, 0.0}));
}

VariableTypeRegistry& VariableTypeRegistry::global() {
  static VariableTypeRegistry registry;
  return registry;
}

void VariableTypeRegistry::add(VariableType type) {
  if (type.name.empty() || !type.manifold) {
    throw std::invalid_argument("variable type needs a name and a manifold");
  }
  if (types_.count(type.name)) {
    throw std::invalid_argument("variable type '" + type.name + "' is already registered");
  }
  if (type.ambient_size != type.manifold->AmbientSize() ||
      type.tangent_size != type.manifold->TangentSize() ||
      static_cast<int>(type.identity.size()) != type.ambient_size) {
    throw std::invalid_argument("variable type '" + type.name +
                                "': sizes disagree with its manifold or identity");
  }
  const std::string name = type.name;
  types_.emplace(name, std::make_unique<VariableType>(std::move(type)));
}

bool VariableTypeRegistry::contains(const std::string& name) const {
  return types_.count(name) > 0;
}

const VariableType& VariableTypeRegistry::get(const std::string& name) const {
  const auto it = types_.find(name);
  if (it == types_.end()) {
    std::ostringstream msg;
    msg << "unknown variable type '" << name << "'; registered types:";
    for (const auto& [known, type] : types_) msg << " " << known;
    throw std::out_of_range(msg.str());
  }
  return *it->second;
}

std::vector<std::string> VariableTypeRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& [name, type] : types_) out.push_back(name);
  return out;
}

Pose3 Pose3::fromYaw(double yaw, const Eigen::Vector3d& p) {
  return Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())), p);
}

void VariableTraits<Pose3>::toBlock(const Pose3& value, double* block) {
  Eigen::Map<Eigen::Vector3d>{block} = value.translation;
  Eigen::Map<Eigen::Vector4d>{block + 3} = value.rotation.normalized().coeffs();
}

Pose3 VariableTraits<Pose3>::fromBlock(const double* block) {
  Eigen::Quaterniond q;
  q.coeffs() = Eigen::Map<const Eigen::Vector4d>(block + 3);
  return Pose3(q, Eigen::Map<const Eigen::Vector3d>(block));
}

void VariableTraits<SpeedBias>::toBlock(const SpeedBias& value, double* block) {
  Eigen::Map<Eigen::Vector3d>{block} = value.velocity;
  Eigen::Map<Eigen::Vector3d>{block + 3} = value.accel_bias;
  Eigen::Map<Eigen::Vector3d>{block + 6} = value.gyro_bias;
}

SpeedBias VariableTraits<SpeedBias>::fromBlock(const double* block) {
  SpeedBias sb;
  sb.velocity = Eigen::Map<const Eigen::Vector3d>(block);
  sb.accel_bias = Eigen::Map<const Eigen::Vector3d>(block + 3);
  sb.gyro_bias = Eigen::Map<const Eigen::Vector3d>(block + 6);
  return sb;
}

void VariableTraits<Point3>::toBlock(const Point3& value, double* block) {
  Eigen::Map<Eigen::Vector3d>{block} = value;
}

void VariableTraits<Point2>::toBlock(const Point2& value, double* block) {
  Eigen::Map<Eigen::Vector2d>{block} = value;
}

}  // namespace vipsodom
