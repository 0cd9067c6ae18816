// A noisy 3-D pose graph on a helix with loop closures, shared by graph tests and the
// backend benchmark.
#pragma once

#include <memory>
#include <random>
#include <vector>

#include "vipsodom/graph/factor_graph.h"
#include "vipsodom/graph/values.h"

namespace vipsodom::testing {

struct PoseGraphProblem {
  FactorGraph graph;
  Values initial;            // odometry-composed initial guess (drifts)
  std::vector<Pose3> truth;  // X(i)
  std::vector<FactorHandle> loop_closures;
  std::vector<FactorHandle> outliers;  // the loop closures that are gross outliers
};

struct PoseGraphSpec {
  int num_poses = 120;
  double odometry_sigma_translation = 0.05;
  double odometry_sigma_rotation = 0.01;
  int loop_every = 5;          // a loop closure from every loop_every-th pose of later turns
  double outlier_share = 0.0;  // share of loop closures replaced by gross outliers
                               // (deterministic: every round(1/share)-th one)
  RobustLoss loop_loss = RobustLoss::none();
  unsigned seed = 42;
};

// Poses on a helix (radius 10 m, 30 poses per turn, rising 0.5 m per turn); odometry
// between consecutive poses, loop closures to the pose one turn below.
PoseGraphProblem makeHelixPoseGraph(const PoseGraphSpec& spec);

// Translation RMSE of the poses X(0..n-1) in `values` against truth.
double translationRmse(const Values& values, const std::vector<Pose3>& truth);

}  // namespace vipsodom::testing
