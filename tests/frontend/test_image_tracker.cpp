// Image mode on a synthetic texture seen through known homographies: KLT accuracy, the
// forward–backward check on a region that changes, ids, CLAHE and input checks.
#include <gtest/gtest.h>

#include <map>

#include "frontend_test_scenes.h"
#include "vipsodom/frontend/frontend.h"

namespace vipsodom::frontend {
namespace {

constexpr int kWidth = 640, kHeight = 480;
constexpr double kMargin = 80.0;  // texture border beyond the first view

FrontendConfig imageConfig() {
  FrontendConfig c;
  c.mode = "images";
  c.max_features = 150;
  c.min_distance_px = 20.0;
  return c;
}

struct HomographyRun {
  std::vector<double> errors_px;  // |tracked − homography-mapped| of every continuing track
  std::vector<int> continuing_per_frame;
  int rejected = 0;
  std::uint64_t max_id = 0;
  std::vector<std::uint64_t> first_frame_ids;
};

// Tracks `frames` views of one texture; for every feature the position at its first frame,
// mapped by G_k G_j⁻¹, is the truth in frame k.
HomographyRun runHomographies(const FrontendConfig& config, int frames, double gain_last = 1.0) {
  const cv::Size size(kWidth, kHeight);
  const cv::Mat texture = scenes::makeTexture(kWidth + 2 * static_cast<int>(kMargin),
                                              kHeight + 2 * static_cast<int>(kMargin), 11);
  const auto camera = scenes::pinhole(kWidth, kHeight);
  auto tracker = makeFeatureTracker(config, camera);
  struct Birth {
    int frame;
    Eigen::Vector2d uv;
  };
  std::map<std::uint64_t, Birth> births;
  HomographyRun run;
  for (int k = 0; k < frames; ++k) {
    const Eigen::Matrix3d G_k = scenes::viewHomography(k, kMargin, size);
    cv::Mat image = scenes::renderView(texture, G_k, size);
    if (k == frames - 1 && gain_last != 1.0) image.convertTo(image, CV_8U, gain_last);
    const FeatureFrame frame = tracker->track(0.05 * k, image, {});
    run.rejected += frame.rejected_outliers;
    int continuing = 0;
    for (const TrackedFeature& f : frame.features) {
      run.max_id = std::max(run.max_id, f.id);
      if (k == 0) run.first_frame_ids.push_back(f.id);
      const auto birth = births.find(f.id);
      if (birth == births.end()) {
        EXPECT_EQ(f.track_length, 1);
        births[f.id] = {k, f.uv};
        continue;
      }
      ++continuing;
      EXPECT_EQ(f.track_length, k - birth->second.frame + 1);
      const Eigen::Matrix3d G_j = scenes::viewHomography(birth->second.frame, kMargin, size);
      const Eigen::Vector2d truth = scenes::applyHomography(G_k * G_j.inverse(), birth->second.uv);
      run.errors_px.push_back((f.uv - truth).norm());
    }
    if (k > 0) run.continuing_per_frame.push_back(continuing);
  }
  return run;
}

TEST(ImageTracker, KltRecoversHomographyMotionToHalfAPixel) {
  const FrontendConfig config = imageConfig();
  const HomographyRun run = runHomographies(config, 6);
  ASSERT_EQ(run.first_frame_ids.size(), 150u);
  for (int n : run.continuing_per_frame) EXPECT_GE(n, 130);  // few tracks lost per frame
  const double median = scenes::percentile(run.errors_px, 0.5);
  const double p95 = scenes::percentile(run.errors_px, 0.95);
  // Measured: median 0.056 px, 95th percentile 0.16 px, max 0.42 px (722 track points).
  EXPECT_LE(median, 0.1);
  EXPECT_LE(p95, 0.5);
  // The scene is a plane; the RANSAC still has to accept (nearly) every track.
  EXPECT_LE(run.rejected, 15);
}

TEST(ImageTracker, IdsAreSequentialFromZero) {
  const HomographyRun run = runHomographies(imageConfig(), 3);
  ASSERT_EQ(run.first_frame_ids.size(), 150u);
  std::vector<std::uint64_t> ids = run.first_frame_ids;
  std::sort(ids.begin(), ids.end());
  for (std::size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(ids[i], i);
  EXPECT_LT(run.max_id, perception::kSlotCornerFeatureIdBit);
}

TEST(ImageTracker, ClaheKeepsTracksThroughABrightnessDrop) {
  FrontendConfig config = imageConfig();
  config.clahe = true;
  const HomographyRun run = runHomographies(config, 4, /*gain_last=*/0.6);
  config.clahe = false;
  const HomographyRun plain = runHomographies(config, 4, /*gain_last=*/0.6);
  // Measured: with CLAHE 118 of ~140 tracks survive the 40 % drop (median error 0.07 px, 95th
  // percentile 1.3 px: equalization is local, not an exact gain), without it 2.
  EXPECT_GE(run.continuing_per_frame.back(), 100);
  EXPECT_LE(plain.continuing_per_frame.back(), 20);
  EXPECT_LE(scenes::percentile(run.errors_px, 0.5), 0.1);
  EXPECT_LE(scenes::percentile(run.errors_px, 0.95), 1.5);
}

// Frame 1 shows the texture shifted by (4, 3) px, but a square in the middle shows a different
// texture: its features cannot be found again.
struct ChangedRegionResult {
  int inside = 0;             // frame-0 features well inside the changed square
  int inside_kept = 0;        // ... still output in frame 1
  int inside_kept_wrong = 0;  // ... output with an error > 1 px
  int outside = 0, outside_kept = 0;
  int rejected = 0;
};

ChangedRegionResult runChangedRegion(const FrontendConfig& config) {
  const cv::Size size(kWidth, kHeight);
  const cv::Mat texture = scenes::makeTexture(kWidth, kHeight, 21);
  const auto camera = scenes::pinhole(kWidth, kHeight);
  auto tracker = makeFeatureTracker(config, camera);
  Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
  shift(0, 2) = 4.0;
  shift(1, 2) = 3.0;
  cv::Mat frame1 = scenes::renderView(texture, shift, size);
  const cv::Rect square(180, 100, 280, 280);
  scenes::makeTexture(kWidth, kHeight, 99)(square).copyTo(frame1(square));

  const FeatureFrame f0 = tracker->track(0.0, texture, {});
  const FeatureFrame f1 = tracker->track(0.05, frame1, {});
  std::map<std::uint64_t, Eigen::Vector2d> kept;
  for (const TrackedFeature& f : f1.features) kept[f.id] = f.uv;
  ChangedRegionResult r;
  r.rejected = f1.rejected_outliers;
  // A KLT window reaching across the square's edge sees part of the old texture: count only
  // features whose whole window lies inside.
  const cv::Rect interior(square.x + config.klt_window_px, square.y + config.klt_window_px,
                          square.width - 2 * config.klt_window_px,
                          square.height - 2 * config.klt_window_px);
  for (const TrackedFeature& f : f0.features) {
    const Eigen::Vector2d truth = scenes::applyHomography(shift, f.uv);
    const cv::Point2d p(truth.x(), truth.y());
    const bool in = cv::Rect2d(interior).contains(p);
    const bool near = cv::Rect2d(square.x - config.klt_window_px, square.y - config.klt_window_px,
                                 square.width + 2 * config.klt_window_px,
                                 square.height + 2 * config.klt_window_px)
                          .contains(p);
    const auto k = kept.find(f.id);
    if (in) {
      ++r.inside;
      if (k != kept.end()) {
        ++r.inside_kept;
        if ((k->second - truth).norm() > 1.0) ++r.inside_kept_wrong;
      }
    } else if (!near && camera.isInImage(truth, 2.0 * config.klt_window_px)) {
      ++r.outside;
      if (k != kept.end()) ++r.outside_kept;
    }
  }
  return r;
}

TEST(ImageTracker, ForwardBackwardCheckRejectsARegionThatChanges) {
  FrontendConfig config = imageConfig();
  config.ransac = false;  // isolate the forward–backward check
  config.max_features = 300;
  config.min_distance_px = 15.0;
  const ChangedRegionResult with_check = runChangedRegion(config);
  ASSERT_GE(with_check.inside, 40);  // measured: 55
  // A forward–backward consistent mismatch (a strong corner of the new texture next to the
  // old position) can pass the check: allow one in ten.
  EXPECT_LE(with_check.inside_kept, with_check.inside / 10);
  EXPECT_GE(with_check.rejected, with_check.inside / 2);
  // The unchanged part keeps its tracks, save a few whose coarse pyramid levels (a 21 px
  // window at 1/8 scale) still saw the square.
  EXPECT_GE(with_check.outside_kept, 0.9 * with_check.outside);

  // Without the check (a huge threshold) the changed square yields wrong tracks: the check,
  // not KLT's own status, is what removes them.
  config.forward_backward_max_px = 1e6;
  const ChangedRegionResult without = runChangedRegion(config);
  EXPECT_EQ(without.inside, with_check.inside);
  EXPECT_GE(without.inside_kept_wrong, without.inside / 2);
}

TEST(ImageTracker, RejectsImagesThatDoNotFitTheCamera) {
  const auto camera = scenes::pinhole(kWidth, kHeight);
  auto tracker = makeFeatureTracker(imageConfig(), camera);
  EXPECT_THROW(tracker->track(0.0, cv::Mat(), {}), std::invalid_argument);
  EXPECT_THROW(tracker->track(0.0, cv::Mat(100, 100, CV_8UC1, cv::Scalar(0)), {}),
               std::invalid_argument);
  EXPECT_THROW(tracker->track(0.0, cv::Mat(kHeight, kWidth, CV_32FC1, cv::Scalar(0)), {}),
               std::invalid_argument);
  // BGR input works like grey.
  cv::Mat bgr;
  cv::cvtColor(scenes::makeTexture(kWidth, kHeight, 3), bgr, cv::COLOR_GRAY2BGR);
  EXPECT_EQ(tracker->track(0.0, bgr, {}).features.size(), 150u);
}

}  // namespace
}  // namespace vipsodom::frontend
