// Measurement mode: selection policy (max count, min distance, old tracks first, dropped ids
// stay dropped), bearings, and the fundamental-matrix RANSAC on a fisheye scene.
#include <gtest/gtest.h>

#include <map>
#include <random>
#include <set>

#include "frontend_test_scenes.h"
#include "vipsodom/frontend/frontend.h"

namespace vipsodom::frontend {
namespace {

std::map<std::uint64_t, TrackedFeature> byId(const FeatureFrame& frame) {
  std::map<std::uint64_t, TrackedFeature> out;
  for (const TrackedFeature& f : frame.features) out[f.id] = f;
  return out;
}

FrontendConfig measurementConfig() {
  FrontendConfig c;
  c.mode = "measurements";
  c.ransac = false;  // the selection tests use hand-placed points, not a rigid scene
  return c;
}

TEST(MeasurementTracker, KeepsAtMostMaxFeaturesAtLeastMinDistanceApart) {
  FrontendConfig config = measurementConfig();
  config.max_features = 40;
  config.min_distance_px = 30.0;
  const auto camera = scenes::pinhole();
  auto tracker = makeFeatureTracker(config, camera);
  std::vector<FeatureMeasurement> grid;  // 10 px spacing: far denser than allowed
  for (int v = 5; v < 480; v += 10)
    for (int u = 5; u < 640; u += 10)
      grid.push_back({static_cast<std::uint64_t>(grid.size()), Eigen::Vector2d(u, v)});
  const FeatureFrame frame = tracker->track(0.0, cv::Mat(), grid);
  ASSERT_EQ(frame.features.size(), 40u);
  for (std::size_t i = 0; i < frame.features.size(); ++i)
    for (std::size_t j = i + 1; j < frame.features.size(); ++j)
      EXPECT_GE((frame.features[i].uv - frame.features[j].uv).norm(), 30.0);

  // Without a limit the mask alone decides: a disc of radius 30 around every kept feature on a
  // 10 px grid leaves one feature per ~3x3 grid cells.
  config.max_features = 10000;
  auto unlimited = makeFeatureTracker(config, camera);
  const std::size_t n = unlimited->track(0.0, cv::Mat(), grid).features.size();
  EXPECT_GT(n, 200u);
  EXPECT_LT(n, 420u);
}

TEST(MeasurementTracker, BearingsComeFromTheCameraModelAndTrackLengthsCount) {
  const auto camera = scenes::pinhole();
  auto tracker = makeFeatureTracker(measurementConfig(), camera);
  std::vector<FeatureMeasurement> m = {{7, {100.0, 120.0}}, {9, {500.0, 300.0}}};
  tracker->track(0.0, cv::Mat(), m);
  m[0].uv += Eigen::Vector2d(2.0, 1.0);
  m.push_back({11, {320.0, 50.0}});
  const auto frame = byId(tracker->track(0.05, cv::Mat(), m));
  ASSERT_EQ(frame.size(), 3u);
  EXPECT_EQ(frame.at(7).track_length, 2);
  EXPECT_EQ(frame.at(9).track_length, 2);
  EXPECT_EQ(frame.at(11).track_length, 1);
  const Eigen::Vector3d expected =
      Eigen::Vector3d((102.0 - 319.5) / 400.0, (121.0 - 239.5) / 400.0, 1.0).normalized();
  EXPECT_LT((frame.at(7).bearing_c - expected).norm(), 1e-12);
  EXPECT_FALSE(frame.at(7).slot_corner);
}

TEST(MeasurementTracker, OldTracksWinLongestFirstAndDroppedIdsStayDropped) {
  FrontendConfig config = measurementConfig();
  config.min_distance_px = 30.0;
  const auto camera = scenes::pinhole();
  auto tracker = makeFeatureTracker(config, camera);
  // Frame 0: A alone.
  tracker->track(0.0, cv::Mat(), {{1, {100.0, 100.0}}});
  // Frame 1: B appears 10 px from A: A is a tracked feature and keeps its place, B is masked.
  auto f1 = byId(tracker->track(1.0, cv::Mat(), {{1, {101.0, 100.0}}, {2, {111.0, 100.0}}}));
  EXPECT_EQ(f1.size(), 1u);
  EXPECT_TRUE(f1.count(1));
  // Frame 2: B moved away; it was never output, so it may start now. C appears far away.
  auto f2 = byId(tracker->track(2.0, cv::Mat(),
                                {{1, {102.0, 100.0}}, {2, {200.0, 200.0}}, {3, {400.0, 300.0}}}));
  EXPECT_EQ(f2.size(), 3u);
  EXPECT_EQ(f2.at(1).track_length, 3);
  EXPECT_EQ(f2.at(2).track_length, 1);
  // Frame 3: B (length 2) and A (length 4) meet: the longer track wins regardless of the
  // input order; C is not measured in this frame.
  auto f3 = byId(tracker->track(3.0, cv::Mat(), {{2, {120.0, 100.0}}, {1, {103.0, 100.0}}}));
  EXPECT_EQ(f3.size(), 1u);
  EXPECT_EQ(f3.at(1).track_length, 4);
  // Frame 4: B and C are measured again, away from everything, but their tracks were broken:
  // they must not come back under the same id. D is new.
  auto f4 = byId(tracker->track(
      4.0, cv::Mat(),
      {{1, {104.0, 100.0}}, {2, {300.0, 100.0}}, {3, {400.0, 300.0}}, {4, {500.0, 400.0}}}));
  EXPECT_EQ(f4.size(), 2u);
  EXPECT_TRUE(f4.count(1));
  EXPECT_TRUE(f4.count(4));

  // After reset() every id is new again.
  tracker->reset();
  auto f5 = byId(tracker->track(5.0, cv::Mat(), {{2, {300.0, 100.0}}, {3, {400.0, 300.0}}}));
  EXPECT_EQ(f5.size(), 2u);
  EXPECT_EQ(f5.at(2).track_length, 1);
}

TEST(MeasurementTracker, FeaturesOutsideTheImageOrModelAreDropped) {
  // Pinhole limited to 30° incidence: the image corners (45°) cannot be unprojected.
  const perception::PinholeRadtanCamera camera(640, 480, 400.0, 400.0, 319.5, 239.5,
                                               {0.0, 0.0, 0.0, 0.0}, 30.0 * M_PI / 180.0);
  auto tracker = makeFeatureTracker(measurementConfig(), camera);
  const auto f = byId(tracker->track(0.0, cv::Mat(),
                                     {{1, {320.0, 240.0}},
                                      {2, {5.0, 5.0}},
                                      {3, {-3.0, 100.0}},
                                      {4, {100.0, 480.5}},
                                      {5, {std::nan(""), 100.0}}}));
  EXPECT_EQ(f.size(), 1u);
  EXPECT_TRUE(f.count(1));
}

TEST(MeasurementTracker, SlotCornerIdsAreRejectedAsInput) {
  const auto camera = scenes::pinhole();
  auto tracker = makeFeatureTracker(measurementConfig(), camera);
  EXPECT_THROW(
      tracker->track(0.0, cv::Mat(), {{perception::slotCornerFeatureId(3, 1), {100.0, 100.0}}}),
      std::invalid_argument);
}

// A 3-D scene seen by a Kannala–Brandt fisheye from two poses; 10 % of the ids in the second
// frame are moved by 10–40 px in a random direction.
struct RansacScenario {
  int inliers = 0, outliers = 0;
  int inliers_removed = 0, outliers_removed = 0;
  int rejected_reported = 0;
};

RansacScenario runRansacScenario(const Eigen::Isometry3d& T_c1_c0, std::uint64_t seed) {
  const perception::KannalaBrandtCamera camera(1280, 800, 340.0, 340.0, 639.5, 399.5,
                                               {0.02, -0.005, 0.001, -0.0002});
  FrontendConfig config;
  config.mode = "measurements";
  config.max_features = 10000;
  config.min_distance_px = 0.0;  // every point is kept, so only the RANSAC removes tracks
  auto tracker = makeFeatureTracker(config, camera);

  const auto points = scenes::randomScene(400, 75.0 * M_PI / 180.0, 3.0, 30.0, seed);
  std::mt19937_64 rng(seed + 1);
  std::normal_distribution<double> noise(0.0, 0.2);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<FeatureMeasurement> m0, m1;
  std::set<std::uint64_t> moved;
  for (std::size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector2d uv0, uv1;
    if (!camera.project(points[i], &uv0) || !camera.project(T_c1_c0 * points[i], &uv1)) continue;
    uv0 += Eigen::Vector2d(noise(rng), noise(rng));
    uv1 += Eigen::Vector2d(noise(rng), noise(rng));
    if (u01(rng) < 0.1) {
      const double angle = 2.0 * M_PI * u01(rng), length = 10.0 + 30.0 * u01(rng);
      uv1 += length * Eigen::Vector2d(std::cos(angle), std::sin(angle));
      moved.insert(i);
    }
    if (!camera.isInImage(uv0, 2.0) || !camera.isInImage(uv1, 2.0)) {
      moved.erase(i);
      continue;
    }
    m0.push_back({i, uv0});
    m1.push_back({i, uv1});
  }
  const FeatureFrame f0 = tracker->track(0.0, cv::Mat(), m0);
  EXPECT_EQ(f0.features.size(), m0.size());
  const FeatureFrame f1 = tracker->track(0.1, cv::Mat(), m1);
  const auto kept = byId(f1);
  RansacScenario s;
  for (const FeatureMeasurement& m : m1) {
    const bool is_outlier = moved.count(m.id) > 0;
    (is_outlier ? s.outliers : s.inliers)++;
    if (!kept.count(m.id)) (is_outlier ? s.outliers_removed : s.inliers_removed)++;
  }
  s.rejected_reported = f1.rejected_outliers;
  return s;
}

TEST(MeasurementTracker, RansacRemovesMovedIdsOnAFisheyeScene) {
  Eigen::Isometry3d T_c1_c0 = Eigen::Isometry3d::Identity();
  T_c1_c0.linear() =
      Eigen::AngleAxisd(0.06, Eigen::Vector3d(0.1, 1.0, 0.05).normalized()).toRotationMatrix();
  T_c1_c0.translation() = Eigen::Vector3d(0.25, -0.03, -0.6);
  // Measured (seeds 1, 2, 3): outliers removed 38/41, 32/33, 34/36; inliers removed 0/338,
  // 0/345, 0/332. (Classifying on the virtual pinhole instead of the sphere removed 3–6
  // inliers, mostly rays beyond 60° where the pinhole magnifies the noise by 1/cos².)
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const RansacScenario s = runRansacScenario(T_c1_c0, seed);
    ASSERT_GT(s.outliers, 15) << "seed " << seed;
    ASSERT_GT(s.inliers, 250) << "seed " << seed;
    EXPECT_GE(s.outliers_removed, 0.9 * s.outliers) << "seed " << seed;
    EXPECT_LT(s.inliers_removed, 0.05 * s.inliers) << "seed " << seed;
    EXPECT_EQ(s.rejected_reported, s.inliers_removed + s.outliers_removed) << "seed " << seed;
  }
}

TEST(MeasurementTracker, RansacKeepsInliersAtStandstill) {
  // No camera motion (the car at rest): every F fitting the noise is close to a
  // skew-symmetric one; the inliers must survive it.
  // Measured (seeds 4, 5): inliers removed 0/344, 0/351; outliers removed 28/29, 31/33.
  for (std::uint64_t seed : {4u, 5u}) {
    const RansacScenario s = runRansacScenario(Eigen::Isometry3d::Identity(), seed);
    ASSERT_GT(s.inliers, 250);
    EXPECT_LT(s.inliers_removed, 0.05 * s.inliers) << "seed " << seed;
    EXPECT_GE(s.outliers_removed, 0.8 * s.outliers) << "seed " << seed;
  }
}

}  // namespace
}  // namespace vipsodom::frontend
