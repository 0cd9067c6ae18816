#include "vipsodom/graph/so3.h"

#include <cmath>

namespace vipsodom::so3 {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

Eigen::Quaterniond exp(const Eigen::Vector3d& rotation_vector) {
  const double theta = rotation_vector.norm();
  const double half = 0.5 * theta;
  // Small-angle series keeps the result unit-norm and smooth at zero.
  const double sinc_half = theta < 1e-8 ? 0.5 - theta * theta / 48.0 : std::sin(half) / theta;
  Eigen::Quaterniond q(std::cos(half), sinc_half * rotation_vector.x(),
                       sinc_half * rotation_vector.y(), sinc_half * rotation_vector.z());
  return q.normalized();
}

Eigen::Matrix3d expMatrix(const Eigen::Vector3d& rotation_vector) {
  return exp(rotation_vector).toRotationMatrix();
}

Eigen::Vector3d log(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // shortest rotation
  const Eigen::Vector3d v = q.vec();
  const double sin_half = v.norm();
  if (sin_half < 1e-10) return 2.0 * v / q.w();
  const double theta = 2.0 * std::atan2(sin_half, q.w());
  return theta / sin_half * v;
}

Eigen::Vector3d log(const Eigen::Matrix3d& R) { return log(Eigen::Quaterniond(R)); }

Eigen::Matrix3d rightJacobian(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const Eigen::Matrix3d W = skew(phi);
  if (theta < 1e-6) return Eigen::Matrix3d::Identity() - 0.5 * W + W * W / 6.0;
  const double t2 = theta * theta;
  return Eigen::Matrix3d::Identity() - (1.0 - std::cos(theta)) / t2 * W +
         (theta - std::sin(theta)) / (t2 * theta) * W * W;
}

Eigen::Matrix3d rightJacobianInverse(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const Eigen::Matrix3d W = skew(phi);
  if (theta < 1e-6) return Eigen::Matrix3d::Identity() + 0.5 * W + W * W / 12.0;
  const double t2 = theta * theta;
  return Eigen::Matrix3d::Identity() + 0.5 * W +
         (1.0 / t2 - (1.0 + std::cos(theta)) / (2.0 * theta * std::sin(theta))) * W * W;
}

Eigen::Matrix<double, 3, 4> rightTangentFromQuaternion(const Eigen::Quaterniond& q) {
  // θ ≈ 2 vec(q⁻¹ ⊗ dq); the rows are the vector part of the left-multiplication matrix of
  // q⁻¹ = (w, -x, -y, -z), written for Eigen's coefficient order (x, y, z, w).
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  Eigen::Matrix<double, 3, 4> m;
  m << w, z, -y, -x,  //
      -z, w, x, -y,   //
      y, -x, w, -z;
  return 2.0 * m;
}

}  // namespace vipsodom::so3
