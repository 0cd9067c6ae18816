// Simulated spinning multi-beam LiDAR (issue 15): a roof-mounted Velodyne VLP-16 by default,
// ray cast against the same 3D world the surround fisheye renderer uses (sim_surround.h:
// floor, ceiling and the upright boxes of lot_world.h — walls, pillars, cores, parked cars).
//
// Geometry and timing, Velodyne "VLP-16 User Manual" (63-9243 Rev. D) §9 and the VLP-16 data
// sheet (63-9229 Rev. C):
//   - 16 lasers over −15°…+15° (2° apart), fired one after another every 2.304 µs in the order
//     of the manual's laser-ID table (elevations −15, 1, −13, 3, …, −1, 15), a full firing
//     sequence every 55.296 µs;
//   - at 10 Hz one sequence advances the azimuth by 0.2° (1800 sequences per turn);
//   - range up to 100 m, accuracy ±3 cm (taken here as a 1σ Gaussian range error).
// Every point is stamped at its firing time and expressed in the sensor frame at that instant:
// the car moves during the 0.1 s turn, so a scan is motion-distorted exactly as a real one.
//
// Approximations (said here so that no one mistakes them for sensor behaviour):
//   - the floor is the horizontal plane under the car at the firing time and the ceiling is
//     ceiling_height above it (exact on the flat clean floor; on slopes, ramps and bumps of the
//     realistic world a local flat-floor approximation);
//   - the ego car is not in the scene (a real roof-mounted sensor sees parts of its own roof;
//     LOAM drivers crop those points by range anyway);
//   - drop-outs: a return is lost with probability car_dropout_probability on a parked car
//     (dark paint and glass are the classic dark/specular surfaces) and
//     surface_dropout_probability elsewhere; no intensity channel, no multi-return, no beam
//     divergence. The dropout probabilities are [assumption] (no datasheet number exists).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "vipsodom/datasets/lidar_scan.h"
#include "vipsodom/datasets/lot_world.h"

namespace vipsodom::datasets {

struct LidarSimConfig {
  // Write lidar_frames.csv, lidar/ and lidar.yaml with the dataset (`simulate --lidar` sets it).
  // The in-memory dataset of the simulator provides the scans on demand in any case (computed
  // only when an estimator asks for them, e.g. aloam), so this never changes other outputs.
  bool enabled = false;
  int rings = 16;                   // VLP-16
  double vertical_min_deg = -15.0;  // VLP-16 data sheet: vertical FoV 30° (+15° to −15°)
  double vertical_max_deg = 15.0;
  double scan_rate_hz = 10.0;           // VLP-16: 5–20 Hz, 10 Hz default
  double azimuth_step_deg = 0.2;        // VLP-16 at 10 Hz (User Manual §9)
  double firing_interval_s = 2.304e-6;  // between two lasers of a sequence (User Manual §9)
  double max_range = 100.0;             // m, data sheet
  double min_range = 0.5;     // m, closer returns are discarded (manual: < 1 m unreliable)
  double range_sigma = 0.03;  // m, data sheet accuracy ±3 cm
  double car_dropout_probability = 0.15;      // [assumption]
  double surface_dropout_probability = 0.01;  // [assumption]
  // Sensor on the roof in the vehicle frame (x forward from the rear axle, z up from the
  // ground): above the middle of the roof (the real rig's roof is ~1.5 m high), level, x forward.
  Eigen::Vector3d p_v_l = Eigen::Vector3d(1.2, 0.0, 1.9);
  double yaw_v_l_deg = 0.0;

  // The laser firing order: ring (by elevation) of each of the `rings` firing slots. For the
  // 16-ring default the VLP-16 order, otherwise ascending elevation.
  std::vector<int> firingOrder() const;
  double elevationDeg(int ring) const;
  // Throws std::invalid_argument naming the key on an impossible value.
  void validate(const std::string& context) const;
};

class LidarSimulator {
 public:
  using PoseAt = std::function<Eigen::Isometry3d(double t)>;  // T_w_b at time t
  // floor_z_at(t): the floor height under the car at t (world z).
  LidarSimulator(std::shared_ptr<const LotWorld> world, const LidarSimConfig& config,
                 const Eigen::Isometry3d& T_b_l, PoseAt T_w_b,
                 std::function<double(double)> floor_z_at, bool noise_free);

  // The scan that starts at t (duration 1 / scan_rate_hz); `seed` draws its noise and drop-outs.
  LidarScan scan(double t, std::uint64_t seed) const;
  // Range of the first surface along the ray from o in direction unit d (world frame), and the
  // kind of box hit (or −1 for the floor/ceiling); infinity when nothing is within max_range.
  double castRay(const Eigen::Vector3d& o_w, const Eigen::Vector3d& d_w, double floor_z,
                 int* box_kind) const;

  LidarCalib calib() const;

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
};

}  // namespace vipsodom::datasets
