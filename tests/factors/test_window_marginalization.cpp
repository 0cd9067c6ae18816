// A sliding window with all three sensor factors (IMU–WSS, reprojection, PS registration),
// marginalized oldest-first as VINS does (the oldest keyframe with the landmarks anchored in
// it), must keep the batch solution when every marginalization is linearized at the batch
// optimum: the marginalization prior preserves the gradient (with the robust-loss
// correction) and the Hessian of what it replaces.
#include <gtest/gtest.h>

#include <random>

#include "test_imu_wss_trajectory.h"
#include "vipsodom/factors/imu_wss_factor.h"
#include "vipsodom/factors/prior_factor.h"
#include "vipsodom/factors/ps_registration_factor.h"
#include "vipsodom/factors/reprojection_factor.h"
#include "vipsodom/graph/ceres_backend.h"
#include "vipsodom/graph/marginalizer.h"
#include "vipsodom/graph/so3.h"

namespace vipsodom::factors {
namespace {

SolverOptions tight() {
  SolverOptions options;
  options.linear_solver = "DENSE_QR";
  options.function_tolerance = options.gradient_tolerance = options.parameter_tolerance = 1e-16;
  options.max_iterations = 200;
  return options;
}

TEST(WindowMarginalization, MixedFactorsReproduceTheBatchSolution) {
  const test::VehicleTrajectory traj;
  std::mt19937 rng(17);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const int num_keyframes = 9;
  const double dt = 0.5;

  ImuWssPreintegrationOptions imu_options;
  imu_options.wheel = traj.wheel;
  FactorGraph graph;
  Values values;
  std::vector<Pose3> truth;
  for (int k = 0; k < num_keyframes; ++k) {
    const test::TruthSample s = traj.at(k * dt);
    truth.push_back(test::toPose(s));
    values.insert(X(k), truth.back());
    SpeedBias sb;
    sb.velocity = s.v_w;
    values.insert(V(k), sb);
  }
  graph.add(std::make_shared<Pose3PriorFactor>(X(0), truth[0], NoiseModel::isotropic(6, 1e-3)));
  graph.add(std::make_shared<EuclideanPriorFactor>(
      V(0), "SpeedBias", Eigen::Map<const Eigen::VectorXd>(values.data(V(0)), 9),
      NoiseModel::isotropic(9, 0.05)));
  for (int k = 0; k + 1 < num_keyframes; ++k) {
    auto imu = test::imuSamples(traj, k * dt, (k + 1) * dt, 100.0);
    for (auto& m : imu) {
      m.gyro += 2e-3 * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
      m.accel += 2e-2 * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
    }
    auto wheel = test::wheelSpeeds(traj, k * dt, (k + 1) * dt, 100.0);
    for (auto& w : wheel) w.speed += 0.01 * gauss(rng);
    graph.add(std::make_shared<ImuWssFactor>(
        X(k), V(k), X(k + 1), V(k + 1),
        ImuWssPreintegration(imu_options, k * dt, (k + 1) * dt, imu, wheel, Eigen::Vector3d::Zero(),
                             Eigen::Vector3d::Zero())));
  }

  // Forward camera (z along the body x axis) observing landmarks ahead.
  Eigen::Matrix3d R_b_c;
  R_b_c << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const Pose3 T_b_c(Eigen::Quaterniond(R_b_c), Eigen::Vector3d(1.5, 0.0, 1.0));
  const NoiseModel pixel_noise = NoiseModel::isotropic(2, 1.0 / 460.0);
  std::map<int, int> anchor_of;
  std::uniform_real_distribution<double> ahead(12.0, 20.0), side(-5.0, 5.0), up(0.0, 3.0);
  for (int j = 0; j < 40; ++j) {
    const Eigen::Vector3d p_w(ahead(rng), side(rng), up(rng));
    const int anchor = j % 4;  // landmarks anchored in the first four keyframes
    anchor_of[j] = anchor;
    const auto bearingFrom = [&](int k) {
      const Eigen::Vector3d p_c = (truth[k] * T_b_c).inverse() * p_w;
      Eigen::Vector3d noisy = p_c.normalized();
      noisy += 1e-3 * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
      return Eigen::Vector3d(noisy.normalized());
    };
    const Eigen::Vector3d f_anchor = bearingFrom(anchor);
    values.insert(L(j), InverseDepth{1.0 / ((truth[anchor] * T_b_c).inverse() * p_w).norm()});
    for (int k = anchor + 1; k < num_keyframes; ++k) {
      graph.add(std::make_shared<ReprojectionFactor>(X(anchor), X(k), L(j), f_anchor,
                                                     bearingFrom(k), T_b_c, pixel_noise));
    }
  }
  // Three parking slots seen from every keyframe.
  const std::vector<Eigen::Vector3d> slots = {{3, 3, 0}, {6, -3, 0}, {9, 3, 0}};
  for (std::size_t i = 0; i < slots.size(); ++i) {
    values.insert(S(i), Point3(slots[i] + Eigen::Vector3d(0.3, -0.2, 0.0)));
    for (int k = 0; k < num_keyframes; ++k) {
      const Eigen::Vector3d centre_b =
          truth[k].inverse() * slots[i] + 0.05 * Eigen::Vector3d(gauss(rng), gauss(rng), 0.0);
      graph.add(std::make_shared<PsRegistrationFactor>(X(k), S(i), centre_b,
                                                       NoiseModel::isotropic(3, 0.1)));
    }
  }

  Values batch = values;
  CeresBackend batch_backend(tight());
  ASSERT_TRUE(batch_backend.solve(graph, batch).usable);
  ASSERT_EQ(graph.factorsOfKind("imu_wss").size(), 8u);

  FactorGraph window = graph;
  Values current = batch;
  CeresBackend backend(tight());
  Marginalizer marginalizer;
  double worst = 0.0;
  for (int oldest = 0; oldest < 4; ++oldest) {
    std::set<Key> marginalize = {X(oldest), V(oldest)};
    for (const auto& [j, anchor] : anchor_of) {
      if (anchor == oldest) marginalize.insert(L(j));
    }
    ASSERT_TRUE(marginalizer.marginalizeKeys(window, current, marginalize));
    for (int k = oldest + 1; k < num_keyframes; ++k) {
      const Pose3 pose = current.at<Pose3>(X(k));
      current.update(
          X(k),
          Pose3(
              pose.rotation * so3::exp(0.005 * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng))),
              pose.translation + 0.02 * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng))));
    }
    ASSERT_TRUE(backend.solve(window, current).usable);
    for (int k = num_keyframes - 3; k < num_keyframes; ++k) {  // the last keyframes
      const Pose3 a = current.at<Pose3>(X(k)), b = batch.at<Pose3>(X(k));
      worst = std::max(
          {worst, (a.translation - b.translation).norm(), a.rotation.angularDistance(b.rotation),
           (current.at<SpeedBias>(V(k)).velocity - batch.at<SpeedBias>(V(k)).velocity).norm()});
    }
  }
  std::cout << "mixed window: worst deviation of the last keyframes from batch " << worst << "\n";
  EXPECT_LT(worst, 1e-6);
  // The batch estimate itself is sensible (noisy data, so not exact).
  EXPECT_LT((batch.at<Pose3>(X(num_keyframes - 1)).translation - truth.back().translation).norm(),
            0.1);
}

}  // namespace
}  // namespace vipsodom::factors
