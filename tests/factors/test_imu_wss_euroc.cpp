// imu_wss on real IMU data (EuRoC V1_02_medium, ../shared/data/euroc-v102-imu-gt): predict
// each ground-truth state 1 s ahead from the previous one and its ground-truth biases.
#include <gtest/gtest.h>

#include <algorithm>

#include "common/factor_testing.h"
#include "vipsodom/datasets/trajectory_io.h"
#include "vipsodom/factors/imu_wss_preintegration.h"

namespace vipsodom::factors {
namespace {

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

TEST(ImuWssEuroc, PredictsOneSecondAheadFromGroundTruth) {
  VIPSODOM_REQUIRE_SHARED_DATA(folder, "euroc-v102-imu-gt");
  const auto gt = datasets::readEurocGroundTruth(folder + "/gt0/data.csv");
  const auto raw_imu = datasets::readEurocImu(folder + "/imu0/data.csv");
  std::vector<ImuMeasurement> imu;
  for (const auto& s : raw_imu) imu.push_back({s.t, s.gyro, s.accel});
  ASSERT_GT(gt.size(), 100u);

  ImuWssPreintegrationOptions options;
  options.use_wss = false;
  // ADIS16448 densities from the data set's README.
  options.noise.gyro_noise_density = 1.6968e-4;
  options.noise.gyro_bias_random_walk = 1.9393e-5;
  options.noise.accel_noise_density = 2.0e-3;
  options.noise.accel_bias_random_walk = 3.0e-3;
  const Eigen::Vector3d gravity(0.0, 0.0, -9.81);

  std::vector<double> position_errors, velocity_errors, position_sigmas;
  std::size_t i = 0;
  while (true) {
    // The ground-truth sample closest to 1 s after sample i.
    std::size_t j = i;
    while (j + 1 < gt.size() && gt[j + 1].t <= gt[i].t + 1.0 + 1e-3) ++j;
    if (j == i || gt[j].t - gt[i].t < 0.99 || gt[j].t > imu.back().t) break;
    if (gt[i].t >= imu.front().t) {
      const ImuWssPreintegration pre(options, gt[i].t, gt[j].t, imu, gt[i].accel_bias,
                                     gt[i].gyro_bias);
      NavState state_i;
      state_i.R_w_b = gt[i].q.toRotationMatrix();
      state_i.p_w_b = gt[i].p;
      state_i.v_w = gt[i].v;
      const NavState predicted = pre.predict(state_i, gt[i].accel_bias, gt[i].gyro_bias, gravity);
      position_errors.push_back((predicted.p_w_b - gt[j].p).norm());
      velocity_errors.push_back((predicted.v_w - gt[j].v).norm());
      position_sigmas.push_back(std::sqrt(pre.covariance().block<3, 3>(0, 0).trace()));
    }
    i = j;
  }
  ASSERT_GE(position_errors.size(), 35u) << "expected ~39 one-second windows";
  const double median_p = median(position_errors), median_v = median(velocity_errors);
  const double worst_p = *std::max_element(position_errors.begin(), position_errors.end());
  const double worst_v = *std::max_element(velocity_errors.begin(), velocity_errors.end());
  EXPECT_LE(median_p, 0.03);
  EXPECT_LE(median_v, 0.05);
  std::cout << "[ imu_wss ] EuRoC V1_02 1 s prediction over " << position_errors.size()
            << " windows: position median " << median_p << " m (worst " << worst_p
            << "), velocity median " << median_v << " m/s (worst " << worst_v
            << "); propagated position sigma (median) " << median(position_sigmas) << " m\n";
}

}  // namespace
}  // namespace vipsodom::factors
