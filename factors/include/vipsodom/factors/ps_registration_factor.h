// Weighted parking-slot (PS) registration (the paper's PS term, ARCHITECTURE.md §4).
//
// Centre variant (the paper's): slot i's state O_i is its centre in the world frame, a
// `Point3`; keyframe k observes the centre as L_ik in its body frame (from the BEV detection,
// lifted onto the ground plane at the calibrated height). Residual (3-D, metres)
//
//   e = T_w_bk · L_ik − O_i,          cost ρ(α_ik · eᵀ Σ⁻¹ e)
//
// with ρ Cauchy and α_ik from slot_weighting.h (applied as NoiseModel::scaled(α)).
// Why Point3 rather than Point2 with a fixed height: the world origin is the first IMU pose,
// not the floor, and parking garages have ramps and levels, so the ground height in the world
// is not known a priori. A Point3 keeps the residual exactly the paper's T·L − O, and
// `sigma_z` lets the (less reliable, flat-ground-assumption) vertical component be weighted
// separately.
//
// Corner variant (`use_corners: true`, beyond the paper): the slot state is a planar pose
// stored as a `Point3` (x, y, yaw) — slots are markings on the floor, so 3 DOF suffice and
// the variable stays Euclidean (yaw enters only through sin/cos, so wrap-around is harmless).
// The slot's shape is fixed per factor as its four corners s_c in the slot frame (origin at
// the centre, x along the entrance corners 0→1; see slotFrameFromCorners()). Residual (8-D)
//
//   e_c = [T_w_bk · C_ik,c]_xy − (o_xy + R(yaw) s_c),   c = 0..3
//
// This also constrains the vehicle's heading from a single slot. The two variants use
// different variable types for S(i), so a run uses one or the other.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "vipsodom/graph/factor.h"
#include "vipsodom/graph/factor_registry.h"

namespace YAML {
class Node;
}

namespace vipsodom::factors {

// Block `factors.ps_registration` of a method config:
//   ps_registration: {enabled: true, sigma: 0.1, sigma_z: 0.1, loss: {type: cauchy, scale: 1},
//                     reweight: true, use_corners: false}
struct PsRegistrationConfig {
  bool enabled = true;
  double sigma = 0.1;    // m, horizontal (x, y) sigma of a slot centre / corner
  double sigma_z = 0.1;  // m, vertical sigma of the centre variant (defaults to sigma)
  RobustLoss loss = RobustLoss::cauchy(1.0);  // scale in whitened units (sigmas)
  bool reweight = true;                       // α from the paper; false gives α = 1
  bool use_corners = false;                   // 8-D corner residual on a planar slot pose

  // Missing keys keep their defaults (sigma_z follows sigma when only sigma is given);
  // unknown keys and bad values throw std::invalid_argument naming context + key.
  static PsRegistrationConfig fromYaml(const YAML::Node& node,
                                       const std::string& context = "factors.ps_registration");
  // diag(sigma, sigma, sigma_z) (centre) or isotropic 8-D sigma (corners), information × α.
  NoiseModel centreNoise(double alpha) const;
  NoiseModel cornerNoise(double alpha) const;
};

class PsRegistrationFactor : public Factor {
 public:
  // keys {pose (Pose3 T_w_b), slot (Point3 O_i)}; centre_b = L_ik in the body frame.
  PsRegistrationFactor(Key pose, Key slot, const Eigen::Vector3d& centre_b, NoiseModel noise,
                       RobustLoss loss = RobustLoss::cauchy(1.0));

  std::string kind() const override { return "ps_registration"; }
  std::vector<std::string> variableTypes() const override { return {"Pose3", "Point3"}; }
  bool evaluateUnwhitened(double const* const* parameters, double* residual,
                          double** jacobians) const override;
  const Eigen::Vector3d& centreInBody() const { return centre_b_; }

 private:
  Eigen::Vector3d centre_b_;
};

class PsCornerRegistrationFactor : public Factor {
 public:
  // keys {pose (Pose3 T_w_b), slot (Point3 planar pose (x, y, yaw))}; corners_b = the four
  // observed corners in the body frame, corners_s = the slot's shape in its own frame (same
  // corner order).
  PsCornerRegistrationFactor(Key pose, Key slot, const std::array<Eigen::Vector3d, 4>& corners_b,
                             const std::array<Eigen::Vector2d, 4>& corners_s, NoiseModel noise,
                             RobustLoss loss = RobustLoss::cauchy(1.0));

  std::string kind() const override { return "ps_registration"; }
  std::vector<std::string> variableTypes() const override { return {"Pose3", "Point3"}; }
  bool evaluateUnwhitened(double const* const* parameters, double* residual,
                          double** jacobians) const override;

 private:
  std::array<Eigen::Vector3d, 4> corners_b_;
  std::array<Eigen::Vector2d, 4> corners_s_;
};

// Planar slot frame from four corners in any planar frame f (entrance pair first): origin at
// the corners' mean, x axis along corner 0 → corner 1. Returns the pose (x, y, yaw) of the
// slot in f and writes the corners in the slot frame (the shape) to *corners_s.
Eigen::Vector3d slotFrameFromCorners(const std::array<Eigen::Vector2d, 4>& corners_f,
                                     std::array<Eigen::Vector2d, 4>* corners_s);

// Creates either variant from a YAML spec (the registry's from_yaml):
//   centre:  {keys: [x3, s1], centre_b: [x, y, z], alpha: 1.0, sigma: 0.1, sigma_z: 0.1,
//             loss: {type: cauchy, scale: 1.0}}
//   corners: {keys: [x3, s1], corners_b: [[x, y, z] x4], corners_s: [[x, y] x4], alpha,
//             sigma, loss}
// `noise: {sigma | sigmas | covariance}` may replace sigma/sigma_z (α still applies).
std::shared_ptr<Factor> psRegistrationFromYaml(const YAML::Node& spec);

// Registry descriptor of the kind "ps_registration".
FactorKind psRegistrationKind();

}  // namespace vipsodom::factors
