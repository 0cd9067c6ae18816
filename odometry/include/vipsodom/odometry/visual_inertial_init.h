// Visual-inertial initialization from motion (issue 21), for runs that start moving without a
// wheel: neither a standstill nor the wheel-speed moving start applies (a handheld or flying
// camera + IMU, e.g. ../shared/data/euroc-imu-april). As VINS-Mono (Qin, Li, Shen 2018,
// "VINS-Mono", §V; Qin & Shen 2017 "Robust initialization of monocular visual-inertial
// estimation on aerial robots"):
//   1. up-to-scale structure from motion over the first frames of cam0's tracked features:
//      the relative pose of the first frame and the earliest frame with enough parallax
//      (essential matrix, RANSAC), triangulation, PnP of every other frame, more
//      triangulation, then a bundle adjustment (Ceres, Huber) of all poses and points;
//   2. gyro bias: least squares of the rotation between camera-derived body rotations and
//      the preintegrated gyro rotations (first-order bias Jacobian);
//   3. velocity of every frame, gravity in the first camera frame and metric scale: the
//      linear system of the preintegrated position and velocity deltas (accel bias 0), then
//      gravity refined on its sphere of radius g (two tangent directions, 4 iterations).
// The result is the state at the last frame of the window: attitude (gravity-aligned, yaw of
// the body x axis 0, as the standstill start), velocity, gyro bias; position 0; accel bias 0.
// A window that fails a check (too few tracks or parallax, PnP failure, BA RMS reprojection
// above max_reprojection_px, scale ≤ 0, |g| off by more than 1 m/s² before refinement) is
// retried starting 0.5 s later.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <vector>

#include "vipsodom/datasets/dataset_format.h"
#include "vipsodom/odometry/standstill_init.h"

namespace vipsodom::odometry {

// One camera frame of tracked features: unit bearings in the camera frame by track id.
struct BearingFrame {
  double t = 0.0;
  std::map<std::uint64_t, Eigen::Vector3d> bearings_c;
};

struct VisualInertialInitOptions {
  double window_s = 2.0;             // frames used (s of motion)
  double retry_step_s = 0.5;         // a failed window is retried this much later
  double give_up_after_s = 10.0;     // no attempt starts later than this after the first frame
  double min_parallax_px = 30.0;     // reference pair (VINS-Mono: 30 px at focal 460)
  int min_common_tracks = 30;        // reference pair and PnP
  double max_reprojection_px = 3.0;  // BA RMS reprojection limit (landmarks' outlier limit)
};

// `frames` in time order, `imu` covering them. T_b_c: cam0 in the body (IMU) frame,
// focal_px: for pixel-equivalent thresholds. InitResult::mode is "visual_inertial".
InitResult initializeVisualInertial(const std::vector<BearingFrame>& frames,
                                    const std::vector<datasets::ImuSample>& imu,
                                    const datasets::ImuNoise& noise, double gravity,
                                    const Eigen::Isometry3d& T_b_c, double focal_px,
                                    const VisualInertialInitOptions& options = {});

// The dataset's pre-tracked cam0 features as bearing frames (every camera frame, also empty
// ones); features the camera model cannot unproject are left out. A dataset with camera
// images and no pre-tracked features has its cam0 images tracked (image front end, 150
// features, 30 px apart, as VINS-Mono on EuRoC) over the first `max_span_s` seconds.
std::vector<BearingFrame> bearingFramesOf(const datasets::Dataset& dataset,
                                          double max_span_s = 1e300);

}  // namespace vipsodom::odometry
