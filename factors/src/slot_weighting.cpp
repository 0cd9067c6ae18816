#include "vipsodom/factors/slot_weighting.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace vipsodom::factors {

std::vector<double> alpha(const std::vector<double>& distances_px, double bev_half_size_px) {
  if (!(bev_half_size_px > 0.0) || !std::isfinite(bev_half_size_px)) {
    throw std::invalid_argument("slot alpha: BEV half size must be > 0 px, got " +
                                std::to_string(bev_half_size_px));
  }
  std::vector<double> normalized;
  normalized.reserve(distances_px.size());
  for (std::size_t i = 0; i < distances_px.size(); ++i) {
    const double d = distances_px[i];
    if (!(d >= 0.0) || !std::isfinite(d)) {
      throw std::invalid_argument("slot alpha: distance #" + std::to_string(i) +
                                  " must be finite and >= 0 px, got " + std::to_string(d));
    }
    normalized.push_back(d / bev_half_size_px);
  }
  if (normalized.empty()) return {};
  // Shifting every d by the smallest one leaves the ratio unchanged and keeps exp() in range.
  const double d_min = *std::min_element(normalized.begin(), normalized.end());
  double sum = 0.0;
  for (double& d : normalized) {
    d = std::exp(-(d - d_min));
    sum += d;
  }
  const double n = static_cast<double>(normalized.size());
  for (double& w : normalized) w = n * w / sum;
  return normalized;
}

std::vector<double> slotObservationWeights(const std::vector<Eigen::Vector2d>& centres_px,
                                           const Eigen::Vector2d& bev_centre_px,
                                           double bev_half_size_px, bool reweight) {
  if (!reweight) return std::vector<double>(centres_px.size(), 1.0);
  std::vector<double> distances;
  distances.reserve(centres_px.size());
  for (const auto& c : centres_px) distances.push_back((c - bev_centre_px).norm());
  return alpha(distances, bev_half_size_px);
}

}  // namespace vipsodom::factors
