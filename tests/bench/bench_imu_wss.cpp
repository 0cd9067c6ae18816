// imu_wss: cost of preintegrating 1 s of 100 Hz IMU + wheel data, and of one factor
// evaluation with all four Jacobians (what Ceres pays per residual block and iteration).
#include <benchmark/benchmark.h>

#include "factors/test_imu_wss_trajectory.h"
#include "vipsodom/factors/imu_wss_factor.h"

namespace {

using namespace vipsodom;
using namespace vipsodom::factors;

struct Interval {
  test::VehicleTrajectory traj;
  ImuWssPreintegrationOptions options;
  std::vector<ImuMeasurement> imu;
  std::vector<WheelSpeedMeasurement> wheel;
  Interval() {
    options.wheel = traj.wheel;
    imu = test::imuSamples(traj, 0.0, 1.0, 100.0);
    wheel = test::wheelSpeeds(traj, 0.0, 1.0, 100.0);
  }
};

void BM_ImuWssPreintegrate1s100Hz(benchmark::State& state) {
  Interval data;
  data.options.use_wss = state.range(0) != 0;
  for (auto _ : state) {
    ImuWssPreintegration pre =
        data.options.use_wss
            ? ImuWssPreintegration(data.options, 0.0, 1.0, data.imu, data.wheel,
                                   Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero())
            : ImuWssPreintegration(data.options, 0.0, 1.0, data.imu, Eigen::Vector3d::Zero(),
                                   Eigen::Vector3d::Zero());
    benchmark::DoNotOptimize(pre.deltaP());
  }
}
BENCHMARK(BM_ImuWssPreintegrate1s100Hz)->Arg(1)->Arg(0)->ArgName("use_wss");

void BM_ImuWssFactorEvaluateWithJacobians(benchmark::State& state) {
  Interval data;
  data.options.use_wss = state.range(0) != 0;
  const ImuWssPreintegration pre =
      data.options.use_wss ? ImuWssPreintegration(data.options, 0.0, 1.0, data.imu, data.wheel,
                                                  Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero())
                           : ImuWssPreintegration(data.options, 0.0, 1.0, data.imu,
                                                  Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  const ImuWssFactor factor(X(0), V(0), X(1), V(1), pre, data.traj.gravity_w);
  const Values values = test::truthValues(data.traj.at(0.0), data.traj.at(1.0),
                                          Eigen::Vector3d(0.01, 0, 0), Eigen::Vector3d(0, 0.001, 0),
                                          Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  const int dim = factor.residualDimension();
  std::vector<double> residual(dim), j0(dim * 7), j1(dim * 9), j2(dim * 7), j3(dim * 9);
  double* jacobians[] = {j0.data(), j1.data(), j2.data(), j3.data()};
  const double* blocks[] = {values.data(X(0)), values.data(V(0)), values.data(X(1)),
                            values.data(V(1))};
  for (auto _ : state) {
    benchmark::DoNotOptimize(factor.evaluateUnwhitened(blocks, residual.data(), jacobians));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_ImuWssFactorEvaluateWithJacobians)->Arg(1)->Arg(0)->ArgName("use_wss");

}  // namespace
