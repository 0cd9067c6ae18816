// The vins_euroc method on real EuRoC data (issue 21):
//  - ../shared/data/euroc-v101-micro: real cam0 images through the image front end, real IMU;
//    the drone rests, so the run must initialize from the standstill and stay put;
//  - ../shared/data/euroc-imu-april: real handheld motion from the first sample, no wheel:
//    the visual-inertial initialization from motion, and the whole run against the PnP
//    pseudo ground truth.
// Both skip with a message when ../shared/data is absent.
#include <gtest/gtest.h>

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <iostream>

#include "common/factor_testing.h"
#include "vipsodom/datasets/euroc.h"
#include "vipsodom/experiments/evaluation.h"
#include "vipsodom/odometry/estimator.h"
#include "vipsodom/odometry/standstill_init.h"
#include "vipsodom/odometry/visual_inertial_init.h"

namespace vipsodom::odometry {
namespace {

YAML::Node vinsEuroc() {
  return YAML::LoadFile(std::string(VIPSODOM_SOURCE_DIR) +
                        "/experiments/configs/methods/vins_euroc.yaml");
}

std::string initEvent(const RunOutput& output) {
  for (const RunEvent& event : output.events)
    if (event.kind == "init") return event.message;
  return "";
}

TEST(EurocRealRuns, MicroStandstillStaysPut) {
  VIPSODOM_REQUIRE_SHARED_DATA(path, "euroc-v101-micro");
  const datasets::Dataset d = datasets::datasetFromEuroc(path);
  // A MAV standing on the floor with its rotors spinning is not a parked car: measured on these
  // 4.7 s, the per-0.5 s spread reaches 0.10 rad/s (gyro x) and 1.3 m/s² (accel y) while the
  // block means stay within 0.003 rad/s and 0.09 m/s². Limits: ~1.5× those spreads and ~3×
  // those mean changes, over 0.5 s blocks (100 samples at 200 Hz). They are not vins_euroc's
  // defaults because they also accept the slow first 1.5 s of the handheld euroc-imu-april.
  YAML::Node method = vinsEuroc();
  method["init"]["block_s"] = 0.5;
  method["init"]["max_gyro_std"] = 0.15;
  method["init"]["max_accel_std"] = 1.5;
  method["init"]["max_gyro_mean_change"] = 0.01;
  method["init"]["max_accel_mean_change"] = 0.3;
  const RunOutput output = makeEstimator(method, "vins_euroc.yaml")->run(d);
  ASSERT_FALSE(output.failed) << output.failure_reason;
  EXPECT_EQ(initEvent(output).rfind("standstill", 0), 0u) << initEvent(output);
  ASSERT_GE(output.trajectory.size(), 90u);  // every one of the 95 frames after the init
  const auto& first = output.trajectory.front();
  double worst_position = 0.0, worst_angle = 0.0;
  for (const auto& pose : output.trajectory) {
    worst_position = std::max(worst_position, (pose.p - first.p).norm());
    worst_angle = std::max(worst_angle, first.q.angularDistance(pose.q));
  }
  // Bounds from the sensor noise (imu0/sensor.yaml, ADIS16448) over T = 4.7 s, 3σ. At rest the
  // camera sees no parallax, so no landmark is triangulated and the pose is inertial:
  //  - position: accel white noise σ_a = 2.0e-3 m/s²/√Hz integrates twice to
  //    σ_p = σ_a T^{3/2} / √3 = 1.2 cm per axis; 3σ·√3 axes ≈ 6 cm;
  //  - rotation: gyro white noise 1.7e-4 rad/s/√Hz → σ_θ = 1.7e-4·√T = 3.7e-4 rad, plus the
  //    standstill's gyro-bias error σ_b = 1.7e-4/√T_init (T_init ≥ 0.5 s) times T:
  //    1.1e-3 rad; 3σ over 3 axes ≈ 0.4°.
  const double position_bound_m =
      3.0 * std::sqrt(3.0) * 2.0e-3 * std::pow(4.7, 1.5) / std::sqrt(3.0);
  const double angle_bound_rad =
      3.0 * std::sqrt(3.0) * (1.6968e-4 * std::sqrt(4.7) + 1.6968e-4 / std::sqrt(0.5) * 4.7);
  EXPECT_LE(worst_position, position_bound_m);
  EXPECT_LE(worst_angle, angle_bound_rad);
  std::cout << "euroc-v101-micro vins_euroc: worst |Δp| " << worst_position << " m (bound "
            << position_bound_m << "), worst angle " << worst_angle * 180.0 / M_PI << " deg (bound "
            << angle_bound_rad * 180.0 / M_PI << "), features/frame "
            << output.stats.at("features_per_frame") << "\n";
}

TEST(EurocRealRuns, AprilInitializesFromMotion) {
  VIPSODOM_REQUIRE_SHARED_DATA(path, "euroc-imu-april");
  const datasets::Dataset d = datasets::datasetFromEuroc(path);
  const InitResult init = initializeFromDataset(d, InitConfig{});
  ASSERT_TRUE(init.found) << init.message;
  EXPECT_EQ(init.mode, "visual_inertial") << init.message;
  const double t_init = init.t_end - d.camera_frame_times.front();
  EXPECT_LE(t_init, 3.0) << init.message;
  // The speed at t_end against the pseudo ground truth's (central difference over ±2 frames;
  // the PnP poses are good to ~1 cm, so ~0.1 m/s at 0.2 s spacing is their own noise).
  std::size_t k = 0;
  while (k + 2 < d.groundtruth.size() && d.groundtruth[k].t < init.t_end) ++k;
  ASSERT_GE(k, 2u);
  const double gt_speed = (d.groundtruth[k + 2].p - d.groundtruth[k - 2].p).norm() /
                          (d.groundtruth[k + 2].t - d.groundtruth[k - 2].t);
  EXPECT_NEAR(init.v_w_b.norm(), gt_speed, 0.15) << init.message;
  // The same VI-sensor's gyro bias in EuRoC V1_01's ground truth (state_groundtruth_estimate0,
  // bgx..bgz) is (−0.0022, 0.0215, 0.0770) rad/s; between power-ups it moves by a few 0.01
  // rad/s (approximate: the ADIS16448 data sheet states no turn-on repeatability).
  EXPECT_LT((init.gyro_bias - Eigen::Vector3d(-0.0022, 0.0215, 0.0770)).norm(), 0.03)
      << init.message;
  std::cout << "euroc-imu-april init after " << t_init << " s: " << init.message
            << "; ground-truth speed " << gt_speed << " m/s\n";
}

TEST(EurocRealRuns, AprilWholeRunFromMotion) {
  VIPSODOM_REQUIRE_SHARED_DATA(path, "euroc-imu-april");
  const datasets::Dataset d = datasets::datasetFromEuroc(path);
  const RunOutput output = makeEstimator(vinsEuroc(), "vins_euroc.yaml")->run(d);
  ASSERT_FALSE(output.failed) << output.failure_reason;
  EXPECT_EQ(initEvent(output).rfind("visual_inertial", 0), 0u) << initEvent(output);
  ASSERT_FALSE(output.trajectory.empty());
  EXPECT_LE(output.trajectory.front().t - d.camera_frame_times.front(), 3.0);
  // groundtruth_pnp.tum is in the AprilGrid's frame, whose z is not vertical (the grid hangs
  // tilted: gravity points along ≈ −(0.02, 0.97, 0.24) there), so a yaw-only (posyaw)
  // alignment cannot match a gravity-aligned estimate; SE(3) alignment is the fair ATE here.
  experiments::EvaluationOptions options;
  options.alignment = experiments::AlignmentMode::kSe3;
  const auto evaluation =
      experiments::evaluateTrajectory(d.groundtruth, output.trajectory, options);
  EXPECT_GT(evaluation.path_length, 25.0);  // README: 30.5 m of handheld motion
  EXPECT_LE(evaluation.ate.rmse, 0.05);     // issue 21's bound (VINS-Mono class)
  std::cout << "euroc-imu-april vins_euroc: SE(3) ATE RMSE " << evaluation.ate.rmse << " m over "
            << evaluation.path_length << " m, first pose "
            << output.trajectory.front().t - d.camera_frame_times.front()
            << " s after the first frame\n";
}

}  // namespace
}  // namespace vipsodom::odometry
