// Relative-pose factor between two Pose3 variables (odometry, loop closures):
// residual [R_m⁻¹ (R_i⁻¹ (p_j − p_i) − p_m); Log(q_m⁻¹ q_i⁻¹ q_j)], measurement T_i_j = T_m.
#pragma once

#include <memory>
#include <string>

#include "vipsodom/graph/factor.h"
#include "vipsodom/graph/factor_registry.h"

namespace vipsodom::factors {

class Pose3BetweenFactor : public Factor {
 public:
  Pose3BetweenFactor(Key key_i, Key key_j, const Pose3& T_i_j, NoiseModel noise,
                     RobustLoss loss = RobustLoss::none());
  std::string kind() const override { return "between"; }
  std::vector<std::string> variableTypes() const override { return {"Pose3", "Pose3"}; }
  bool evaluateUnwhitened(double const* const* parameters, double* residual,
                          double** jacobians) const override;
  const Pose3& measured() const { return T_i_j_; }

 private:
  Pose3 T_i_j_;
};

// Spec: {keys: [x0, x1], measurement: {translation, rotation_xyzw}, noise, loss}.
FactorKind betweenKind();

}  // namespace vipsodom::factors
