// A synthetic bundle-adjustment scene for the reprojection factor, shared by the BA test and
// the benchmark: the left fisheye of a surround-view rig (±80° used) on a vehicle driving a
// gentle S-curve past parked cars and a wall; each point anchored (with its own 1 px noise) in
// the first keyframe that sees it and observed (1 px noise on the unit sphere, a share of
// gross outliers) in every later one. X(0) and X(n−1) start at truth: a solver holding them
// constant has its 7-DoF monocular gauge (pose and scale) fixed over the longest baseline.
#pragma once

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "vipsodom/factors/reprojection_factor.h"
#include "vipsodom/graph/factor_graph.h"
#include "vipsodom/graph/so3.h"
#include "vipsodom/graph/values.h"

namespace vipsodom::testing {

struct BundleAdjustmentSpec {
  int num_poses = 12;
  int num_points = 400;
  double focal_length_px = 460.0;
  double pixel_noise_px = 1.0;  // std. dev. of the simulated measurement noise
  double pixel_sigma_px = 1.0;  // sigma of the factors' noise model
  double outlier_share = 0.05;
  double outlier_min_px = 20.0;  // outliers are displaced by 20–80 px in a random direction
  double outlier_max_px = 80.0;
  double max_angle_deg = 80.0;  // half field of view (fisheye)
  double initial_position_noise_m = 0.10;
  double initial_rotation_noise_rad = 0.03;
  double initial_inverse_depth_error = 0.3;   // relative, uniform ±
  RobustLoss loss = RobustLoss::cauchy(2.0);  // knee at 2 sigma; outliers are ≥ 20 sigma
  unsigned seed = 1;
};

struct BundleAdjustmentProblem {
  FactorGraph graph;
  Values initial;
  std::vector<Pose3> truth;  // X(i)
  Pose3 T_b_c;
  int num_observations = 0;
  int num_outliers = 0;
};

// The left camera of a surround-view rig: camera z = body y (left), camera x = body x
// (forward), camera y = −body z (down), mounted on the left mirror.
inline Pose3 leftLookingExtrinsic() {
  Eigen::Matrix3d R_b_c;  // columns: camera axes in the body frame
  R_b_c << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  return Pose3(Eigen::Quaterniond(R_b_c), Eigen::Vector3d(2.0, 1.0, 0.9));
}

// Bearing perturbed on its tangent plane by a 2-D offset given in pixels (small-angle model of
// the pixel noise near the image centre, the same model the factor's weight assumes).
inline Eigen::Vector3d perturbBearing(const Eigen::Vector3d& bearing, const Eigen::Vector2d& px,
                                      double focal_length_px) {
  const Eigen::Matrix<double, 2, 3> B = factors::sphereTangentBasis(bearing);
  return (bearing + B.transpose() * (px / focal_length_px)).normalized();
}

inline BundleAdjustmentProblem makeBundleAdjustmentProblem(const BundleAdjustmentSpec& spec) {
  std::mt19937 rng(spec.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  BundleAdjustmentProblem problem;
  problem.T_b_c = leftLookingExtrinsic();
  const Pose3 T_c_b = problem.T_b_c.inverse();

  for (int i = 0; i < spec.num_poses; ++i) {
    const double s = 0.6 * i;  // metres along the path
    const double yaw = 0.15 * std::sin(0.4 * s);
    Pose3 T_w_b =
        Pose3::fromYaw(yaw, Eigen::Vector3d(s, 0.8 * std::sin(0.3 * s), 0.05 * std::sin(s)));
    T_w_b.rotation =
        T_w_b.rotation * so3::exp(Eigen::Vector3d(0.01 * std::sin(s), 0.02 * std::cos(s), 0));
    problem.truth.push_back(T_w_b);
  }
  const double max_cos = std::cos(spec.max_angle_deg * M_PI / 180.0);
  const NoiseModel noise = NoiseModel::isotropic(2, spec.pixel_sigma_px / spec.focal_length_px);

  int point_id = 0;
  while (point_id < spec.num_points) {
    // Points left of the path: parked cars, pillars, the wall and the floor.
    const Eigen::Vector3d p_w(-4.0 + 15.0 * uniform(rng), 3.0 + 7.0 * uniform(rng),
                              -0.5 + 3.5 * uniform(rng));
    std::vector<int> seen_by;
    std::vector<Eigen::Vector3d> bearings;
    for (int i = 0; i < spec.num_poses; ++i) {
      const Eigen::Vector3d p_c = T_c_b * (problem.truth[i].inverse() * p_w);
      if (p_c.z() < 1.0 || p_c.normalized().z() < max_cos) continue;
      seen_by.push_back(i);
      bearings.push_back(p_c.normalized());
    }
    if (seen_by.size() < 3) continue;  // keep points constrained by several keyframes
    const Key landmark = L(point_id);
    const Eigen::Vector3d p_c_anchor = T_c_b * (problem.truth[seen_by[0]].inverse() * p_w);
    const double lambda = 1.0 / p_c_anchor.norm();
    const double lambda_initial =
        lambda * (1.0 + spec.initial_inverse_depth_error * (2.0 * uniform(rng) - 1.0));
    problem.initial.insert(landmark, InverseDepth{lambda_initial});
    const Eigen::Vector3d anchor =
        perturbBearing(bearings[0], spec.pixel_noise_px * Eigen::Vector2d(gauss(rng), gauss(rng)),
                       spec.focal_length_px);
    for (std::size_t o = 1; o < seen_by.size(); ++o) {
      Eigen::Vector2d offset_px = spec.pixel_noise_px * Eigen::Vector2d(gauss(rng), gauss(rng));
      if (uniform(rng) < spec.outlier_share) {
        const double angle = 2.0 * M_PI * uniform(rng);
        const double size =
            spec.outlier_min_px + (spec.outlier_max_px - spec.outlier_min_px) * uniform(rng);
        offset_px = size * Eigen::Vector2d(std::cos(angle), std::sin(angle));
        ++problem.num_outliers;
      }
      const Eigen::Vector3d observed = perturbBearing(bearings[o], offset_px, spec.focal_length_px);
      problem.graph.add(std::make_shared<factors::ReprojectionFactor>(
          X(seen_by[0]), X(seen_by[o]), landmark, anchor, observed, problem.T_b_c, noise,
          spec.loss));
      ++problem.num_observations;
    }
    ++point_id;
  }
  for (int i = 0; i < spec.num_poses; ++i) {
    Pose3 initial = problem.truth[i];
    if (i != 0 && i != spec.num_poses - 1) {  // the two gauge poses stay at truth
      initial.translation +=
          spec.initial_position_noise_m * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
      initial.rotation =
          initial.rotation * so3::exp(spec.initial_rotation_noise_rad *
                                      Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)));
    }
    problem.initial.insert(X(i), initial);
  }
  return problem;
}

struct PoseErrors {
  double max_position_m = 0.0;
  double rms_position_m = 0.0;
  double max_rotation_rad = 0.0;
};

inline PoseErrors poseErrors(const Values& values, const std::vector<Pose3>& truth) {
  PoseErrors errors;
  double sum = 0.0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const Pose3 estimate = values.at<Pose3>(X(i));
    const double dp = (estimate.translation - truth[i].translation).norm();
    const double dr = so3::log(truth[i].rotation.conjugate() * estimate.rotation).norm();
    errors.max_position_m = std::max(errors.max_position_m, dp);
    errors.max_rotation_rad = std::max(errors.max_rotation_rad, dr);
    sum += dp * dp;
  }
  errors.rms_position_m = std::sqrt(sum / truth.size());
  return errors;
}

}  // namespace vipsodom::testing
