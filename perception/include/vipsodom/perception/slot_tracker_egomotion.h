// Planar ego-motion from parking-slot correspondences between consecutive frames, for
// recordings that carry slot detections but no pose (slot.json). This is a stand-in for
// the odometry that normally supplies T_w_b, so that slot association can be run in a
// world frame on such data; it is not part of the paper's pipeline.
//
// Per frame: predict the motion since the previous frame with a constant-velocity model,
// match the current slots to the previous frame's slots (Hungarian on the mean distance of
// the entrance corners after that prediction, gated), then estimate the rigid 2-D motion
// from the matched corners by weighted Procrustes (visible corners weigh 1, hidden ones
// `hidden_corner_weight`), re-matching with the refined motion a few times.
#pragma once

#include <Eigen/Geometry>
#include <vector>

#include "vipsodom/perception/parking_slot.h"

namespace vipsodom::perception {

struct SlotEgoMotionOptions {
  double match_gate_m = 1.0;           // max entrance-corner distance after prediction
  double max_gap_s = 1.0;              // longer gaps: no prediction, no matching
  double hidden_corner_weight = 0.05;  // Procrustes weight of corners flagged hidden
  int iterations = 3;                  // match → fit rounds per frame
  double velocity_smoothing = 0.5;     // weight of the new frame in the velocity estimate
};

struct SlotEgoMotionStep {
  Eigen::Isometry2d T_w_b = Eigen::Isometry2d::Identity();  // w = body frame of frame 0
  int matched_slots = 0;        // correspondences used for this frame's motion
  bool predicted_only = false;  // no usable correspondence: motion from the velocity model
};

// Weighted least-squares rigid motion T (rotation + translation) with T·a_i ≈ b_i.
// Needs at least two points with positive weight not all at one place; returns nullopt-like
// `false` otherwise.
bool fitRigid2d(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b,
                const std::vector<double>& weights, Eigen::Isometry2d& T_b_a);

class SlotEgoMotion {
 public:
  explicit SlotEgoMotion(const SlotEgoMotionOptions& options = {});
  // Slots of one frame in the body frame at t_s (non-decreasing). Returns the pose.
  SlotEgoMotionStep update(const std::vector<MetricSlot>& slots_b, double t_s);

 private:
  SlotEgoMotionOptions options_;
  bool started_ = false;
  double last_t_s_ = 0.0;
  Eigen::Isometry2d T_w_b_ = Eigen::Isometry2d::Identity();
  Eigen::Vector3d twist_ = Eigen::Vector3d::Zero();  // body-frame (vx, vy, ω) per second
  std::vector<MetricSlot> previous_b_;
};

}  // namespace vipsodom::perception
