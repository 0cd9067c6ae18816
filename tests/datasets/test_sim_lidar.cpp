// The simulated LiDAR (datasets/sim_lidar.h): ray casting against a known box room, motion
// distortion, the VLP-16 timing and the scan files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include <yaml-cpp/yaml.h>

#include "common/lidar_world_testing.h"
#include "vipsodom/datasets/dataset_io.h"
#include "vipsodom/datasets/sim_lidar.h"
#include "vipsodom/datasets/simulator.h"

namespace vipsodom::datasets {
namespace {

constexpr double kRoomX = 20.0, kRoomY = 12.0, kCeiling = 3.0;

// A closed room [0, 20] × [0, 12] × [0, 3]: four 1 m thick walls outside it.
std::shared_ptr<const LotWorld> boxRoom() {
  auto world = std::make_shared<LotWorld>();
  world->size_x = kRoomX;
  world->size_y = kRoomY;
  world->ceiling_height = kCeiling;
  vipsodom::testing::addEnclosingWalls(*world, kRoomX, kRoomY, kCeiling);
  return world;
}

// Distance from o along unit d to the room's inside surface, computed from its six planes
// (independent of the simulator's slab test).
double roomRange(const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  const Eigen::Vector3d lo(0, 0, 0), hi(kRoomX, kRoomY, kCeiling);
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-12) continue;
    const double s = ((d[i] > 0 ? hi[i] : lo[i]) - o[i]) / d[i];
    if (s > 0) best = std::min(best, s);
  }
  return best;
}

// Distance of a world point from the nearest room surface.
double distanceToRoomSurface(const Eigen::Vector3d& p) {
  return std::min({std::abs(p.x()), std::abs(p.x() - kRoomX), std::abs(p.y()),
                   std::abs(p.y() - kRoomY), std::abs(p.z()), std::abs(p.z() - kCeiling)});
}

Eigen::Isometry3d sensorMount() {
  Eigen::Isometry3d T_b_l = Eigen::Isometry3d::Identity();
  T_b_l.translation() = Eigen::Vector3d(0.3, 0.0, 1.4);
  return T_b_l;
}

LidarSimulator makeSimulator(const LidarSimConfig& config, LidarSimulator::PoseAt pose,
                             bool noise_free) {
  return LidarSimulator(
      boxRoom(), config, sensorMount(), std::move(pose), [](double) { return 0.0; }, noise_free);
}

Eigen::Isometry3d standingPose(double) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).matrix();
  T.translation() = Eigen::Vector3d(7.0, 5.0, 0.45);
  return T;
}

TEST(SimLidar, BoxRoomRangesAreExactWithoutNoise) {
  const LidarSimConfig config;  // VLP-16
  const LidarScan scan = makeSimulator(config, standingPose, true).scan(0.0, 1);
  // A closed room returns every ray: 1800 azimuths × 16 rings.
  ASSERT_EQ(scan.points.size(), 1800u * 16u);
  const Eigen::Isometry3d T_w_l = standingPose(0) * sensorMount();
  for (const LidarPoint& p : scan.points) {
    const Eigen::Vector3d p_l = p.p_l.cast<double>();
    const double range = p_l.norm();
    const double expected = roomRange(T_w_l.translation(), T_w_l.linear() * (p_l / range));
    EXPECT_NEAR(range, expected, 1e-5 * expected);  // float storage
    const double elevation = std::asin(p_l.z() / range) * 180.0 / M_PI;
    EXPECT_NEAR(elevation, config.elevationDeg(p.ring), 1e-3);
  }
}

TEST(SimLidar, BoxRoomRangeErrorsHaveTheDataSheetSigma) {
  LidarSimConfig config;
  config.surface_dropout_probability = 0.0;
  const LidarScan scan = makeSimulator(config, standingPose, false).scan(0.0, 7);
  ASSERT_EQ(scan.points.size(), 1800u * 16u);
  const Eigen::Isometry3d T_w_l = standingPose(0) * sensorMount();
  double sum = 0.0, sum_sq = 0.0, worst = 0.0;
  for (const LidarPoint& p : scan.points) {
    const Eigen::Vector3d p_l = p.p_l.cast<double>();
    const double e = p_l.norm() - roomRange(T_w_l.translation(), T_w_l.linear() * p_l.normalized());
    sum += e;
    sum_sq += e * e;
    worst = std::max(worst, std::abs(e));
  }
  const double n = static_cast<double>(scan.points.size());
  const double mean = sum / n, sigma = std::sqrt(sum_sq / n - mean * mean);
  // 28 800 samples: the sample σ is within ±2 % of 0.03 m at ~5σ, the mean within ±1 mm.
  EXPECT_NEAR(sigma, config.range_sigma, 0.02 * config.range_sigma);
  EXPECT_NEAR(mean, 0.0, 1e-3);
  EXPECT_LT(worst, 6.0 * config.range_sigma);
}

TEST(SimLidar, DropoutsFollowTheirProbability) {
  LidarSimConfig config;
  config.surface_dropout_probability = 0.2;
  const LidarScan scan = makeSimulator(config, standingPose, false).scan(0.0, 3);
  const double kept = scan.points.size() / (1800.0 * 16.0);
  EXPECT_NEAR(kept, 0.8, 0.015);  // binomial σ of the share: 0.0024
}

TEST(SimLidar, FiringTimesFollowTheVlp16Sequence) {
  const LidarSimConfig config;
  const LidarScan scan = makeSimulator(config, standingPose, true).scan(2.0, 1);
  EXPECT_EQ(scan.t, 2.0);
  // The first sequence fires the lasers in the manual's order, 2.304 µs apart.
  const std::vector<int> order = config.firingOrder();
  ASSERT_EQ(order.size(), 16u);
  EXPECT_EQ(order[0], 0);    // −15°
  EXPECT_EQ(order[1], 8);    // +1°
  EXPECT_EQ(order[15], 15);  // +15°
  for (int i = 0; i < 16; ++i) {
    EXPECT_EQ(scan.points[i].ring, order[i]);
    EXPECT_NEAR(scan.points[i].dt, i * 2.304e-6, 1e-9);
  }
  // One turn in 0.1 s, 0.2° per sequence.
  EXPECT_NEAR(scan.points[16].dt, 0.1 / 1800, 1e-9);
  EXPECT_LT(scan.points.back().dt, 0.1f);
  EXPECT_GT(scan.points.back().dt, 0.0999f);
}

TEST(SimLidar, MotionDistortionIsExplainedByThePoseAtFiringTime) {
  // 3 m/s forward and 0.5 rad/s yaw: over one 0.1 s turn the sensor moves 0.3 m.
  const auto moving = [](double t) {
    Eigen::Isometry3d T = standingPose(0);
    T.linear() = Eigen::AngleAxisd(0.3 + 0.5 * t, Eigen::Vector3d::UnitZ()).matrix();
    T.translation() += Eigen::Vector3d(3.0 * t, 0.0, 0.0);
    return T;
  };
  const LidarScan scan = makeSimulator(LidarSimConfig{}, moving, true).scan(0.0, 1);
  ASSERT_EQ(scan.points.size(), 1800u * 16u);
  double worst_at_firing = 0.0, worst_at_start = 0.0;
  const Eigen::Isometry3d T_w_l_start = moving(0.0) * sensorMount();
  for (const LidarPoint& p : scan.points) {
    const Eigen::Vector3d p_l = p.p_l.cast<double>();
    const Eigen::Isometry3d T_w_l = moving(scan.t + p.dt) * sensorMount();
    worst_at_firing = std::max(worst_at_firing, distanceToRoomSurface(T_w_l * p_l));
    worst_at_start = std::max(worst_at_start, distanceToRoomSurface(T_w_l_start * p_l));
  }
  // The pose at each point's firing time puts it on the room's surface, the scan-start pose does
  // not (a late point is off by up to the 0.3 m travelled plus the 2.9° of yaw at its range).
  // Tolerance: the simulator takes the pose once per 55 µs firing sequence, the last laser
  // fires 35 µs after the first: 3 m/s × 35 µs + 0.5 rad/s × 35 µs × 22 m ≈ 0.5 mm.
  EXPECT_LT(worst_at_firing, 5e-4);
  EXPECT_GT(worst_at_start, 0.25);
}

TEST(SimLidar, SimulatorDatasetWritesAndReadsScans) {
  SimConfig config;
  config.lidar.enabled = true;
  const Simulation sim = simulate("lot1", "straight_0deg", 1, config);
  const Dataset& d = sim.dataset;
  ASSERT_TRUE(d.lidar_scan);
  ASSERT_TRUE(d.lidar_calib);
  ASSERT_GT(d.lidar_scan_times.size(), 10u);
  EXPECT_NEAR(d.lidar_scan_times[1] - d.lidar_scan_times[0], 0.1, 1e-12);
  const LidarScan first = d.lidar_scan(3);
  // In a garage with a ceiling nearly every ray returns (drop-outs aside).
  EXPECT_GT(first.points.size(), 1800u * 16u * 8 / 10);
  Dataset small = d;
  small.lidar_scan_times.resize(4);  // keep the test quick: four scans on disk
  const auto dir = std::filesystem::temp_directory_path() / "vipsodom_test_sim_lidar";
  std::filesystem::remove_all(dir);
  DatasetWriteOptions options;
  options.write_lidar = true;
  writeDataset(dir.string(), small, options);
  const Dataset back = readDataset(dir.string());
  ASSERT_EQ(back.lidar_scan_times, small.lidar_scan_times);
  ASSERT_TRUE(back.lidar_calib);
  EXPECT_EQ(back.lidar_calib->rings, 16);
  EXPECT_TRUE(back.lidar_calib->T_b_l.isApprox(d.lidar_calib->T_b_l, 1e-12));
  const LidarScan read = back.lidar_scan(3);
  ASSERT_EQ(read.points.size(), first.points.size());
  for (std::size_t i = 0; i < read.points.size(); i += 97) {
    EXPECT_EQ(read.points[i].p_l, first.points[i].p_l);
    EXPECT_EQ(read.points[i].dt, first.points[i].dt);
    EXPECT_EQ(read.points[i].ring, first.points[i].ring);
  }
  // A truncated scan file is a clear error naming the file.
  std::filesystem::resize_file(dir / "lidar" / "000002.bin", 100);
  try {
    back.lidar_scan(2);
    ADD_FAILURE() << "expected DatasetFormatError";
  } catch (const DatasetFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("000002.bin"), std::string::npos);
  }
  std::filesystem::remove_all(dir);
}

TEST(SimLidar, ConfigKeysAreCheckedByName) {
  YAML::Node node = YAML::Load("lidar: {rings: 0}");
  EXPECT_THROW(SimConfig::fromYaml(node, "x.yaml"), std::invalid_argument);
  try {
    SimConfig::fromYaml(YAML::Load("lidar: {ringz: 16}"), "x.yaml");
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ringz"), std::string::npos);
  }
  const SimConfig c = SimConfig::fromYaml(YAML::Load("lidar: {enabled: true, rings: 32}"), "x");
  EXPECT_TRUE(c.lidar.enabled);
  EXPECT_EQ(c.lidar.rings, 32);
}

}  // namespace
}  // namespace vipsodom::datasets
