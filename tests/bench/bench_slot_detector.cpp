// Per-frame time of the classical and the learned parking-slot detector on a 576x576 BEV
// (11.32 m): a drawn row of perpendicular slots on textured ground, and (when present) a
// real PS2.0 image resized to 576x576.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vipsodom/perception/slot_detector_classical.h"
#include "vipsodom/perception/slot_detector_learned.h"

namespace {

using vipsodom::perception::ClassicalSlotDetector;

cv::Mat drawnScene() {
  cv::Mat low(9, 9, CV_32F);
  cv::RNG rng(1);
  rng.fill(low, cv::RNG::UNIFORM, 70, 120);
  cv::resize(low, low, cv::Size(576, 576), 0, 0, cv::INTER_CUBIC);
  cv::Mat gray;
  low.convertTo(gray, CV_8U);
  cv::Mat img;
  cv::cvtColor(gray, img, cv::COLOR_GRAY2BGR);
  const double px = 576 / 11.32;
  cv::line(img, {30, 200}, {546, 200}, cv::Scalar::all(210), 8, cv::LINE_AA);
  for (int k = 0; k < 4; ++k) {
    const int x = static_cast<int>(60 + k * 2.5 * px);
    cv::line(img, {x, 200}, {x, static_cast<int>(200 + 5 * px)}, cv::Scalar::all(210), 8,
             cv::LINE_AA);
  }
  cv::GaussianBlur(img, img, cv::Size(0, 0), 0.8);
  return img;
}

void BM_ClassicalSlotDetectorDrawn576(benchmark::State& state) {
  const cv::Mat image = drawnScene();
  const ClassicalSlotDetector detector;
  for (auto _ : state) benchmark::DoNotOptimize(detector.detect(image, 11.32 / 576));
}
BENCHMARK(BM_ClassicalSlotDetectorDrawn576)->Unit(benchmark::kMillisecond);

void BM_ClassicalSlotDetectorRealPs2At576(benchmark::State& state) {
  const char* env = std::getenv("VIPS_SHARED_DATA");
  const std::filesystem::path dir =
      std::filesystem::path(env ? env : VIPSODOM_SHARED_DATA_DIR) / "ps2-sample";
  cv::Mat image = cv::imread((dir / "20160816-1-1540.jpg").string(), cv::IMREAD_COLOR);
  if (image.empty()) {
    state.SkipWithError("PS2.0 sample not found");
    return;
  }
  cv::resize(image, image, cv::Size(576, 576), 0, 0, cv::INTER_AREA);
  const ClassicalSlotDetector detector;
  for (auto _ : state) benchmark::DoNotOptimize(detector.detect(image, 10.0 / 576));
}
BENCHMARK(BM_ClassicalSlotDetectorRealPs2At576)->Unit(benchmark::kMillisecond);

// The learned detector on the same drawn 576x576 frame (11.32 m): the network alone
// (resampling to the training scale, inference, decoding) and the whole detector (plus the
// classical line stage for branch directions and the slot inference). Run with
// OPENCV_FOR_THREADS_NUM=1 (or taskset -c 0) for the one-core figure.
void BM_LearnedMarkingPointNetwork576(benchmark::State& state) {
  const cv::Mat image = drawnScene();
  const vipsodom::perception::LearnedSlotDetector detector;
  for (auto _ : state) benchmark::DoNotOptimize(detector.detectPoints(image, 11.32 / 576, 0.3));
}
BENCHMARK(BM_LearnedMarkingPointNetwork576)->Unit(benchmark::kMillisecond);

void BM_LearnedSlotDetectorDrawn576(benchmark::State& state) {
  const cv::Mat image = drawnScene();
  const vipsodom::perception::LearnedSlotDetector detector;
  for (auto _ : state) benchmark::DoNotOptimize(detector.detect(image, 11.32 / 576));
}
BENCHMARK(BM_LearnedSlotDetectorDrawn576)->Unit(benchmark::kMillisecond);

void BM_LearnedSlotDetectorModelLoad(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(vipsodom::perception::LearnedSlotDetector());
}
BENCHMARK(BM_LearnedSlotDetectorModelLoad)->Unit(benchmark::kMillisecond);

}  // namespace
