// Solves a two-pose problem through the installed headers and libraries.
#include <vipsodom/factors/between_factor.h>
#include <vipsodom/factors/prior_factor.h>
#include <vipsodom/graph/ceres_backend.h>
#include <iostream>

int main() {
  using namespace vipsodom;
  FactorGraph graph;
  graph.add(
      std::make_shared<factors::Pose3PriorFactor>(X(0), Pose3(), NoiseModel::isotropic(6, 0.1)));
  graph.add(std::make_shared<factors::Pose3BetweenFactor>(
      X(0), X(1), Pose3::fromYaw(0.0, {1, 0, 0}), NoiseModel::isotropic(6, 0.1)));
  Values values;
  values.insert(X(0), Pose3::fromYaw(0.2, {0.3, 0, 0}));
  values.insert(X(1), Pose3());
  CeresBackend backend;
  backend.solve(graph, values);
  const double x = values.at<Pose3>(X(1)).translation.x();
  std::cout << "x1.x = " << x << "\n";
  return std::abs(x - 1.0) < 1e-6 ? 0 : 1;
}
