// The production estimator factory, in its own translation unit: code that injects its own
// factory (tests) does not need odometry::makeEstimator at link time.
#include "vipsodom/experiments/run.h"

namespace vipsodom::experiments {

EstimatorFactory defaultEstimatorFactory() {
  return [](const YAML::Node& config, const std::string& context) {
    return odometry::makeEstimator(config, context);
  };
}

}  // namespace vipsodom::experiments
