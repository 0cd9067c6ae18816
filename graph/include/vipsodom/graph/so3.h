// Rotation helpers shared by analytic factors: exp/log of SO(3), right Jacobians, and the
// conversion of a right-perturbation Jacobian into one w.r.t. the quaternion coordinates
// that Ceres stores (x, y, z, w).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vipsodom::so3 {

Eigen::Matrix3d skew(const Eigen::Vector3d& v);
Eigen::Quaterniond exp(const Eigen::Vector3d& rotation_vector);
Eigen::Matrix3d expMatrix(const Eigen::Vector3d& rotation_vector);
Eigen::Vector3d log(const Eigen::Quaterniond& q);
Eigen::Vector3d log(const Eigen::Matrix3d& R);
// Right Jacobian Jr(φ): Exp(φ + δ) ≈ Exp(φ) Exp(Jr(φ) δ), and its inverse.
Eigen::Matrix3d rightJacobian(const Eigen::Vector3d& phi);
Eigen::Matrix3d rightJacobianInverse(const Eigen::Vector3d& phi);

// d θ / d q (3x4, columns ordered x, y, z, w) for the right perturbation q ⊗ Exp(θ) at θ = 0.
// An analytic factor that knows ∂r/∂θ passes ∂r/∂θ · this to Ceres as the quaternion block's
// Jacobian; Ceres multiplies it by the manifold's PlusJacobian and obtains the exact
// derivative on the tangent space.
Eigen::Matrix<double, 3, 4> rightTangentFromQuaternion(const Eigen::Quaterniond& q);

}  // namespace vipsodom::so3
