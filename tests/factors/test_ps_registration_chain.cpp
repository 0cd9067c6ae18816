// A vehicle drives 10 keyframes down a parking aisle past 6 slots; noisy wheel-style odometry
// (between factors) plus weighted PS registration recovers poses and slots within the noise.
// The simulated BEV detection noise grows with the distance from the BEV centre as
// σ = σ0 · exp(d / 2), the model under which the paper's α (∝ exp(−d)) is the right weight.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "vipsodom/factors/between_factor.h"
#include "vipsodom/factors/prior_factor.h"
#include "vipsodom/factors/ps_registration_factor.h"
#include "vipsodom/factors/slot_weighting.h"
#include "vipsodom/graph/ceres_backend.h"
#include "vipsodom/graph/factor_graph.h"
#include "vipsodom/graph/so3.h"

namespace vipsodom::factors {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr int kPoses = 10;
constexpr int kSlots = 6;
constexpr double kGroundZ = -0.4;          // IMU 0.4 m above a flat floor, world z up
constexpr double kBevHalfSizeM = 8.0;      // BEV covers ±8 m around the vehicle
constexpr double kBevMetresPerPx = 0.02;   // 800 px half size
constexpr double kDetectionSigma0 = 0.03;  // m, at the BEV centre
// Odometry per step, body frame: wheel odometry drifts horizontally and in heading; height,
// roll and pitch are well known (flat floor, gravity seen by the IMU), as in the full system.
const Eigen::Matrix<double, 6, 1> kOdometrySigmas =
    (Eigen::Matrix<double, 6, 1>() << 0.02, 0.02, 0.005, 0.001, 0.001, 0.004).finished();

const std::array<Vector2d, 4> kSlotShape = {Vector2d(-1.25, -2.65), Vector2d(1.25, -2.65),
                                            Vector2d(1.25, 2.65), Vector2d(-1.25, 2.65)};

struct Scenario {
  std::vector<Pose3> poses;
  std::vector<Vector3d> slots;  // (x, y, yaw); the centre is (x, y, kGroundZ)
};

Scenario makeScenario() {
  Scenario s;
  for (int k = 0; k < kPoses; ++k) {
    const double x = 1.2 * k;
    Pose3 T_w_b =
        Pose3::fromYaw(0.08 * std::sin(0.6 * k), Vector3d(x, 0.3 * std::sin(0.4 * k), 0.0));
    T_w_b.rotation =
        T_w_b.rotation * so3::exp(Vector3d(0.01 * std::cos(k), 0.015 * std::sin(k), 0));
    s.poses.push_back(T_w_b);
  }
  for (int i = 0; i < kSlots; ++i) {
    const double side = i % 2 == 0 ? 1.0 : -1.0;
    // Perpendicular slots, entrance towards the aisle: the slot's x axis runs along the aisle.
    s.slots.emplace_back(1.5 + 3.0 * (i / 2), side * 4.5, side > 0 ? 0.0 : M_PI);
  }
  return s;
}

struct Observation {
  int pose = 0, slot = 0;
  double alpha = 1.0;
  Vector3d centre_b;
  std::array<Vector3d, 4> corners_b;
};

struct Realization {
  std::vector<Observation> observations;
  std::vector<Pose3> odometry;  // noisy T_bk_bk+1
};

Vector3d slotCentreWorld(const Vector3d& slot) { return Vector3d(slot.x(), slot.y(), kGroundZ); }

Realization simulate(const Scenario& s, std::mt19937& rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  const auto noise3 = [&](double sigma) {
    return Vector3d(sigma * gauss(rng), sigma * gauss(rng), sigma * gauss(rng));
  };
  Realization r;
  for (int k = 0; k < kPoses; ++k) {
    std::vector<Observation> frame;
    std::vector<Vector2d> centres_px;
    const Pose3 T_b_w = s.poses[k].inverse();
    for (int i = 0; i < kSlots; ++i) {
      const Vector3d centre_b = T_b_w * slotCentreWorld(s.slots[i]);
      const double d = centre_b.head<2>().norm() / kBevHalfSizeM;
      if (d > 1.0) continue;  // outside the BEV image
      const double sigma = kDetectionSigma0 * std::exp(0.5 * d);
      Observation o;
      o.pose = k;
      o.slot = i;
      o.centre_b = centre_b + noise3(sigma);
      const Eigen::Matrix2d R = Eigen::Rotation2Dd(s.slots[i].z()).toRotationMatrix();
      for (int c = 0; c < 4; ++c) {
        const Vector2d corner_w = s.slots[i].head<2>() + R * kSlotShape[c];
        o.corners_b[c] = T_b_w * Vector3d(corner_w.x(), corner_w.y(), kGroundZ) + noise3(sigma);
      }
      frame.push_back(o);
      // BEV pixel of the slot centre: image centre under the vehicle, u right, v forward-down.
      centres_px.emplace_back(800.0 - centre_b.y() / kBevMetresPerPx,
                              800.0 - centre_b.x() / kBevMetresPerPx);
    }
    const auto alphas =
        slotObservationWeights(centres_px, Vector2d(800.0, 800.0), kBevHalfSizeM / kBevMetresPerPx);
    for (std::size_t j = 0; j < frame.size(); ++j) {
      frame[j].alpha = alphas[j];
      r.observations.push_back(frame[j]);
    }
  }
  for (int k = 0; k + 1 < kPoses; ++k) {
    const Pose3 T_k_k1 = s.poses[k].inverse() * s.poses[k + 1];
    Eigen::Matrix<double, 6, 1> n;
    for (int j = 0; j < 6; ++j) n[j] = kOdometrySigmas[j] * gauss(rng);
    r.odometry.emplace_back(T_k_k1.rotation * so3::exp(n.tail<3>()),
                            T_k_k1.translation + n.head<3>());
  }
  return r;
}

struct Errors {
  double pose_max = 0.0, pose_rms = 0.0;
  double slot_max = 0.0, slot_rms = 0.0;  // horizontal centre error
  double slot_yaw_max = 0.0;
  double dead_reckoning_max = 0.0;
};

Errors solveScenario(const Scenario& s, const Realization& r, bool reweight, bool use_corners) {
  PsRegistrationConfig config;
  config.sigma = 0.04;  // mean detection sigma; α redistributes it within each keyframe
  config.sigma_z = 0.04;
  // Cauchy with its knee at 2 sigma: inliers (up to 1.65 σ0 at the BEV rim) stay nearly
  // quadratic, so the test measures the weighting rather than the kernel's efficiency loss.
  config.loss = RobustLoss::cauchy(2.0);
  FactorGraph graph;
  Values values;
  graph.add(std::make_shared<Pose3PriorFactor>(X(0), s.poses[0], NoiseModel::isotropic(6, 1e-3)));
  values.insert(X(0), s.poses[0]);
  for (int k = 0; k + 1 < kPoses; ++k) {
    graph.add(std::make_shared<Pose3BetweenFactor>(X(k), X(k + 1), r.odometry[k],
                                                   NoiseModel::diagonal(kOdometrySigmas)));
    values.insert(X(k + 1), values.at<Pose3>(X(k)) * r.odometry[k]);  // dead reckoning
  }
  Errors errors;
  for (int k = 0; k < kPoses; ++k) {
    errors.dead_reckoning_max =
        std::max(errors.dead_reckoning_max,
                 (values.at<Pose3>(X(k)).translation - s.poses[k].translation).norm());
  }
  for (const Observation& o : r.observations) {
    const double alpha = reweight ? o.alpha : 1.0;
    const Pose3 T_w_b = values.at<Pose3>(X(o.pose));
    if (use_corners) {
      // The shape is the slot type's known size (as PSDet completes corners from the slot
      // dimensions); the initial pose comes from the first sighting.
      if (!values.exists(S(o.slot))) {
        std::array<Vector2d, 4> corners_w;
        for (int c = 0; c < 4; ++c) corners_w[c] = (T_w_b * o.corners_b[c]).head<2>();
        values.insert(S(o.slot), Point3(slotFrameFromCorners(corners_w, nullptr)));
      }
      graph.add(std::make_shared<PsCornerRegistrationFactor>(
          X(o.pose), S(o.slot), o.corners_b, kSlotShape, config.cornerNoise(alpha), config.loss));
    } else {
      if (!values.exists(S(o.slot))) values.insert(S(o.slot), Point3(T_w_b * o.centre_b));
      graph.add(std::make_shared<PsRegistrationFactor>(X(o.pose), S(o.slot), o.centre_b,
                                                       config.centreNoise(alpha), config.loss));
    }
  }
  CeresBackend backend;
  const SolveSummary summary = backend.solve(graph, values);
  EXPECT_TRUE(summary.usable) << summary.termination;

  double pose_sum = 0.0, slot_sum = 0.0;
  for (int k = 0; k < kPoses; ++k) {
    const double e = (values.at<Pose3>(X(k)).translation - s.poses[k].translation).norm();
    errors.pose_max = std::max(errors.pose_max, e);
    pose_sum += e * e;
  }
  for (int i = 0; i < kSlots; ++i) {
    const Point3 estimate = values.at<Point3>(S(i));
    const double e = (estimate.head<2>() - s.slots[i].head<2>()).norm();
    errors.slot_max = std::max(errors.slot_max, e);
    slot_sum += e * e;
    if (use_corners) {
      const double yaw_error = std::remainder(estimate.z() - s.slots[i].z(), 2.0 * M_PI);
      errors.slot_yaw_max = std::max(errors.slot_yaw_max, std::abs(yaw_error));
    } else {
      EXPECT_NEAR(estimate.z(), kGroundZ, 0.1) << "slot " << i;
    }
  }
  errors.pose_rms = std::sqrt(pose_sum / kPoses);
  errors.slot_rms = std::sqrt(slot_sum / kSlots);
  return errors;
}

TEST(PsRegistrationChain, EveryKeyframeSeesSeveralSlots) {
  const Scenario s = makeScenario();
  std::mt19937 rng(1);
  const Realization r = simulate(s, rng);
  std::vector<int> per_pose(kPoses, 0), per_slot(kSlots, 0);
  for (const auto& o : r.observations) {
    ++per_pose[o.pose];
    ++per_slot[o.slot];
  }
  for (int k = 0; k < kPoses; ++k) EXPECT_GE(per_pose[k], 2) << "pose " << k;
  for (int i = 0; i < kSlots; ++i) EXPECT_GE(per_slot[i], 3) << "slot " << i;
}

TEST(PsRegistrationChain, RecoversPosesAndSlotsWithinTheNoise) {
  const Scenario s = makeScenario();
  std::mt19937 rng(2024);
  const Realization r = simulate(s, rng);
  const Errors e = solveScenario(s, r, /*reweight=*/true, /*use_corners=*/false);
  std::printf(
      "PS chain (centre, alpha): dead reckoning max %.3f m -> poses max %.3f m rms %.3f "
      "m; slots max %.3f m rms %.3f m (%zu observations)\n",
      e.dead_reckoning_max, e.pose_max, e.pose_rms, e.slot_max, e.slot_rms, r.observations.size());
  EXPECT_GT(e.dead_reckoning_max, 0.05);  // the slots have drift to remove
  EXPECT_LT(e.pose_max, e.dead_reckoning_max);
  // Within the noise: a pose or slot error below twice the detection sigma at the BEV rim.
  const double noise_level = kDetectionSigma0 * std::exp(0.5);
  EXPECT_LT(e.pose_max, 2.0 * noise_level);
  EXPECT_LT(e.slot_max, 2.0 * noise_level);
}

TEST(PsRegistrationChain, CornerVariantRecoversSlotPoses) {
  const Scenario s = makeScenario();
  std::mt19937 rng(2024);
  const Realization r = simulate(s, rng);
  const Errors e = solveScenario(s, r, /*reweight=*/true, /*use_corners=*/true);
  std::printf(
      "PS chain (corners, alpha): poses max %.3f m rms %.3f m; slots max %.3f m, yaw max "
      "%.2f deg\n",
      e.pose_max, e.pose_rms, e.slot_max, e.slot_yaw_max * 180.0 / M_PI);
  const double noise_level = kDetectionSigma0 * std::exp(0.5);
  EXPECT_LT(e.pose_max, 2.0 * noise_level);
  EXPECT_LT(e.slot_max, 2.0 * noise_level);
  EXPECT_LT(e.slot_yaw_max, 2.0 * noise_level / 2.65);  // corner noise over the half length
}

TEST(PsRegistrationChain, SlotEstimateIsTheAlphaWeightedMean) {
  // Two fixed keyframes disagree about one slot; without a robust loss the solution is the
  // α-weighted mean of the two world-frame observations (α enters as information × α).
  const std::vector<double> alphas = alpha({100.0, 500.0}, 400.0);  // one keyframe's weights
  const Pose3 T_w_b0 = Pose3::fromYaw(0.2, Vector3d(0, 0, 0));
  const Pose3 T_w_b1 = Pose3::fromYaw(-0.4, Vector3d(3, 1, 0));
  const Vector3d slot_w(4.0, 3.0, kGroundZ);
  const Vector3d z0 = slot_w + Vector3d(0.10, -0.05, 0.02);
  const Vector3d z1 = slot_w + Vector3d(-0.08, 0.12, -0.04);
  PsRegistrationConfig config;
  FactorGraph graph;
  graph.add(std::make_shared<PsRegistrationFactor>(
      X(0), S(0), T_w_b0.inverse() * z0, config.centreNoise(alphas[0]), RobustLoss::none()));
  graph.add(std::make_shared<PsRegistrationFactor>(
      X(1), S(0), T_w_b1.inverse() * z1, config.centreNoise(alphas[1]), RobustLoss::none()));
  Values values;
  values.insert(X(0), T_w_b0);
  values.insert(X(1), T_w_b1);
  values.insert(S(0), Point3(slot_w));
  CeresBackend backend;
  ASSERT_TRUE(backend.solve(graph, values, {X(0), X(1)}).usable);
  const Vector3d expected = (alphas[0] * z0 + alphas[1] * z1) / (alphas[0] + alphas[1]);
  EXPECT_LT((values.at<Point3>(S(0)) - expected).norm(), 1e-4);  // solver tolerance
  EXPECT_GT((expected - 0.5 * (z0 + z1)).norm(), 0.01);          // differs from the plain mean
}

TEST(PsRegistrationChain, ReweightingMonteCarlo) {
  // Paired Monte Carlo: the same realizations solved with α and with α = 1. In this scenario
  // the slots' BEV distances only span d ≈ 0.55–1 and α is normalized per keyframe, so the
  // measured gain is within the Monte-Carlo noise (α better in about half the runs); the test
  // guards against a reweighting that hurts and prints the figures.
  const Scenario s = makeScenario();
  std::mt19937 rng(77);
  double weighted = 0.0, uniform = 0.0;
  int wins = 0;
  const int trials = 100;
  for (int t = 0; t < trials; ++t) {
    const Realization r = simulate(s, rng);
    const Errors a = solveScenario(s, r, true, false);
    const Errors u = solveScenario(s, r, false, false);
    const double mse_a = a.slot_rms * a.slot_rms + a.pose_rms * a.pose_rms;
    const double mse_u = u.slot_rms * u.slot_rms + u.pose_rms * u.pose_rms;
    weighted += mse_a;
    uniform += mse_u;
    wins += mse_a < mse_u ? 1 : 0;
  }
  std::printf(
      "PS chain Monte Carlo (%d runs): mean squared error with alpha %.5f m^2, without "
      "%.5f m^2; alpha better in %d runs\n",
      trials, weighted / trials, uniform / trials, wins);
  EXPECT_LT(weighted, 1.01 * uniform);
}

}  // namespace
}  // namespace vipsodom::factors
