// Per-frame cost of the front end with N = 110 features: image mode (CLAHE off/on, pyramid,
// forward + backward KLT, RANSAC, Shi–Tomasi refill) at 960×540 and 1920×1080, and
// measurement mode (selection, bearings through a fisheye model, RANSAC).
#include <benchmark/benchmark.h>

#include <random>

#include "frontend/frontend_test_scenes.h"
#include "vipsodom/frontend/frontend.h"

namespace {

namespace scenes = vipsodom::frontend::scenes;
using vipsodom::frontend::FeatureFrame;
using vipsodom::frontend::FeatureMeasurement;
using vipsodom::frontend::FrontendConfig;

// Frames 0..n-1 of a smooth motion, played forwards and backwards so the loop has no jump.
std::vector<cv::Mat> pingPongViews(int width, int height, int n) {
  const double margin = 0.15 * width;
  const cv::Mat texture = scenes::makeTexture(width + 2 * static_cast<int>(margin),
                                              height + 2 * static_cast<int>(margin), 7);
  std::vector<cv::Mat> frames;
  for (int k = 0; k < n; ++k)
    frames.push_back(scenes::renderView(texture, scenes::viewHomography(k, margin, {width, height}),
                                        {width, height}));
  for (int k = n - 2; k > 0; --k) frames.push_back(frames[k]);
  return frames;
}

void BM_FrontendImageMode(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0));
  const int height = width * 9 / 16;
  FrontendConfig config;
  config.mode = "images";
  config.max_features = 110;
  config.clahe = state.range(1) != 0;
  const auto camera = scenes::pinhole(width, height, 0.6 * width);
  auto tracker = vipsodom::frontend::makeFeatureTracker(config, camera);
  const auto frames = pingPongViews(width, height, 10);
  std::size_t i = 0;
  double t = 0.0, features = 0.0;
  for (auto _ : state) {
    const FeatureFrame f = tracker->track(t, frames[i++ % frames.size()], {});
    features += static_cast<double>(f.features.size());
    t += 0.05;
  }
  state.counters["features"] = features / static_cast<double>(state.iterations());
}
BENCHMARK(BM_FrontendImageMode)
    ->Args({960, 0})
    ->Args({1920, 0})
    ->Args({1920, 1})
    ->Unit(benchmark::kMillisecond);

// 250 landmarks seen by a 1920×1080 fisheye driving forward; 110 kept per frame.
void BM_FrontendMeasurementMode(benchmark::State& state) {
  const vipsodom::perception::KannalaBrandtCamera camera(1920, 1080, 520.0, 520.0, 959.5, 539.5,
                                                         {0.02, -0.005, 0.001, -0.0002});
  FrontendConfig config;
  config.mode = "measurements";
  config.max_features = 110;
  const auto points = scenes::randomScene(250, 70.0 * M_PI / 180.0, 4.0, 40.0, 3);
  std::mt19937_64 rng(4);
  std::normal_distribution<double> noise(0.0, 0.3);
  std::vector<std::vector<FeatureMeasurement>> frames;
  for (int k = 0; k < 20; ++k) {
    const Eigen::Vector3d p_c_shift(0.0, 0.0, -0.1 * (k < 10 ? k : 20 - k));
    std::vector<FeatureMeasurement> m;
    for (std::size_t j = 0; j < points.size(); ++j) {
      Eigen::Vector2d uv;
      if (!camera.project(points[j] + p_c_shift, &uv)) continue;
      uv += Eigen::Vector2d(noise(rng), noise(rng));
      if (camera.isInImage(uv)) m.push_back({j, uv});
    }
    frames.push_back(m);
  }
  auto tracker = vipsodom::frontend::makeFeatureTracker(config, camera);
  std::size_t i = 0;
  double t = 0.0, features = 0.0;
  for (auto _ : state) {
    // Ids dropped once stay dropped: start over when the loop begins again.
    if (i % frames.size() == 0) tracker->reset();
    const FeatureFrame f = tracker->track(t, cv::Mat(), frames[i++ % frames.size()]);
    features += static_cast<double>(f.features.size());
    t += 0.05;
  }
  state.counters["features"] = features / static_cast<double>(state.iterations());
}
BENCHMARK(BM_FrontendMeasurementMode)->Unit(benchmark::kMicrosecond);

}  // namespace
