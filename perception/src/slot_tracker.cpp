#include "vipsodom/perception/slot_tracker.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "vipsodom/perception/hungarian.h"
#include "vipsodom/perception/polygon_iou.h"

namespace vipsodom::perception {

// ---- options ---------------------------------------------------------------------------

std::string toString(SlotAssociation association) {
  return association == SlotAssociation::kHardMatch ? "hard_match" : "sort";
}

SlotAssociation slotAssociationFromString(const std::string& text) {
  if (text == "sort") return SlotAssociation::kSort;
  if (text == "hard_match") return SlotAssociation::kHardMatch;
  throw std::invalid_argument("unknown slot association '" + text +
                              "'; accepted: sort, hard_match");
}

void SlotTrackerOptions::validate() const {
  auto require = [](bool ok, const std::string& key, const std::string& expected) {
    if (!ok) throw std::invalid_argument("slot tracker option " + key + ": expected " + expected);
  };
  require(min_iou > 0.0 && min_iou <= 1.0, "min_iou", "a value in (0, 1]");
  require(max_age >= 0, "max_age", "an integer >= 0");
  require(min_hits >= 1, "min_hits", "an integer >= 1");
  require(corner_sigma_m > 0.0, "corner_sigma_m", "a positive value");
  require(hidden_corner_sigma_m > 0.0, "hidden_corner_sigma_m", "a positive value");
  require(drift_sigma_m_per_sqrt_s >= 0.0, "drift_sigma_m_per_sqrt_s", "a value >= 0");
  require(shape_sigma_m_per_sqrt_s >= 0.0, "shape_sigma_m_per_sqrt_s", "a value >= 0");
  require(same_slot_distance_m > 0.0, "same_slot_distance_m", "a positive value");
  require(new_slot_distance_m >= same_slot_distance_m, "new_slot_distance_m",
          "a value >= same_slot_distance_m");
}

namespace {

template <typename T>
T readValue(const YAML::Node& value, const std::string& context, const std::string& key,
            const std::string& expected) {
  try {
    return value.as<T>();
  } catch (const YAML::Exception&) {
    std::ostringstream msg;
    msg << context << ": key '" << key << "'";
    if (value.Mark().line >= 0) msg << " (line " << value.Mark().line + 1 << ")";
    msg << ": expected " << expected;
    throw std::invalid_argument(msg.str());
  }
}

}  // namespace

SlotTrackerOptions SlotTrackerOptions::fromYaml(const YAML::Node& node,
                                                const std::string& context) {
  SlotTrackerOptions options;
  if (!node || node.IsNull()) return options;
  if (!node.IsMap()) throw std::invalid_argument(context + ": expected a map of options");
  for (const auto& entry : node) {
    const std::string key = entry.first.as<std::string>();
    const YAML::Node& value = entry.second;
    auto real = [&](double& field) { field = readValue<double>(value, context, key, "a number"); };
    auto integer = [&](int& field) { field = readValue<int>(value, context, key, "an integer"); };
    if (key == "association") {
      const std::string text = readValue<std::string>(value, context, key, "a string");
      try {
        options.association = slotAssociationFromString(text);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(context + ": key 'association': " + e.what());
      }
    } else if (key == "min_iou") {
      real(options.min_iou);
    } else if (key == "max_age") {
      integer(options.max_age);
    } else if (key == "min_hits") {
      integer(options.min_hits);
    } else if (key == "corner_sigma_m") {
      real(options.corner_sigma_m);
    } else if (key == "hidden_corner_sigma_m") {
      real(options.hidden_corner_sigma_m);
    } else if (key == "drift_sigma_m_per_sqrt_s") {
      real(options.drift_sigma_m_per_sqrt_s);
    } else if (key == "shape_sigma_m_per_sqrt_s") {
      real(options.shape_sigma_m_per_sqrt_s);
    } else if (key == "same_slot_distance_m") {
      real(options.same_slot_distance_m);
    } else if (key == "new_slot_distance_m") {
      real(options.new_slot_distance_m);
    } else if (key == "suppress_overlapping_births") {
      options.suppress_overlapping_births = readValue<bool>(value, context, key, "true or false");
    } else if (key == "persistent_map") {
      options.persistent_map = readValue<bool>(value, context, key, "true or false");
    } else {
      throw std::invalid_argument(
          context + ": unknown key '" + key +
          "'; accepted: association, min_iou, max_age, min_hits, corner_sigma_m, "
          "hidden_corner_sigma_m, drift_sigma_m_per_sqrt_s, shape_sigma_m_per_sqrt_s, "
          "suppress_overlapping_births, "
          "same_slot_distance_m, new_slot_distance_m, persistent_map");
    }
  }
  try {
    options.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(context + ": " + e.what());
  }
  return options;
}

std::string SlotTrackerOptions::describe() const {
  std::ostringstream out;
  out << "association: " << toString(association) << "\n"
      << "min_iou: " << min_iou << "\n"
      << "max_age: " << max_age << "\n"
      << "min_hits: " << min_hits << "\n"
      << "corner_sigma_m: " << corner_sigma_m << "\n"
      << "hidden_corner_sigma_m: " << hidden_corner_sigma_m << "\n"
      << "drift_sigma_m_per_sqrt_s: " << drift_sigma_m_per_sqrt_s << "\n"
      << "shape_sigma_m_per_sqrt_s: " << shape_sigma_m_per_sqrt_s << "\n"
      << "suppress_overlapping_births: " << (suppress_overlapping_births ? "true" : "false") << "\n"
      << "same_slot_distance_m: " << same_slot_distance_m << "\n"
      << "new_slot_distance_m: " << new_slot_distance_m << "\n"
      << "persistent_map: " << (persistent_map ? "true" : "false") << "\n";
  return out.str();
}

std::unique_ptr<SlotAssociator> makeSlotAssociator(const SlotTrackerOptions& options) {
  options.validate();
  if (options.association == SlotAssociation::kHardMatch) {
    return std::make_unique<HardMatchAssociator>(options);
  }
  return std::make_unique<SortSlotTracker>(options);
}

// ---- corner order ----------------------------------------------------------------------

MetricSlot alignCornerOrder(const MetricSlot& detection, const MetricSlot& reference) {
  static constexpr int kMirror[4] = {1, 0, 3, 2};
  double direct = 0.0;
  double mirrored = 0.0;
  for (int k = 0; k < 4; ++k) {
    direct += (detection.corners[k] - reference.corners[k]).squaredNorm();
    mirrored += (detection.corners[kMirror[k]] - reference.corners[k]).squaredNorm();
  }
  if (mirrored >= direct) return detection;
  MetricSlot out = detection;
  for (int k = 0; k < 4; ++k) {
    out.corners[k] = detection.corners[kMirror[k]];
    out.corner_visible[k] = detection.corner_visible[kMirror[k]];
  }
  return out;
}

MetricSlot completeHiddenFarCorners(const MetricSlot& slot, double depth_m) {
  if (slot.corner_visible[2] || slot.corner_visible[3]) return slot;
  const Eigen::Vector2d entrance = slot.corners[1] - slot.corners[0];
  if (entrance.norm() < 1e-6) return slot;
  Eigen::Vector2d normal = Eigen::Vector2d(-entrance.y(), entrance.x()).normalized();
  const Eigen::Vector2d far_mid = 0.5 * (slot.corners[2] + slot.corners[3]);
  const Eigen::Vector2d entrance_mid = 0.5 * (slot.corners[0] + slot.corners[1]);
  if ((far_mid - entrance_mid).dot(normal) < 0.0) normal = -normal;
  MetricSlot out = slot;
  out.corners[2] = slot.corners[1] + depth_m * normal;
  out.corners[3] = slot.corners[0] + depth_m * normal;
  return out;
}

// ---- SORT ------------------------------------------------------------------------------

namespace {
using Vector8 = Eigen::Matrix<double, 8, 1>;
using Matrix8 = Eigen::Matrix<double, 8, 8>;

Vector8 stack(const MetricSlot& slot) {
  Vector8 x;
  for (int k = 0; k < 4; ++k) x.segment<2>(2 * k) = slot.corners[k];
  return x;
}

Matrix8 measurementCovariance(const MetricSlot& slot, const SlotTrackerOptions& options) {
  Vector8 variances;
  for (int k = 0; k < 4; ++k) {
    const double sigma =
        slot.corner_visible[k] ? options.corner_sigma_m : options.hidden_corner_sigma_m;
    variances.segment<2>(2 * k).setConstant(sigma * sigma);
  }
  return variances.asDiagonal();
}

// Per second: the common (rigid) drift couples all corners, shape noise is independent.
Matrix8 processCovariancePerSecond(const SlotTrackerOptions& options) {
  const double drift = options.drift_sigma_m_per_sqrt_s * options.drift_sigma_m_per_sqrt_s;
  const double shape = options.shape_sigma_m_per_sqrt_s * options.shape_sigma_m_per_sqrt_s;
  Matrix8 q = shape * Matrix8::Identity();
  for (int a = 0; a < 4; ++a) {
    for (int b = 0; b < 4; ++b) q.block<2, 2>(2 * a, 2 * b) += drift * Eigen::Matrix2d::Identity();
  }
  return q;
}
}  // namespace

struct SortSlotTracker::Track {
  int public_id = -1;
  Vector8 x = Vector8::Zero();  // the four world-frame corners
  Matrix8 P = Matrix8::Identity();
  MetricSlot last_detection;  // type, occupancy, visibility of the latest match
  int hits = 0;
  int frames_since_update = 0;
  double first_seen_s = 0.0;
  double last_seen_s = 0.0;
  double last_predict_s = 0.0;

  MetricSlot slot() const {
    MetricSlot s = last_detection;
    for (int k = 0; k < 4; ++k) s.corners[k] = x.segment<2>(2 * k);
    return s;
  }
};

SortSlotTracker::SortSlotTracker(const SlotTrackerOptions& options) : options_(options) {
  options_.validate();
}

SortSlotTracker::~SortSlotTracker() = default;

void SortSlotTracker::predictAll(double t_s) {
  const Matrix8 q = processCovariancePerSecond(options_);
  for (std::vector<Track>* list : {&tracks_, &stored_}) {
    for (Track& track : *list) {
      const double dt = t_s - track.last_predict_s;
      if (dt > 0.0) track.P += dt * q;
      track.last_predict_s = t_s;
    }
  }
}

bool SortSlotTracker::overlapsAnyTrack(const MetricSlot& detection) const {
  for (const Track& track : tracks_) {
    if (slotIoU(detection, track.slot()) >= options_.min_iou) return true;
  }
  return false;
}

int SortSlotTracker::publicIdOf(Track& track) {
  if (track.public_id < 0 && track.hits >= options_.min_hits) track.public_id = next_public_id_++;
  return track.public_id;
}

std::vector<int> SortSlotTracker::matchToTracks(const std::vector<MetricSlot>& detections,
                                                const std::vector<int>& detection_indices,
                                                std::vector<Track>& tracks, double t_s) {
  std::vector<int> track_of_detection(detection_indices.size(), -1);
  if (detection_indices.empty() || tracks.empty()) return track_of_detection;
  std::vector<MetricSlot> predicted;
  predicted.reserve(tracks.size());
  for (const Track& track : tracks) predicted.push_back(track.slot());

  Eigen::MatrixXd cost(detection_indices.size(), tracks.size());
  for (size_t d = 0; d < detection_indices.size(); ++d) {
    for (size_t j = 0; j < tracks.size(); ++j) {
      const double iou = slotIoU(detections[detection_indices[d]], predicted[j]);
      // Gating before the assignment (rather than SORT's filtering after it) lets the
      // solver use the best admissible pair instead of losing a row to a rejected one.
      cost(d, j) = iou >= options_.min_iou ? 1.0 - iou : kForbiddenCost;
    }
  }
  const AssignmentResult assignment = solveAssignment(cost);
  for (size_t d = 0; d < detection_indices.size(); ++d) {
    const int j = assignment.row_to_col[d];
    if (j < 0) continue;
    Track& track = tracks[j];
    const MetricSlot z = alignCornerOrder(detections[detection_indices[d]], predicted[j]);
    const Matrix8 S = track.P + measurementCovariance(z, options_);
    const Matrix8 K = S.ldlt().solve(track.P).transpose();  // P S⁻¹ (P, S symmetric)
    track.x += K * (stack(z) - track.x);
    const Matrix8 P = (Matrix8::Identity() - K) * track.P;
    track.P = 0.5 * (P + P.transpose());
    track.last_detection = z;
    ++track.hits;
    track.frames_since_update = 0;
    track.last_seen_s = t_s;
    track_of_detection[d] = j;
  }
  return track_of_detection;
}

std::vector<int> SortSlotTracker::associate(const std::vector<MetricSlot>& detections_w,
                                            double t_s) {
  if (started_ && t_s < last_t_s_) {
    throw std::invalid_argument("SortSlotTracker::associate: time went backwards (" +
                                std::to_string(t_s) + " s after " + std::to_string(last_t_s_) +
                                " s)");
  }
  started_ = true;
  last_t_s_ = t_s;
  predictAll(t_s);

  std::vector<int> ids(detections_w.size(), -1);
  std::vector<int> all(detections_w.size());
  for (size_t d = 0; d < all.size(); ++d) all[d] = static_cast<int>(d);

  std::vector<char> track_matched(tracks_.size(), 0);
  const std::vector<int> matched = matchToTracks(detections_w, all, tracks_, t_s);
  std::vector<int> unmatched;
  for (size_t d = 0; d < matched.size(); ++d) {
    if (matched[d] >= 0) {
      track_matched[matched[d]] = 1;
      ids[d] = publicIdOf(tracks_[matched[d]]);
    } else {
      unmatched.push_back(static_cast<int>(d));
    }
  }
  for (size_t j = 0; j < tracks_.size(); ++j) {
    if (!track_matched[j]) ++tracks_[j].frames_since_update;
  }

  // Detections no active track took may be slots of the persistent map seen again.
  if (options_.persistent_map && !unmatched.empty() && !stored_.empty()) {
    const std::vector<int> revived = matchToTracks(detections_w, unmatched, stored_, t_s);
    std::vector<int> still_unmatched;
    std::vector<char> revive(stored_.size(), 0);
    for (size_t u = 0; u < unmatched.size(); ++u) {
      if (revived[u] < 0) {
        still_unmatched.push_back(unmatched[u]);
        continue;
      }
      ids[unmatched[u]] = stored_[revived[u]].public_id;
      revive[revived[u]] = 1;
    }
    std::vector<Track> kept;
    for (size_t j = 0; j < stored_.size(); ++j) {
      (revive[j] ? tracks_ : kept).push_back(std::move(stored_[j]));
    }
    stored_ = std::move(kept);
    unmatched = std::move(still_unmatched);
  }

  // Most confident first, so that of two duplicate detections the better one is kept.
  std::stable_sort(unmatched.begin(), unmatched.end(), [&](int a, int b) {
    return detections_w[a].confidence > detections_w[b].confidence;
  });
  for (int d : unmatched) {
    if (options_.suppress_overlapping_births && overlapsAnyTrack(detections_w[d])) continue;
    Track track;
    track.x = stack(detections_w[d]);
    track.P = measurementCovariance(detections_w[d], options_);
    track.last_detection = detections_w[d];
    track.hits = 1;
    track.first_seen_s = track.last_seen_s = track.last_predict_s = t_s;
    ids[d] = publicIdOf(track);
    tracks_.push_back(std::move(track));
  }

  std::vector<Track> alive;
  alive.reserve(tracks_.size());
  for (Track& track : tracks_) {
    if (track.frames_since_update <= options_.max_age) {
      alive.push_back(std::move(track));
    } else if (options_.persistent_map && track.public_id >= 0) {
      stored_.push_back(std::move(track));
    }
  }
  tracks_ = std::move(alive);
  return ids;
}

SlotTrack SortSlotTracker::toSlotTrack(const Track& track, bool in_view) const {
  SlotTrack out;
  out.id = track.public_id;
  out.slot_w = track.slot();
  out.hits = track.hits;
  out.frames_since_update = track.frames_since_update;
  out.first_seen_s = track.first_seen_s;
  out.last_seen_s = track.last_seen_s;
  out.in_view = in_view;
  return out;
}

std::vector<SlotTrack> SortSlotTracker::activeTracks() const {
  std::vector<SlotTrack> out;
  for (const Track& track : tracks_) {
    if (track.public_id >= 0) out.push_back(toSlotTrack(track, true));
  }
  return out;
}

std::vector<SlotTrack> SortSlotTracker::mapTracks() const {
  std::vector<SlotTrack> out = activeTracks();
  for (const Track& track : stored_) out.push_back(toSlotTrack(track, false));
  std::sort(out.begin(), out.end(),
            [](const SlotTrack& a, const SlotTrack& b) { return a.id < b.id; });
  return out;
}

// ---- hard match ------------------------------------------------------------------------

HardMatchAssociator::HardMatchAssociator(const SlotTrackerOptions& options) : options_(options) {
  options_.validate();
}

std::vector<int> HardMatchAssociator::associate(const std::vector<MetricSlot>& detections_w,
                                                double t_s) {
  const size_t num_existing = slots_.size();
  std::vector<int> ids(detections_w.size(), -1);
  struct Candidate {
    double distance;
    size_t detection;
    size_t slot;
  };
  std::vector<Candidate> close;
  std::vector<double> nearest(detections_w.size(), std::numeric_limits<double>::infinity());
  for (size_t d = 0; d < detections_w.size(); ++d) {
    const Eigen::Vector2d c = detections_w[d].center();
    for (size_t s = 0; s < num_existing; ++s) {
      const double distance = (c - slots_[s].track.slot_w.center()).norm();
      nearest[d] = std::min(nearest[d], distance);
      if (distance < options_.same_slot_distance_m) close.push_back({distance, d, s});
    }
  }
  // One detection per slot and frame, closest pairs first.
  std::sort(close.begin(), close.end(),
            [](const Candidate& a, const Candidate& b) { return a.distance < b.distance; });
  std::vector<char> slot_taken(num_existing, 0);
  std::vector<char> detection_done(detections_w.size(), 0);
  for (const Candidate& c : close) {
    if (slot_taken[c.slot] || detection_done[c.detection]) continue;
    slot_taken[c.slot] = detection_done[c.detection] = 1;
    MapSlot& slot = slots_[c.slot];
    const MetricSlot z = alignCornerOrder(detections_w[c.detection], slot.track.slot_w);
    ++slot.track.hits;
    for (int k = 0; k < 4; ++k) {
      slot.corner_sum[k] += z.corners[k];
      slot.track.slot_w.corners[k] = slot.corner_sum[k] / slot.track.hits;
    }
    slot.track.slot_w.type = z.type;
    slot.track.slot_w.occupancy = z.occupancy;
    slot.track.last_seen_s = t_s;
    slot.track.frames_since_update = 0;
    ids[c.detection] = slot.track.id;
  }
  for (size_t s = 0; s < num_existing; ++s) {
    if (!slot_taken[s]) ++slots_[s].track.frames_since_update;
  }
  for (size_t d = 0; d < detections_w.size(); ++d) {
    if (detection_done[d] || nearest[d] <= options_.new_slot_distance_m) continue;
    MapSlot slot;
    slot.track.id = static_cast<int>(slots_.size());
    slot.track.slot_w = detections_w[d];
    slot.track.hits = 1;
    slot.track.first_seen_s = slot.track.last_seen_s = t_s;
    slot.corner_sum = detections_w[d].corners;
    slots_.push_back(slot);
    ids[d] = slot.track.id;
  }
  return ids;
}

std::vector<SlotTrack> HardMatchAssociator::activeTracks() const {
  std::vector<SlotTrack> out;
  out.reserve(slots_.size());
  for (const MapSlot& slot : slots_) out.push_back(slot.track);
  return out;
}

// ---- frames ----------------------------------------------------------------------------

MetricSlot slotToBody(const SlotDetection& detection, const BevPixelToBody& bev_to_body) {
  MetricSlot slot;
  for (int k = 0; k < 4; ++k) slot.corners[k] = bev_to_body(detection.corners_px[k]);
  slot.type = detection.type;
  slot.occupancy = detection.occupancy;
  slot.corner_visible = detection.corner_visible;
  slot.confidence = detection.confidence;
  return slot;
}

MetricSlot transformSlot(const Eigen::Isometry2d& T_w_b, const MetricSlot& slot_b) {
  MetricSlot slot_w = slot_b;
  for (int k = 0; k < 4; ++k) slot_w.corners[k] = T_w_b * slot_b.corners[k];
  return slot_w;
}

MetricSlot transformSlot(const Eigen::Isometry3d& T_w_b, const MetricSlot& slot_b,
                         double ground_z_b) {
  MetricSlot slot_w = slot_b;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d p_b(slot_b.corners[k].x(), slot_b.corners[k].y(), ground_z_b);
    slot_w.corners[k] = (T_w_b * p_b).head<2>();
  }
  return slot_w;
}

const StampedPose& nearestPose(const std::vector<StampedPose>& keyframes, double t_s) {
  if (keyframes.empty()) {
    throw std::invalid_argument("nearestPose: no keyframe pose available to place slots at t = " +
                                std::to_string(t_s) + " s");
  }
  const StampedPose* best = &keyframes.front();
  for (const StampedPose& pose : keyframes) {
    if (std::abs(pose.t_s - t_s) < std::abs(best->t_s - t_s)) best = &pose;
  }
  return *best;
}

std::vector<MetricSlot> slotsToWorld(const std::vector<MetricSlot>& slots_b,
                                     const std::vector<StampedPose>& keyframes, double t_s,
                                     double ground_z_b) {
  std::vector<MetricSlot> slots_w;
  if (slots_b.empty()) return slots_w;
  const StampedPose& pose = nearestPose(keyframes, t_s);
  slots_w.reserve(slots_b.size());
  for (const MetricSlot& slot : slots_b) {
    slots_w.push_back(transformSlot(pose.T_w_b, slot, ground_z_b));
  }
  return slots_w;
}

}  // namespace vipsodom::perception
