// Per-frame cost of IPM BEV synthesis (576x576 px over 11.32 m) from four fisheye images,
// at 960x540 and at the full 1920x1080, and the one-off cost of building the tables.
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>

#include "vipsodom/perception/bev_stitcher.h"

namespace {

using namespace vipsodom::perception;

Eigen::Isometry3d lookingAt(const Eigen::Vector3d& position, double heading, double pitch_down) {
  const Eigen::Vector3d z(std::cos(pitch_down) * std::cos(heading),
                          std::cos(pitch_down) * std::sin(heading), -std::sin(pitch_down));
  const Eigen::Vector3d x(std::sin(heading), -std::cos(heading), 0.0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = position;
  return T;
}

// The real surround rig when ../shared/data is present, else a rig of the same shape.
CameraRig fullResolutionRig() {
  const std::string path = std::string(VIPSODOM_SHARED_DATA_DIR) + "/surround-rig/hw.prototxt";
  if (std::filesystem::exists(path)) return importSurroundRigPrototxt(path).rig;
  CameraRig rig;
  const auto camera =
      std::make_shared<KannalaBrandtCamera>(1920, 1080, 470.0, 470.5, 955.0, 540.0,
                                            std::array<double, 4>{0.064, -0.011, 0.0015, -0.0006});
  const double deg = M_PI / 180.0;
  rig.addCamera("front", camera, lookingAt({3.9, 0.0, 0.5}, 0.0, 30 * deg));
  rig.addCamera("left", camera, lookingAt({2.1, 1.0, 0.66}, 90 * deg, 23 * deg));
  rig.addCamera("rear", camera, lookingAt({-0.94, 0.0, 0.66}, 180 * deg, 23 * deg));
  rig.addCamera("right", camera, lookingAt({2.1, -1.0, 0.66}, -90 * deg, 20 * deg));
  return rig;
}

BevGeometry carCentredBev() {
  BevGeometryConfig config;
  config.center_b = Eigen::Vector2d(1.464, 0.0);
  return BevGeometry(config);
}

BevStitcherOptions options(double blend_band_deg) {
  BevStitcherOptions o;
  o.blend_band_deg = blend_band_deg;
  o.masked_region_b =
      Eigen::AlignedBox2d(Eigen::Vector2d(-0.944, -0.98), Eigen::Vector2d(3.872, 0.98));
  return o;
}

// args: {scale percent, blend band in degrees}
void BM_IpmStitchFrame(benchmark::State& state) {
  const double scale = state.range(0) / 100.0;
  const CameraRig rig = fullResolutionRig().scaled(scale);
  const BevStitcher stitcher(rig, carCentredBev(), options(static_cast<double>(state.range(1))));
  std::vector<cv::Mat> images;
  cv::RNG rng(1);
  for (const auto& cam : rig.cameras()) {
    cv::Mat image(cam.model->height(), cam.model->width(), CV_8UC3);
    rng.fill(image, cv::RNG::UNIFORM, 0, 255);
    images.push_back(image);
  }
  cv::Mat bev;
  for (auto _ : state) {
    stitcher.stitch(images, bev);
    benchmark::DoNotOptimize(bev.data);
  }
  state.SetLabel(std::to_string(rig.camera(0).model->width()) + "x" +
                 std::to_string(rig.camera(0).model->height()) + " BGR inputs, 576x576 BEV" +
                 (state.range(1) > 0 ? ", feathered seams" : ", best camera per pixel"));
}
BENCHMARK(BM_IpmStitchFrame)
    ->Args({50, 0})
    ->Args({100, 0})
    ->Args({50, 8})
    ->Args({100, 8})
    ->Unit(benchmark::kMillisecond);

void BM_IpmBuildTables(benchmark::State& state) {
  const CameraRig rig = fullResolutionRig();
  const BevGeometry bev = carCentredBev();
  for (auto _ : state) {
    const BevStitcher stitcher(rig, bev, options(0.0));
    benchmark::DoNotOptimize(stitcher.validMask().data);
  }
}
BENCHMARK(BM_IpmBuildTables)->Unit(benchmark::kMillisecond);

}  // namespace
