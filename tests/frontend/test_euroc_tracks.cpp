// The front end on real data (issue 21):
//  - image mode (Shi–Tomasi + KLT + forward–backward + RANSAC) on the 95 real cam0 images of
//    ../shared/data/euroc-v101-micro, where the drone rests on the floor: enough tracks, nearly
//    all of them survive from frame to frame, and static tracks do not drift;
//  - measurement mode on the AprilGrid corners of ../shared/data/euroc-imu-april: how many of
//    the ~140 corners per frame the selection keeps, and why.
// Both skip with a message when ../shared/data is absent.
#include <gtest/gtest.h>

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <map>
#include <numeric>

#include "common/factor_testing.h"
#include "vipsodom/datasets/euroc.h"
#include "vipsodom/frontend/frontend.h"

namespace vipsodom::frontend {
namespace {

// The front-end block of the shipped vins_euroc method.
FrontendConfig vinsEurocFrontend(const std::string& mode) {
  const YAML::Node method = YAML::LoadFile(std::string(VIPSODOM_SOURCE_DIR) +
                                           "/experiments/configs/methods/vins_euroc.yaml");
  FrontendConfig config = FrontendConfig::fromYaml(method["frontend"], "vins_euroc.frontend");
  config.mode = mode;
  return config;
}

TEST(EurocRealTracks, StaticImagesGiveLongDriftFreeKltTracks) {
  VIPSODOM_REQUIRE_SHARED_DATA(path, "euroc-v101-micro");
  const datasets::Dataset d = datasets::datasetFromEuroc(path);
  const auto& camera = *d.calib.rig.camera(0).model;
  const FrontendConfig config = vinsEurocFrontend("images");
  auto tracker = makeFeatureTracker(config, camera);
  std::map<std::uint64_t, std::vector<Eigen::Vector2d>> positions;  // uv per frame of a track
  std::vector<std::uint64_t> previous_ids;
  std::vector<int> counts;
  int continued = 0, offered = 0;
  for (std::size_t k = 0; k < d.camera_frame_times.size(); ++k) {
    const FeatureFrame frame = tracker->track(d.camera_frame_times[k], d.camera_image(0, k), {});
    counts.push_back(static_cast<int>(frame.features.size()));
    std::vector<std::uint64_t> ids;
    for (const TrackedFeature& f : frame.features) {
      ids.push_back(f.id);
      positions[f.id].push_back(f.uv);
    }
    std::sort(ids.begin(), ids.end());
    if (k > 0) {
      std::vector<std::uint64_t> kept;
      std::set_intersection(previous_ids.begin(), previous_ids.end(), ids.begin(), ids.end(),
                            std::back_inserter(kept));
      continued += static_cast<int>(kept.size());
      offered += static_cast<int>(previous_ids.size());
    }
    previous_ids = ids;
  }
  // Track count: max_features is 150 (VINS-Mono's EuRoC figure); the room's texture is uneven
  // (dark floor), so the 30 px discs leave fewer. Measured when written: 82 in the sparsest
  // frame; the bound catches a tracker that loses its features, not a few percent.
  const int fewest = *std::min_element(counts.begin(), counts.end());
  EXPECT_GE(fewest, 60) << "features in the sparsest frame";
  // Survival frame to frame: the scene and camera are still, so every loss is a false rejection
  // by the forward–backward (0.5 px) or RANSAC (1 px) test (measured: 99.5 %).
  const double survival = static_cast<double>(continued) / offered;
  EXPECT_GE(survival, 0.97) << continued << " of " << offered;
  // Drift of the tracks that live through all 95 frames. The drone rests on the floor, but
  // spinning up its rotors turns it by 0.20° and moves it by 2 mm over these 4.7 s (EuRoC's
  // ground truth), i.e. ~1.6 px of common image motion (458 px/rad). A static point tracked
  // frame to frame must follow that common motion: each track's largest deviation from the
  // per-frame median displacement of all full-length tracks stays within 0.5 px for the
  // median track (KLT on real images is ~0.1 px per frame; the 2 mm adds < 0.5 px of
  // depth-dependent parallax at ≥ 2 m) and within 3 px for every track (the window's
  // landmark outlier limit, landmarks.max_reprojection_px).
  const std::size_t frames = d.camera_frame_times.size();
  std::vector<std::uint64_t> full;
  for (const auto& [id, track] : positions)
    if (track.size() == frames) full.push_back(id);
  const int full_length = static_cast<int>(full.size());
  ASSERT_GE(full_length, 50) << "tracks alive in all frames";
  std::vector<double> deviation(full.size(), 0.0);
  double common_motion = 0.0;
  for (std::size_t k = 0; k < frames; ++k) {
    std::vector<double> dx, dy;
    for (const std::uint64_t id : full) {
      dx.push_back(positions[id][k].x() - positions[id][0].x());
      dy.push_back(positions[id][k].y() - positions[id][0].y());
    }
    std::nth_element(dx.begin(), dx.begin() + dx.size() / 2, dx.end());
    std::nth_element(dy.begin(), dy.begin() + dy.size() / 2, dy.end());
    const Eigen::Vector2d median(dx[dx.size() / 2], dy[dy.size() / 2]);
    common_motion = std::max(common_motion, median.norm());
    for (std::size_t i = 0; i < full.size(); ++i) {
      const Eigen::Vector2d displacement = positions[full[i]][k] - positions[full[i]][0];
      deviation[i] = std::max(deviation[i], (displacement - median).norm());
    }
  }
  std::sort(deviation.begin(), deviation.end());
  const double median = deviation[deviation.size() / 2], worst = deviation.back();
  EXPECT_LE(median, 0.5) << "median drift of a full-length track beyond the common motion (px)";
  EXPECT_LE(worst, 3.0) << "largest drift of a full-length track beyond the common motion (px)";
  std::cout << "euroc-v101-micro KLT: fewest " << fewest << " features, survival " << survival
            << ", " << full_length << " full-length tracks, common image motion up to "
            << common_motion << " px, drift beyond it: median " << median << " px, worst " << worst
            << " px\n";
}

}  // namespace
}  // namespace vipsodom::frontend

namespace vipsodom::frontend {
namespace {

// Mean and median output features per frame of the measurement tracker on the AprilGrid
// corners.
std::pair<double, int> aprilSelection(const datasets::Dataset& d, const FrontendConfig& config) {
  const auto& camera = *d.calib.rig.camera(0).model;
  auto tracker = makeFeatureTracker(config, camera);
  std::vector<int> counts;
  std::size_t index = 0;
  for (const double t : d.camera_frame_times) {
    std::vector<FeatureMeasurement> measurements;
    for (; index < d.features.size() && d.features[index].t <= t + 1e-6; ++index)
      measurements.push_back(
          {static_cast<std::uint64_t>(d.features[index].feature_id), d.features[index].uv});
    counts.push_back(static_cast<int>(tracker->track(t, cv::Mat(), measurements).features.size()));
  }
  const double mean = std::accumulate(counts.begin(), counts.end(), 0.0) / counts.size();
  std::nth_element(counts.begin(), counts.begin() + counts.size() / 2, counts.end());
  return {mean, counts[counts.size() / 2]};
}

TEST(EurocRealTracks, AprilCornersSurviveSelectionOnlyWhenLostIdsMayReturn) {
  VIPSODOM_REQUIRE_SHARED_DATA(path, "euroc-imu-april");
  const datasets::Dataset d = datasets::datasetFromEuroc(path);
  FrontendConfig config = vinsEurocFrontend("measurements");
  // Why only ~9 of ~140 corners survived (issue 21): the VINS rule "a track missing from one
  // output frame is never output again" kills every grid corner the detector misses once
  // (blur, a tag partly out of view), and ids of a grid never come back as new ones.
  config.reacquire_lost_ids = false;
  const auto [mean_vins_rule, median_vins_rule] = aprilSelection(d, config);
  EXPECT_LT(mean_vins_rule, 15.0);
  EXPECT_LE(median_vins_rule, 2);
  // With re-acquisition the 30 px min-distance disc is what limits the count: the grid's
  // corners are only ~11 px apart across the 26 mm gap between tags at ~1 m, so about one
  // corner of each such cluster is kept.
  config.reacquire_lost_ids = true;
  const auto [mean_reacquired, median_reacquired] = aprilSelection(d, config);
  EXPECT_GT(mean_reacquired, 30.0);
  EXPECT_GT(median_reacquired, 30);
  std::cout << "euroc-imu-april selection: never-reuse rule mean " << mean_vins_rule << " median "
            << median_vins_rule << "; with reacquire_lost_ids mean " << mean_reacquired
            << " median " << median_reacquired << "\n";
}

}  // namespace
}  // namespace vipsodom::frontend
