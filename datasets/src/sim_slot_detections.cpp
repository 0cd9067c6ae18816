#include "vipsodom/datasets/sim_slot_detections.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "vipsodom/datasets/sim_random.h"

namespace vipsodom::datasets {

namespace {

// Poisson count by multiplying uniforms (Knuth); the means here are small.
int poisson(double mean, SimRandom* rng) {
  if (mean <= 0.0) return 0;
  const double limit = std::exp(-mean);
  int k = 0;
  double p = rng->uniform();
  while (p > limit) {
    ++k;
    p *= rng->uniform();
  }
  return k;
}

void checkRange(const std::string& context, const char* key, double value, double lo, double hi) {
  if (!(value >= lo && value <= hi))
    throw std::invalid_argument(context + "." + key + ": expected a value in [" +
                                std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                                std::to_string(value));
}

constexpr double kMaxDistance = 1.4142135623730951;  // √2: the image corner

}  // namespace

void SlotDetectionSimConfig::validate(const std::string& context) const {
  const double inf = INFINITY;
  checkRange(context, "sigma0_px", sigma0_px, 0.0, inf);
  checkRange(context, "sigma_growth", sigma_growth, 0.0, inf);
  checkRange(context, "hidden_corner_sigma_factor", hidden_corner_sigma_factor, 0.0, inf);
  checkRange(context, "offset_sigma_px", offset_sigma_px, 0.0, inf);
  checkRange(context, "miss_center", miss_center, 0.0, 1.0);
  checkRange(context, "miss_edge", miss_edge, 0.0, 1.0);
  checkRange(context, "miss_hidden_corner", miss_hidden_corner, 0.0, 1.0);
  checkRange(context, "false_positive_rate", false_positive_rate, 0.0, 20.0);
  checkRange(context, "occupancy_flip", occupancy_flip, 0.0, 1.0);
  checkRange(context, "confidence_true_mean", confidence_true_mean, 0.0, 1.0);
  checkRange(context, "confidence_true_sigma", confidence_true_sigma, 0.0, inf);
  checkRange(context, "confidence_false_mean", confidence_false_mean, 0.0, 1.0);
  checkRange(context, "confidence_false_sigma", confidence_false_sigma, 0.0, inf);
  checkRange(context, "confidence_min", confidence_min, 0.0, 1.0);
}

double SlotDetectionSimConfig::missProbability(double d, int hidden) const {
  const double e = std::min(d, 1.0);
  const double p = std::clamp(miss_center + (miss_edge - miss_center) * e * e, 0.0, 1.0);
  return 1.0 - (1.0 - p) * std::pow(1.0 - miss_hidden_corner, hidden);
}

double normalisedBevDistance(const perception::BevGeometry& bev, const Eigen::Vector2d& uv) {
  return (uv - bev.centerPixel()).norm() / (0.5 * bev.width());
}

SimulatedSlotDetections simulateSlotDetections(const std::vector<BevSlotObservation>& truth,
                                               const perception::BevGeometry& bev,
                                               const SlotDetectionSimConfig& config,
                                               std::uint64_t seed, bool noise_free) {
  config.validate("slot_detection");
  SimulatedSlotDetections out;
  if (noise_free) {
    for (const BevSlotObservation& t : truth) {
      BevSlotObservation d = t;
      d.slot_id = -1;
      d.slot.confidence = 1.0;
      out.detections.push_back(d);
      out.truth_ids.push_back(t.slot_id);
    }
    return out;
  }
  SimRandom rng = SimRandom::stream(seed, "bev.slot_detections");
  auto confidence = [&](double mean, double sigma) {
    return std::clamp(mean + rng.normal(sigma), config.confidence_min, 1.0);
  };
  // Corner noise and the common offset, applied in place.
  auto perturb = [&](perception::SlotDetection* s) {
    const Eigen::Vector2d offset(rng.normal(config.offset_sigma_px),
                                 rng.normal(config.offset_sigma_px));
    for (int c = 0; c < 4; ++c) {
      const double d = std::min(normalisedBevDistance(bev, s->corners_px[c]), kMaxDistance);
      double sigma = config.cornerSigmaPx(d);
      if (!s->corner_visible[c]) sigma *= config.hidden_corner_sigma_factor;
      s->corners_px[c] += offset + Eigen::Vector2d(rng.normal(sigma), rng.normal(sigma));
    }
  };
  auto flipOccupancy = [&](perception::SlotDetection* s) {
    if (!rng.bernoulli(config.occupancy_flip)) return;
    if (s->occupancy == perception::SlotOccupancy::kVacant)
      s->occupancy = perception::SlotOccupancy::kOccupied;
    else if (s->occupancy == perception::SlotOccupancy::kOccupied)
      s->occupancy = perception::SlotOccupancy::kVacant;
  };

  for (size_t begin = 0; begin < truth.size();) {
    size_t end = begin;
    while (end < truth.size() && truth[end].t == truth[begin].t) ++end;
    // True positives.
    for (size_t i = begin; i < end; ++i) {
      const BevSlotObservation& t = truth[i];
      const Eigen::Vector2d mid = 0.5 * (t.slot.corners_px[0] + t.slot.corners_px[1]);
      const int hidden = !t.slot.corner_visible[0] + !t.slot.corner_visible[1];
      if (rng.bernoulli(config.missProbability(normalisedBevDistance(bev, mid), hidden))) continue;
      BevSlotObservation d = t;
      d.slot_id = -1;
      perturb(&d.slot);
      flipOccupancy(&d.slot);
      d.slot.confidence = confidence(config.confidence_true_mean, config.confidence_true_sigma);
      out.detections.push_back(d);
      out.truth_ids.push_back(t.slot_id);
    }
    // False positives, built from a slot of this frame.
    const int n_false = poisson(config.false_positive_rate, &rng);
    for (int k = 0; k < n_false; ++k) {
      const BevSlotObservation& src = truth[begin + rng.index(static_cast<int>(end - begin))];
      BevSlotObservation d = src;
      d.slot_id = -1;
      std::array<Eigen::Vector2d, 4>& c = d.slot.corners_px;
      if (rng.bernoulli(0.5)) {
        // Merged: corner 1 (and the far corner behind it) one slot width further along.
        const Eigen::Vector2d width = c[1] - c[0];
        c[1] += width;
        c[2] += width;
      } else {
        // Mirrored: the far corners on the aisle side of the entrance line. Keep the polygon
        // order (entrance pair first, left corner first when looking into the slot).
        const Eigen::Vector2d depth3 = c[3] - c[0], depth2 = c[2] - c[1];
        std::swap(c[0], c[1]);
        c[2] = c[1] - depth3;  // behind the new right corner (the old left one)
        c[3] = c[0] - depth2;
        std::swap(d.slot.corner_visible[0], d.slot.corner_visible[1]);
      }
      // The far corners moved: the detector believes it sees them wherever they are in the image.
      for (int j = 2; j < 4; ++j) d.slot.corner_visible[j] = bev.contains(c[j]);
      perturb(&d.slot);
      d.slot.occupancy = rng.bernoulli(0.5) ? perception::SlotOccupancy::kVacant
                                            : perception::SlotOccupancy::kOccupied;
      d.slot.confidence = confidence(config.confidence_false_mean, config.confidence_false_sigma);
      out.detections.push_back(d);
      out.truth_ids.push_back(-1);
    }
    begin = end;
  }
  return out;
}

}  // namespace vipsodom::datasets
