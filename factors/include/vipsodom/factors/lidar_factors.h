// LOAM residuals (Zhang & Singh, "LOAM: Lidar Odometry and Mapping in Real-time", RSS 2014, and
// its A-LOAM re-implementation on Ceres): a LiDAR feature point p_s (source frame) mapped into
// the target frame by the Pose3 variable T_t_s, against
//   lidar_edge   the line through a_t and b_t (two map or previous-scan edge points):
//                r = ((p − a) × (p − b)) / ‖a − b‖ with p = T_t_s · p_s, a 3-vector whose norm
//                is the point's distance from the line (A-LOAM's LidarEdgeFactor);
//   lidar_plane  the plane n_t · x + d = 0 (unit n_t): r = n_t · p + d, the signed distance.
// Residuals are metres; the noise model (whitening) and the robust loss (LOAM: Huber) come from
// the config like for every factor. Analytic Jacobians: ∂p/∂t = I, ∂p/∂θ = −R [p_s]× for the
// right perturbation R Exp(θ).
#pragma once

#include <Eigen/Core>

#include "vipsodom/graph/factor.h"
#include "vipsodom/graph/factor_registry.h"

namespace vipsodom::factors {

class LidarEdgeFactor : public Factor {
 public:
  // Throws std::invalid_argument when a and b coincide or the noise model is not 3-D.
  LidarEdgeFactor(Key T_t_s, const Eigen::Vector3d& p_s, const Eigen::Vector3d& a_t,
                  const Eigen::Vector3d& b_t, NoiseModel noise,
                  RobustLoss loss = RobustLoss::none());
  std::string kind() const override { return "lidar_edge"; }
  std::vector<std::string> variableTypes() const override { return {"Pose3"}; }
  bool evaluateUnwhitened(double const* const* parameters, double* residual,
                          double** jacobians) const override;

 private:
  Eigen::Vector3d p_s_, a_t_, b_t_;
};

class LidarPlaneFactor : public Factor {
 public:
  // n_t is normalized here; throws std::invalid_argument for a zero normal or a noise model that
  // is not 1-D.
  LidarPlaneFactor(Key T_t_s, const Eigen::Vector3d& p_s, const Eigen::Vector3d& n_t, double d,
                   NoiseModel noise, RobustLoss loss = RobustLoss::none());
  std::string kind() const override { return "lidar_plane"; }
  std::vector<std::string> variableTypes() const override { return {"Pose3"}; }
  bool evaluateUnwhitened(double const* const* parameters, double* residual,
                          double** jacobians) const override;

 private:
  Eigen::Vector3d p_s_, n_t_;
  double d_ = 0.0;
};

// Registry descriptors. Specs:
//   lidar_edge:  {keys: [x0], point: [x, y, z], line_a: [..], line_b: [..], noise, loss}
//   lidar_plane: {keys: [x0], point: [x, y, z], normal: [..], offset: d, noise, loss}
FactorKind lidarEdgeKind();
FactorKind lidarPlaneKind();

}  // namespace vipsodom::factors
