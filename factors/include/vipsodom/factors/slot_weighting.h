// The paper's per-observation reweighting of parking-slot registration terms (VIPS-Odom,
// "PS Term"): slots detected far from the BEV image centre suffer more from IPM stretching
// and lens distortion, so within one keyframe k the N_k observed slots get
//
//   α_ik = N_k · exp(−d_ik) / Σ_j exp(−d_jk),   d_ik = |c_ik − c_BEV|_px / (BEV size / 2)
//
// i.e. a softmax of −d scaled so that the weights of one keyframe sum to N_k (their mean is 1:
// reweighting redistributes trust among the slots of a frame without changing the total
// weight of the PS term). α enters the cost as ρ(α_ik · eᵀ Σ⁻¹ e).
#pragma once

#include <Eigen/Core>
#include <vector>

namespace vipsodom::factors {

// α for the slots of ONE keyframe from their centre distances to the BEV centre (pixels) and
// half the BEV image size (pixels). Same order as the input; empty in, empty out. Throws
// std::invalid_argument on a negative or non-finite distance or a non-positive half size.
std::vector<double> alpha(const std::vector<double>& distances_px, double bev_half_size_px);

// Convenience: α for the slot centres (BEV pixels) of one keyframe; the distance is measured
// to `bev_centre_px`. With reweight == false every weight is 1 (the paper's ablation).
std::vector<double> slotObservationWeights(const std::vector<Eigen::Vector2d>& centres_px,
                                           const Eigen::Vector2d& bev_centre_px,
                                           double bev_half_size_px, bool reweight = true);

}  // namespace vipsodom::factors
