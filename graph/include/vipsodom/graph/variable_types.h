// Variable types of the graph: each has a name, an ambient (storage) size, a tangent size
// and a Ceres manifold. Values stores raw double blocks; the C++ structs below are the
// typed view of those blocks (VariableTraits<T> converts both ways). A new type is one
// registration in the VariableTypeRegistry plus, optionally, a VariableTraits
// specialization for typed access.
#pragma once

#include <ceres/manifold.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace vipsodom {

struct VariableType {
  std::string name;
  int ambient_size = 0;
  int tangent_size = 0;
  // Shared, immutable; handed to Ceres without ownership.
  std::shared_ptr<const ceres::Manifold> manifold;
  std::vector<double> identity;  // a valid default value (ambient_size entries)
  // Optional exact Jacobian of Minus(y, x0) w.r.t. y (tangent_size x ambient_size,
  // row-major). Without it, MinusJacobian(y) is used, which is exact for Euclidean types
  // and first-order accurate in |y ⊟ x0| for curved ones.
  std::function<void(const double* y, const double* x0, double* jacobian)> minus_jacobian;

  // y ⊟ x (Ceres Minus) and x ⊞ delta (Ceres Plus) as vectors.
  Eigen::VectorXd minus(const double* y, const double* x) const;
  Eigen::VectorXd plus(const double* x, const Eigen::VectorXd& delta) const;
  // d(y ⊟ x0)/dy at y (tangent x ambient).
  Eigen::MatrixXd minusJacobianAt(const double* y, const double* x0) const;
  // PlusJacobian at x (ambient x tangent).
  Eigen::MatrixXd plusJacobian(const double* x) const;
};

// Registry of the variable types by name. Only mutable global state of the graph layer.
class VariableTypeRegistry {
 public:
  static VariableTypeRegistry& global();
  // Adds a type; throws std::invalid_argument if the name is taken or the sizes disagree.
  void add(VariableType type);
  bool contains(const std::string& name) const;
  // Throws std::out_of_range listing the registered names.
  const VariableType& get(const std::string& name) const;
  std::vector<std::string> names() const;

 private:
  VariableTypeRegistry();
  std::map<std::string, std::unique_ptr<VariableType>> types_;
};

// ---- Typed views of the built-in types -------------------------------------------------

// Rigid transform T_a_b: p_a = rotation * p_b + translation.
// Storage (7): p_x p_y p_z q_x q_y q_z q_w; manifold R^3 x unit quaternion (Ceres).
struct Pose3 {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Pose3() = default;
  Pose3(const Eigen::Quaterniond& q, const Eigen::Vector3d& p)
      : rotation(q.normalized()), translation(p) {}
  Eigen::Matrix3d R() const { return rotation.toRotationMatrix(); }
  Pose3 operator*(const Pose3& other) const {
    return Pose3(rotation * other.rotation, rotation * other.translation + translation);
  }
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return rotation * p + translation; }
  Pose3 inverse() const {
    const Eigen::Quaterniond q_inv = rotation.conjugate();
    return Pose3(q_inv, -(q_inv * translation));
  }
  // Planar pose on the ground: yaw about z, position (x, y, z).
  static Pose3 fromYaw(double yaw, const Eigen::Vector3d& p);
};

// Velocity in the world frame and IMU biases. Storage (9): v, b_a, b_g.
struct SpeedBias {
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
};

// Inverse depth λ of a landmark along its anchor bearing. Storage (1).
struct InverseDepth {
  double value = 1.0;
};

using Point3 = Eigen::Vector3d;
using Point2 = Eigen::Vector2d;

template <class T>
struct VariableTraits;  // name, toBlock, fromBlock

template <>
struct VariableTraits<Pose3> {
  static constexpr const char* kName = "Pose3";
  static void toBlock(const Pose3& value, double* block);
  static Pose3 fromBlock(const double* block);
};
template <>
struct VariableTraits<SpeedBias> {
  static constexpr const char* kName = "SpeedBias";
  static void toBlock(const SpeedBias& value, double* block);
  static SpeedBias fromBlock(const double* block);
};
template <>
struct VariableTraits<InverseDepth> {
  static constexpr const char* kName = "InverseDepth";
  static void toBlock(const InverseDepth& value, double* block) { block[0] = value.value; }
  static InverseDepth fromBlock(const double* block) { return InverseDepth{block[0]}; }
};
template <>
struct VariableTraits<Point3> {
  static constexpr const char* kName = "Point3";
  static void toBlock(const Point3& value, double* block);
  static Point3 fromBlock(const double* block) { return Point3(block[0], block[1], block[2]); }
};
template <>
struct VariableTraits<Point2> {
  static constexpr const char* kName = "Point2";
  static void toBlock(const Point2& value, double* block);
  static Point2 fromBlock(const double* block) { return Point2(block[0], block[1]); }
};

}  // namespace vipsodom
