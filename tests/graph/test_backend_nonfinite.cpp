// A non-finite variable never reaches Ceres (whose manifold code aborts the process on one):
// the solve reports itself unusable and names the variable.
#include <gtest/gtest.h>

#include <limits>

#include "vipsodom/factors/prior_factor.h"
#include "vipsodom/graph/ceres_backend.h"
#include "vipsodom/graph/factor_graph.h"

namespace vipsodom {
namespace {

TEST(CeresBackend, NonFiniteVariableIsAnUnusableSolveNotAnAbort) {
  FactorGraph graph;
  Values values;
  Pose3 start = Pose3::fromYaw(0.1, {0.5, 0, 0});
  start.translation.x() = std::numeric_limits<double>::quiet_NaN();
  values.insert(X(2), start);
  graph.add(
      std::make_shared<factors::Pose3PriorFactor>(X(2), Pose3(), NoiseModel::isotropic(6, 0.5)));
  CeresBackend backend{SolverOptions{}};
  const SolveSummary summary = backend.solve(graph, values);
  EXPECT_FALSE(summary.usable);
  EXPECT_NE(summary.termination.find("x2"), std::string::npos) << summary.termination;

  // The same backend solves again once the value is finite.
  values.update(X(2), Pose3::fromYaw(0.1, {0.5, 0, 0}));
  EXPECT_TRUE(backend.solve(graph, values).usable);
  EXPECT_NEAR(values.at<Pose3>(X(2)).translation.norm(), 0.0, 1e-6);
}

}  // namespace
}  // namespace vipsodom
