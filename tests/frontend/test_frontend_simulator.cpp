// Measurement mode on the simulator's front fisheye (1920×1080, features up to 90° off the
// axis, 0.7 px white pixel noise, 3 % outlier tracks that drift): what the RANSAC threshold
// does to genuine and to outlier tracks. A guard for the estimator's inputs.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "vipsodom/datasets/simulator.h"
#include "vipsodom/frontend/frontend.h"

namespace vipsodom::frontend {
namespace {

struct SimRun {
  double rejected_share = 0.0;  // rejected per output feature and frame
  int outlier_tracks = 0, outlier_tracks_cut = 0;
  int genuine_tracks = 0, genuine_tracks_cut = 0;
  double mean_output = 0.0, mean_input = 0.0;
};

SimRun runOnSimulation(const datasets::Simulation& sim, double threshold_px) {
  const datasets::Dataset& d = sim.dataset;
  const perception::CameraModel& camera = *d.calib.rig.cameras().at(0).model;
  FrontendConfig config;
  config.ransac_threshold_px = threshold_px;
  config.max_features = 1000;    // the simulator already limits the count
  config.min_distance_px = 0.0;  // only the RANSAC cuts tracks here
  auto tracker = makeFeatureTracker(config, camera);
  std::map<std::uint64_t, std::size_t> last_input, last_output;
  std::size_t row = 0;
  long outputs = 0, rejected = 0;
  for (std::size_t frame = 0; frame < d.camera_frame_times.size(); ++frame) {
    const double t = d.camera_frame_times[frame];
    std::vector<FeatureMeasurement> m;
    for (; row < d.features.size() && d.features[row].t <= t + 1e-9; ++row) {
      const auto id = static_cast<std::uint64_t>(d.features[row].feature_id);
      m.push_back({id, d.features[row].uv});
      last_input[id] = frame;
    }
    const FeatureFrame out = tracker->track(t, cv::Mat(), m);
    outputs += static_cast<long>(out.features.size());
    rejected += out.rejected_outliers;
    for (const TrackedFeature& f : out.features) last_output[f.id] = frame;
  }
  const std::set<std::int64_t> outliers(sim.outlier_feature_ids.begin(),
                                        sim.outlier_feature_ids.end());
  SimRun r;
  r.rejected_share = static_cast<double>(rejected) / std::max(1L, outputs);
  r.mean_output = static_cast<double>(outputs) / d.camera_frame_times.size();
  r.mean_input = static_cast<double>(d.features.size()) / d.camera_frame_times.size();
  for (const auto& [id, frame] : last_input) {
    const auto out = last_output.find(id);
    if (out == last_output.end()) continue;
    const bool cut = out->second < frame;  // measured after its last output frame
    if (outliers.count(static_cast<std::int64_t>(id))) {
      ++r.outlier_tracks;
      r.outlier_tracks_cut += cut;
    } else {
      ++r.genuine_tracks;
      r.genuine_tracks_cut += cut;
    }
  }
  return r;
}

TEST(FrontendOnSimulator, RansacThresholdAgainstSimulatedNoise) {
  const datasets::Simulation sim = datasets::simulate("lot1", "straight 0deg", 1);
  ASSERT_GT(sim.outlier_feature_ids.size(), 20u);
  // Measured (lot1 straight 0deg, seed 1; 1384 genuine / 35 outlier tracks, 84 features per
  // frame in, threshold → rejected per feature-frame, genuine cut, outliers cut, mean out):
  //   1 px: 14 %, 79 %, 77 %, 17     3 px: 0.75 %, 16 %, 57 %, 69
  //   2 px: 3.5 %, 50 %, 77 %, 43    4 px: 0.31 %, 7.5 %, 34 %, 77
  // The frame-to-frame epipolar distance of a genuine track has σ ≈ √2 · 0.7 px ≈ 1 px here,
  // so VINS' 1 px (tuned for KLT, whose errors are correlated between frames) is far too
  // tight for this simulator; 3 px is its 3σ.
  const SimRun tight = runOnSimulation(sim, 1.0);
  const SimRun three = runOnSimulation(sim, 3.0);
  EXPECT_GT(tight.rejected_share, 0.08);
  EXPECT_LT(tight.mean_output, 0.4 * tight.mean_input);

  EXPECT_LT(three.rejected_share, 0.015);
  EXPECT_GT(three.mean_output, 0.75 * three.mean_input);
  EXPECT_LT(three.genuine_tracks_cut, 0.25 * three.genuine_tracks);
  EXPECT_GE(three.outlier_tracks_cut, 0.4 * three.outlier_tracks);
  // An outlier track is far more likely to be cut than a genuine one.
  EXPECT_GT(static_cast<double>(three.outlier_tracks_cut) / three.outlier_tracks,
            2.5 * three.genuine_tracks_cut / three.genuine_tracks);
}

}  // namespace
}  // namespace vipsodom::frontend
