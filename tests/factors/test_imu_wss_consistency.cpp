// imu_wss Monte-Carlo consistency: over many noisy realizations of the same 1 s interval the
// residual at the ground truth must have the covariance the preintegration propagates.
#include <gtest/gtest.h>

#include <random>

#include "test_imu_wss_trajectory.h"
#include "vipsodom/factors/imu_wss_factor.h"

namespace vipsodom::factors {
namespace {

using Eigen::Vector3d;

struct Realization {
  std::vector<ImuMeasurement> imu;
  std::vector<WheelVelocityMeasurement> wheel;
  // True biases at the keyframes.
  Vector3d ba_i = Vector3d::Zero(), bg_i = Vector3d::Zero();
  Vector3d ba_j = Vector3d::Zero(), bg_j = Vector3d::Zero();
};

// Sensor model matching ImuWssNoise: per-sample white noise of variance σ²/Δt, biases as
// random walks with increments of variance σ_w²Δt, wheel-frame velocity pseudo-measurement
// (speed, 0, 0) + noise on all three axes (non-holonomic slip and bounce).
template <class Trajectory>
Realization simulate(const Trajectory& traj, const std::vector<test::TruthSample>& truth,
                     const ImuWssNoise& noise, double rate, std::mt19937& rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  auto white = [&](double sigma) -> Vector3d {
    return Vector3d(gauss(rng), gauss(rng), gauss(rng)) * sigma;
  };
  const double dt = 1.0 / rate;
  const double sg = noise.gyro_noise_density / std::sqrt(dt);
  const double sa = noise.accel_noise_density / std::sqrt(dt);
  const Vector3d so =
      Vector3d(noise.wheel_speed_noise_density, noise.lateral_velocity_noise_density,
               noise.vertical_velocity_noise_density) /
      std::sqrt(dt);
  Realization out;
  Vector3d ba(0.05, -0.03, 0.08), bg(0.002, -0.001, 0.003);
  out.ba_i = ba;
  out.bg_i = bg;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    const double t = k * dt;
    const test::TruthSample& s = truth[k];
    out.imu.push_back({t, s.gyro + bg + white(sg), s.accel + ba + white(sa)});
    out.wheel.push_back({t, s.velocity_o + white(1.0).cwiseProduct(so)});
    if (k + 1 < truth.size()) {
      ba += white(noise.accel_bias_random_walk * std::sqrt(dt));
      bg += white(noise.gyro_bias_random_walk * std::sqrt(dt));
    }
  }
  out.ba_j = ba;
  out.bg_j = bg;
  (void)traj;
  return out;
}

TEST(ImuWssConsistency, MonteCarloCovarianceAndChiSquare) {
  const test::FlyingTrajectory traj;
  ImuWssPreintegrationOptions options;
  options.wheel = traj.wheel;
  const double rate = 100.0, T = 1.0;
  const int kRealizations = 2500;
  std::vector<test::TruthSample> truth;
  for (int k = 0; k <= static_cast<int>(T * rate); ++k) truth.push_back(traj.at(k / rate));

  std::mt19937 rng(2024);
  const int dim = 18;
  Eigen::MatrixXd residuals(kRealizations, dim);
  double chi2_sum = 0.0;
  Eigen::MatrixXd propagated;
  for (int n = 0; n < kRealizations; ++n) {
    const Realization sim = simulate(traj, truth, options.noise, rate, rng);
    ImuWssFactor factor(
        X(0), V(0), X(1), V(1),
        ImuWssPreintegration(options, 0.0, T, sim.imu, sim.wheel, sim.ba_i, sim.bg_i),
        traj.gravity_w);
    const Values values =
        test::truthValues(truth.front(), truth.back(), sim.ba_i, sim.bg_i, sim.ba_j, sim.bg_j);
    residuals.row(n) = factor.unwhitenedError(values).transpose();
    chi2_sum += factor.whitenedError(values).squaredNorm();
    if (n == 0) propagated = factor.preintegration().covariance();
  }
  // The propagated covariance barely depends on the noise of one realization (it enters
  // only through the measured rates), so realization 0's serves as the reference.
  const Eigen::RowVectorXd mean = residuals.colwise().mean();
  const Eigen::MatrixXd centred = residuals.rowwise() - mean;
  const Eigen::MatrixXd empirical = centred.transpose() * centred / (kRealizations - 1);
  double worst_low = 1e9, worst_high = 0.0;
  for (int k = 0; k < dim; ++k) {
    const double ratio = empirical(k, k) / propagated(k, k);
    worst_low = std::min(worst_low, ratio);
    worst_high = std::max(worst_high, ratio);
    EXPECT_NEAR(ratio, 1.0, 0.15) << "residual entry " << k << ": empirical variance "
                                  << empirical(k, k) << " vs propagated " << propagated(k, k);
  }
  const double mean_chi2 = chi2_sum / kRealizations;
  EXPECT_NEAR(mean_chi2, dim, 0.10 * dim);
  std::cout << "[ imu_wss ] Monte-Carlo (" << kRealizations
            << " realizations, 18-D): empirical/propagated variance in [" << worst_low << ", "
            << worst_high << "], mean chi-square " << mean_chi2 << " (dim " << dim << ")\n";
}

}  // namespace
}  // namespace vipsodom::factors
