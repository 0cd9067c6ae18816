#include "pose_graph_fixtures.h"

#include <cmath>

#include "vipsodom/factors/between_factor.h"
#include "vipsodom/factors/prior_factor.h"
#include "vipsodom/graph/so3.h"

namespace vipsodom::testing {

namespace {

Pose3 perturb(const Pose3& pose, std::mt19937& rng, double sigma_t, double sigma_r) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  const Eigen::Vector3d dt(gauss(rng), gauss(rng), gauss(rng));
  const Eigen::Vector3d dr(gauss(rng), gauss(rng), gauss(rng));
  return Pose3(pose.rotation * so3::exp(sigma_r * dr), pose.translation + sigma_t * dt);
}

}  // namespace

PoseGraphProblem makeHelixPoseGraph(const PoseGraphSpec& spec) {
  PoseGraphProblem problem;
  std::mt19937 rng(spec.seed);
  const int per_turn = 30;
  for (int i = 0; i < spec.num_poses; ++i) {
    const double angle = 2.0 * M_PI * i / per_turn;
    const Eigen::Vector3d p(10.0 * std::cos(angle), 10.0 * std::sin(angle), 0.5 * i / per_turn);
    const Eigen::Quaterniond q(Eigen::AngleAxisd(angle + M_PI / 2, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.1 * std::sin(angle), Eigen::Vector3d::UnitX()));
    problem.truth.emplace_back(q, p);
  }
  Eigen::Matrix<double, 6, 1> sigmas;
  sigmas << Eigen::Vector3d::Constant(spec.odometry_sigma_translation),
      Eigen::Vector3d::Constant(spec.odometry_sigma_rotation);
  const NoiseModel odometry_noise = NoiseModel::diagonal(sigmas);
  problem.graph.add(std::make_shared<factors::Pose3PriorFactor>(X(0), problem.truth[0],
                                                                NoiseModel::isotropic(6, 1e-3)));
  Pose3 composed = problem.truth[0];
  problem.initial.insert(X(0), composed);
  for (int i = 1; i < spec.num_poses; ++i) {
    const Pose3 measured = perturb(problem.truth[i - 1].inverse() * problem.truth[i], rng,
                                   spec.odometry_sigma_translation, spec.odometry_sigma_rotation);
    problem.graph.add(
        std::make_shared<factors::Pose3BetweenFactor>(X(i - 1), X(i), measured, odometry_noise));
    composed = composed * measured;
    problem.initial.insert(X(i), composed);
  }
  std::uniform_int_distribution<int> random_pose(0, spec.num_poses - 1);
  // Deterministic outlier pattern: every `period`-th loop closure is an outlier.
  const int period =
      spec.outlier_share > 0.0 ? static_cast<int>(std::lround(1.0 / spec.outlier_share)) : 0;
  int loop_index = 0;
  for (int i = per_turn; i < spec.num_poses; i += spec.loop_every, ++loop_index) {
    int j = i - per_turn;
    Pose3 measured = perturb(problem.truth[j].inverse() * problem.truth[i], rng,
                             spec.odometry_sigma_translation, spec.odometry_sigma_rotation);
    if (period > 0 && loop_index % period == period / 2) {
      // Gross outlier: a closure to a random pose with a random relative transform.
      j = random_pose(rng);
      measured = perturb(Pose3(), rng, 5.0, 1.0);
    }
    if (j == i) continue;
    const FactorHandle handle = problem.graph.add(std::make_shared<factors::Pose3BetweenFactor>(
        X(j), X(i), measured, odometry_noise, spec.loop_loss));
    problem.loop_closures.push_back(handle);
    if (period > 0 && loop_index % period == period / 2) problem.outliers.push_back(handle);
  }
  return problem;
}

double translationRmse(const Values& values, const std::vector<Pose3>& truth) {
  double sum = 0.0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    sum += (values.at<Pose3>(X(i)).translation - truth[i].translation).squaredNorm();
  }
  return std::sqrt(sum / truth.size());
}

}  // namespace vipsodom::testing
