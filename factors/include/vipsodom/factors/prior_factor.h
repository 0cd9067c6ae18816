// Priors: a Pose3 prior with residual [p − p0; Log(q0⁻¹ q)] and a prior on any Euclidean
// variable type (SpeedBias, Point3, Point2, InverseDepth) with residual x − x0.
// Both are kind "prior"; the YAML spec chooses the variable type.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

#include "vipsodom/graph/factor.h"
#include "vipsodom/graph/factor_registry.h"

namespace vipsodom::factors {

class Pose3PriorFactor : public Factor {
 public:
  Pose3PriorFactor(Key key, const Pose3& prior, NoiseModel noise,
                   RobustLoss loss = RobustLoss::none());
  std::string kind() const override { return "prior"; }
  std::vector<std::string> variableTypes() const override { return {"Pose3"}; }
  bool evaluateUnwhitened(double const* const* parameters, double* residual,
                          double** jacobians) const override;
  const Pose3& prior() const { return prior_; }

 private:
  Pose3 prior_;
};

// The 4-DoF gauge of visual-inertial odometry on one pose: position and yaw about the world
// z axis held at `prior`, roll and pitch free (gravity makes them observable). Residual
// [p − p0; e_zᵀ R0 Log(R0ᵀ R)] (the world-frame rotation error's vertical component). Kind
// "prior"; the window holds the oldest frame with it when no marginalization prior does.
class PositionYawPriorFactor : public Factor {
 public:
  PositionYawPriorFactor(Key key, const Pose3& prior, NoiseModel noise);
  std::string kind() const override { return "prior"; }
  std::vector<std::string> variableTypes() const override { return {"Pose3"}; }
  bool evaluateUnwhitened(double const* const* parameters, double* residual,
                          double** jacobians) const override;

 private:
  Pose3 prior_;
};

class EuclideanPriorFactor : public Factor {
 public:
  // `type_name` must be a registered Euclidean type whose size equals prior.size().
  EuclideanPriorFactor(Key key, std::string type_name, Eigen::VectorXd prior, NoiseModel noise,
                       RobustLoss loss = RobustLoss::none());
  std::string kind() const override { return "prior"; }
  std::vector<std::string> variableTypes() const override { return {type_name_}; }
  bool evaluateUnwhitened(double const* const* parameters, double* residual,
                          double** jacobians) const override;

 private:
  std::string type_name_;
  Eigen::VectorXd prior_;
};

// Registry descriptor. Spec: {keys: [x0], type: Pose3 | SpeedBias | Point3 | Point2 |
// InverseDepth, measurement: {translation, rotation_xyzw} for Pose3 or a list otherwise,
// noise: {sigma | sigmas | covariance}, loss: {type, scale}}.
FactorKind priorKind();

}  // namespace vipsodom::factors
