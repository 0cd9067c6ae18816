// Corrupt sensor values that parse (finite, but absurd) never crash an estimator: the run
// either recovers with a reset (a continuous trajectory) or ends as a reported failure.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "common/sim_fixtures.h"
#include "vipsodom/odometry/estimator.h"

namespace vipsodom::odometry {
namespace {

YAML::Node method(const std::string& name) {
  return YAML::LoadFile(std::string(VIPSODOM_SOURCE_DIR) + "/experiments/configs/methods/" + name +
                        ".yaml");
}

class CorruptImuValue : public ::testing::TestWithParam<std::string> {};

TEST_P(CorruptImuValue, IsAResetOrAFailureNeverAnAbort) {
  datasets::Dataset dataset = testing::cachedSimulation("lot1", "straight_0deg", 1).dataset;
  ASSERT_GT(dataset.imu.size(), 300u);
  dataset.imu[200].gyro.x() = 1e300;  // finite, parses, and overflows the preintegration
  const RunOutput output = makeEstimator(method(GetParam()), GetParam())->run(dataset);
  if (output.failed) {
    EXPECT_FALSE(output.failure_reason.empty());
    return;
  }
  EXPECT_GE(output.resets, 1) << "the corrupt sample went unnoticed";
  ASSERT_FALSE(output.trajectory.empty());
  for (const auto& pose : output.trajectory) {
    ASSERT_TRUE(pose.p.allFinite()) << "at t = " << pose.t;
    ASSERT_TRUE(pose.q.coeffs().allFinite()) << "at t = " << pose.t;
  }
}

INSTANTIATE_TEST_SUITE_P(Methods, CorruptImuValue, ::testing::Values("vins", "ekf"));

}  // namespace
}  // namespace vipsodom::odometry
