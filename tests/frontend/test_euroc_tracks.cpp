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
  std::map<std::uint64_t, std::pair<Eigen::Vector2d, double>> first_seen;  // uv, drift so far
  std::map<std::uint64_t, int> frames_seen;
  std::vector<std::uint64_t> previous_ids;
  std::vector<int> counts;
  int continued = 0, offered = 0;
  for (std::size_t k = 0; k < d.camera_frame_times.size(); ++k) {
    const FeatureFrame frame = tracker->track(d.camera_frame_times[k], d.camera_image(0, k), {});
    counts.push_back(static_cast<int>(frame.features.size()));
    std::vector<std::uint64_t> ids;
    for (const TrackedFeature& f : frame.features) {
      ids.push_back(f.id);
      auto [it, fresh] = first_seen.try_emplace(f.id, f.uv, 0.0);
      if (!fresh) it->second.second = std::max(it->second.second, (f.uv - it->second.first).norm());
      ++frames_seen[f.id];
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
  // Track count: max_features is 150 (VINS-Mono's EuRoC figure); the textured room fills it
  // except for the min-distance discs.
  const int fewest = *std::min_element(counts.begin(), counts.end());
  EXPECT_GE(fewest, 100) << "features in the sparsest frame";
  // Survival frame to frame: the scene and camera are still, so every loss is a false rejection
  // by the forward–backward (0.5 px) or RANSAC (1 px) test.
  const double survival = static_cast<double>(continued) / offered;
  EXPECT_GE(survival, 0.97) << continued << " of " << offered;
  // Drift of the tracks that live through all 95 frames. The drone rests on the floor, so the
  // image does not move: KLT's error on real 752×480 images is ~0.1 px per frame and is not
  // accumulated (each frame tracks from the previous, but a static patch has no bias). 1 px
  // over 4.7 s is the bound (VINS-Mono's F-threshold).
  int full_length = 0;
  double worst = 0.0;
  for (const auto& [id, seen] : frames_seen) {
    if (seen < static_cast<int>(d.camera_frame_times.size())) continue;
    ++full_length;
    worst = std::max(worst, first_seen[id].second);
  }
  EXPECT_GE(full_length, 80) << "tracks alive in all frames";
  EXPECT_LE(worst, 1.0) << "largest drift of a full-length track (px)";
  std::cout << "euroc-v101-micro KLT: fewest " << fewest << " features, survival " << survival
            << ", " << full_length << " full-length tracks, worst drift " << worst << " px\n";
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
