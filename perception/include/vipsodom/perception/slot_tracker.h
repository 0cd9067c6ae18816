// Parking-slot management: gives every detected slot a stable id across frames.
//
// Two associators behind one interface, chosen by `association: sort | hard_match`:
//  - SortSlotTracker (the paper's §III-C "PS Management", after SORT): one Kalman filter
//    per slot on its four world-frame corners, cost = 1 − polygon IoU between detections
//    and predicted tracks, Hungarian assignment, IoU gate 0.3, max_age / min_hits.
//  - HardMatchAssociator (VISSLAM's policy, the paper's baseline of Tab. comparison_PS):
//    nearest averaged slot centre < th1 → same slot, > th2 → new slot, else discarded.
// Input is one frame of detections already in the world frame (see slotsToWorld()).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "vipsodom/perception/parking_slot.h"

namespace YAML {
class Node;
}

namespace vipsodom::perception {

enum class SlotAssociation { kSort, kHardMatch };

std::string toString(SlotAssociation association);
// Throws std::invalid_argument naming the accepted values (sort, hard_match).
SlotAssociation slotAssociationFromString(const std::string& text);

struct SlotTrackerOptions {
  SlotAssociation association = SlotAssociation::kSort;

  // --- SORT -------------------------------------------------------------------------
  double min_iou = 0.3;  // matches with a lower IoU are rejected (paper: 0.3)
  int max_age = 5;       // consecutive frames without a match before a track ends
  int min_hits = 3;      // matched frames before a track is confirmed and gets an id
  // Measurement noise of one corner (std dev, metres) when visible / flagged hidden.
  double corner_sigma_m = 0.10;
  double hidden_corner_sigma_m = 0.50;
  // Process noise: slots are static, but the estimated world frame drifts. The drift
  // moves a slot rigidly (common to its four corners), shape noise moves corners alone.
  // Both are random walks with these standard deviations per √second.
  double drift_sigma_m_per_sqrt_s = 0.10;
  double shape_sigma_m_per_sqrt_s = 0.02;
  // Parking slots never overlap, so a detection that no track took but that overlaps
  // (IoU ≥ min_iou) an active track or a detection already given a track this frame is a
  // duplicate detection (a detector without non-maximum suppression emits such pairs,
  // e.g. slot.json), not a new slot: it is discarded instead of starting a track. Off =
  // plain SORT, where every unmatched detection starts a track.
  bool suppress_overlapping_births = true;

  // --- Hard match (VISSLAM) -----------------------------------------------------------
  double same_slot_distance_m = 0.5;  // th1
  double new_slot_distance_m = 2.0;   // th2

  // --- Persistent slot map (beyond the paper; SORT only) ----------------------------------
  // Off: a track unmatched for more than max_age frames is deleted (SORT). On: confirmed
  // tracks that leave view are stored with their id; detections that no active track
  // takes are offered to the stored ones (same IoU gate) and revive them, so a slot seen
  // again when the vehicle returns keeps its id. Works while the drift accumulated since
  // the last visit stays well below a slot width (otherwise the IoU gate rejects it, or
  // a neighbour is taken).
  bool persistent_map = false;

  // Checks ranges; throws std::invalid_argument naming the key.
  void validate() const;
  // Reads the keys above from a map node (all optional); unknown keys are errors.
  // `context` (e.g. "method.yaml: slot_tracking") prefixes error messages.
  static SlotTrackerOptions fromYaml(const YAML::Node& node, const std::string& context);
  // One "key: value" line per option, for run logs.
  std::string describe() const;
};

struct SlotTrack {
  int id = -1;        // stable public id (assigned when confirmed)
  MetricSlot slot_w;  // filtered (SORT) or averaged (hard match) world-frame slot
  int hits = 0;       // frames with an associated detection
  int frames_since_update = 0;
  double first_seen_s = 0.0;
  double last_seen_s = 0.0;
  bool in_view = true;  // false: kept in the persistent map, not currently tracked
};

class SlotAssociator {
 public:
  virtual ~SlotAssociator() = default;
  // Associates one frame of world-frame detections taken at time t_s (non-decreasing).
  // Returns one entry per detection: its track id, or -1 when the detection is discarded
  // (hard match: ambiguous) or belongs to a track not yet confirmed (SORT: < min_hits).
  // Call it also for frames without detections, so that tracks age.
  virtual std::vector<int> associate(const std::vector<MetricSlot>& detections_w, double t_s) = 0;
  // Confirmed tracks currently tracked (SORT: including ones coasting ≤ max_age frames;
  // hard match: every slot of its map).
  virtual std::vector<SlotTrack> activeTracks() const = 0;
  // Every confirmed slot still known: active ones plus the persistent map's stored ones.
  virtual std::vector<SlotTrack> mapTracks() const = 0;
  virtual std::string name() const = 0;
};

std::unique_ptr<SlotAssociator> makeSlotAssociator(const SlotTrackerOptions& options);

class SortSlotTracker final : public SlotAssociator {
 public:
  explicit SortSlotTracker(const SlotTrackerOptions& options);
  ~SortSlotTracker() override;
  std::vector<int> associate(const std::vector<MetricSlot>& detections_w, double t_s) override;
  std::vector<SlotTrack> activeTracks() const override;
  std::vector<SlotTrack> mapTracks() const override;
  std::string name() const override { return "sort"; }

 private:
  struct Track;
  void predictAll(double t_s);
  std::vector<int> matchToTracks(const std::vector<MetricSlot>& detections,
                                 const std::vector<int>& detection_indices,
                                 std::vector<Track>& tracks, double t_s);
  int publicIdOf(Track& track);
  bool overlapsAnyTrack(const MetricSlot& detection) const;
  SlotTrack toSlotTrack(const Track& track, bool in_view) const;

  SlotTrackerOptions options_;
  std::vector<Track> tracks_;  // active (tentative and confirmed)
  std::vector<Track> stored_;  // persistent map: confirmed, out of view
  int next_public_id_ = 0;
  double last_t_s_ = 0.0;
  bool started_ = false;
};

class HardMatchAssociator final : public SlotAssociator {
 public:
  explicit HardMatchAssociator(const SlotTrackerOptions& options);
  std::vector<int> associate(const std::vector<MetricSlot>& detections_w, double t_s) override;
  std::vector<SlotTrack> activeTracks() const override;
  std::vector<SlotTrack> mapTracks() const override { return activeTracks(); }
  std::string name() const override { return "hard_match"; }

 private:
  struct MapSlot {
    SlotTrack track;
    std::array<Eigen::Vector2d, 4> corner_sum;
  };
  SlotTrackerOptions options_;
  std::vector<MapSlot> slots_;
};

// Puts a detection's corners in the order of a reference slot: entrance pair first is
// fixed by the detector, but the direction of travel around the polygon may differ
// between frames. Returns the detection unchanged or mirrored (corners 0↔1, 2↔3),
// whichever lies closer corner by corner.
MetricSlot alignCornerOrder(const MetricSlot& detection, const MetricSlot& reference);

// Replaces the far corners (2, 3) of a slot whose far corners are both flagged hidden by
// the entrance corners pushed `depth_m` along the entrance normal, on the side where the
// detected far corners lie. Detectors often report such corners truncated or guessed
// (in slot.json the depth of a 5 m slot varies from 0.3 to 6 m frame to frame), which
// makes polygon IoU unstable; the paper's detector completes slots from the entrance pair
// with a size prior in the same way. Slots with a visible far corner are left unchanged.
MetricSlot completeHiddenFarCorners(const MetricSlot& slot, double depth_m);

// ---- Frames: BEV pixels → body → world ------------------------------------------------

// Maps BEV pixel (u, v) to body-frame ground coordinates (x, y) in metres (H_b^v).
using BevPixelToBody = std::function<Eigen::Vector2d(const Eigen::Vector2d& uv)>;

// Detection in BEV pixels → metric slot in the body frame (type, occupancy, visibility
// and confidence are carried over).
MetricSlot slotToBody(const SlotDetection& detection, const BevPixelToBody& bev_to_body);

// Ground-plane slot from frame b to frame w.
MetricSlot transformSlot(const Eigen::Isometry2d& T_w_b, const MetricSlot& slot_b);
// With a 3-D pose: each corner (x, y, ground_z_b) is mapped and its (x, y) kept.
MetricSlot transformSlot(const Eigen::Isometry3d& T_w_b, const MetricSlot& slot_b,
                         double ground_z_b = 0.0);

struct StampedPose {
  double t_s = 0.0;
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
};

// The keyframe pose closest in time to t_s (paper: "the nearest pose of this vehicle
// among the keyframes in the sliding window"). Throws std::invalid_argument if empty.
const StampedPose& nearestPose(const std::vector<StampedPose>& keyframes, double t_s);

// Body-frame slots observed at t_s → world frame with the nearest keyframe's pose.
std::vector<MetricSlot> slotsToWorld(const std::vector<MetricSlot>& slots_b,
                                     const std::vector<StampedPose>& keyframes, double t_s,
                                     double ground_z_b = 0.0);

}  // namespace vipsodom::perception
