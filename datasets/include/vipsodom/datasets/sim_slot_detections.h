// Simulated parking-slot detections: what a BEV slot detector would report, drawn from the
// simulator's ground-truth slots of each BEV frame (Dataset::bev_slots) through an explicit
// detection model, so that the parking-slot factors see realistic, imperfect measurements.
//
// Detection model, per BEV frame and ground-truth slot (d = distance of a pixel from the BEV
// image centre divided by half the image width, as the paper's reweighting uses it; clamped
// to √2, the image corner, for corners outside the image):
//   - miss: the slot is not reported with probability
//       1 − (1 − p_c − (p_e − p_c)·min(d_s, 1)²) · (1 − p_h)^(hidden entrance corners)
//     with p_c = miss_center, p_e = miss_edge, d_s the entrance-midpoint distance and p_h =
//     miss_hidden_corner per entrance corner covered by a parked car / the ego car (IPM);
//   - corners: each corner moves by independent Gaussian pixel noise per axis with
//       σ(d) = sigma0_px · (1 + sigma_growth · d²)
//     (the IPM stretching towards the BEV border that motivates the paper's reweighting),
//     times hidden_corner_sigma_factor for a corner that is not visible (the detector
//     infers it from the slot shape); plus one common offset per detection (all four
//     corners, σ = offset_sigma_px per axis: line-width bias and stitching misalignment);
//   - visibility flags: a corner is visible when the ground truth says so (in the image and
//     not hidden), so trackers can down-weight inferred corners;
//   - occupancy: flipped (vacant ↔ occupied) with probability occupancy_flip;
//   - confidence: Gaussian around confidence_true_mean, clamped to [confidence_min, 1]
//     (detections below the detector's threshold are not reported, so the clamp is the
//     threshold);
//   - false positives: per frame with at least one ground-truth slot, a Poisson number with
//     mean false_positive_rate; each is built from a ground-truth slot of the frame the way a
//     marking-point detector goes wrong: "merged" (its entrance paired with the marking point
//     one slot width further along, spanning two slots) or "mirrored" (the right entrance
//     with the depth direction flipped into the aisle), with the same corner noise and a
//     confidence around confidence_false_mean.
// Detections are anonymous (slot_id = −1). The world slot each one comes from is returned in
// a parallel vector (−1 for a false positive) for evaluation only.
//
// Every draw comes from the SimRandom stream "bev.slot_detections" of the simulation seed,
// so the other sensors' outputs do not change when this model's settings do.
#pragma once

#include <cstdint>
#include <vector>

#include "vipsodom/datasets/dataset_format.h"
#include "vipsodom/perception/bev_geometry.h"

namespace vipsodom::datasets {

// Defaults and the source of each number: experiments/configs/sim/default.yaml
// (`slot_detection:` block); a test checks that both agree.
struct SlotDetectionSimConfig {
  double sigma0_px = 0.45;
  double sigma_growth = 1.5;
  double hidden_corner_sigma_factor = 3.0;
  double offset_sigma_px = 0.3;
  double miss_center = 0.19;
  double miss_edge = 0.40;
  double miss_hidden_corner = 0.99;
  double false_positive_rate = 0.53;
  double occupancy_flip = 0.46;
  double confidence_true_mean = 0.97;
  double confidence_true_sigma = 0.06;
  double confidence_false_mean = 0.95;
  double confidence_false_sigma = 0.08;
  double confidence_min = 0.5;

  // Throws std::invalid_argument naming the key for a value out of range.
  void validate(const std::string& context) const;
  // σ of one corner coordinate at normalised distance d (before the hidden-corner factor).
  double cornerSigmaPx(double d) const { return sigma0_px * (1.0 + sigma_growth * d * d); }
  // Miss probability of a slot whose entrance midpoint is at d, with `hidden` entrance corners.
  double missProbability(double d, int hidden) const;
};

struct SimulatedSlotDetections {
  std::vector<BevSlotObservation> detections;  // sorted by t, slot_id = −1
  std::vector<int> truth_ids;                  // parallel: world slot id, −1 = false positive
};

// Normalised distance of a BEV pixel from the image centre: |uv − centre| / (width / 2).
double normalisedBevDistance(const perception::BevGeometry& bev, const Eigen::Vector2d& uv);

// Draws the detections of every frame of `truth` (sorted by t, as Dataset::bev_slots).
// noise_free: every ground-truth slot is reported unchanged (anonymous, confidence 1), no
// false positives.
SimulatedSlotDetections simulateSlotDetections(const std::vector<BevSlotObservation>& truth,
                                               const perception::BevGeometry& bev,
                                               const SlotDetectionSimConfig& config,
                                               std::uint64_t seed, bool noise_free = false);

}  // namespace vipsodom::datasets
