// Slot association on real detections: ../shared/data/surround-rig/slot.json (275 frames,
// ~53 s, 1199 slots in the vehicle frame, no ego pose). The ego-motion is estimated from
// the slots themselves (SlotEgoMotion), then SORT / hard match run in that world frame.
// Without ground-truth ids the figures are consistency checks: an id switch shows as a
// jump of a track's entrance by more than 1 m between consecutive observations (a
// neighbour slot is 2.5 m away); a duplicate as two ids whose mean entrance positions lie
// within 1 m (a slot fragmented into two tracks, or tracked twice).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>

#include "vipsodom/perception/polygon_iou.h"
#include "vipsodom/perception/slot_json.h"
#include "vipsodom/perception/slot_tracker.h"
#include "vipsodom/perception/slot_tracker_egomotion.h"

namespace vipsodom::perception {
namespace {

std::string slotJsonPath() {
  const char* env = std::getenv("VIPS_SHARED_DATA");
  const std::string root = env ? env : VIPSODOM_SHARED_DATA_DIR;
  return root + "/surround-rig/slot.json";
}

#define REQUIRE_SLOT_JSON()                                              \
  if (!std::filesystem::exists(slotJsonPath()))                          \
  GTEST_SKIP() << "real slot detections not found at " << slotJsonPath() \
               << " (set VIPS_SHARED_DATA to the shared data folder)"

Eigen::Vector2d entranceMid(const MetricSlot& s) { return 0.5 * (s.corners[0] + s.corners[1]); }

struct RealRun {
  int detections = 0;
  int labelled = 0;
  int ids = 0;
  int ids_with_3_obs = 0;
  int jumps = 0;       // id-switch proxy
  int duplicates = 0;  // fragmentation proxy
  int ego_predicted_only = 0;
  double median_entrance_residual_m = 0.0;  // detection vs its track's final slot
  double path_length_m = 0.0;
};

// The detector ran at 10 Hz; the file omits frames without detections, so empty frames
// are fed in the gaps to let tracks age at the detector's rate.
RealRun runOnRealData(const std::vector<SlotJsonFrame>& frames, const SlotTrackerOptions& options) {
  constexpr double kDetectorPeriodS = 0.1;
  constexpr double kSlotDepthM = 5.0;  // perpendicular slots of this lot (visible far ends)
  auto tracker = makeSlotAssociator(options);
  SlotEgoMotion ego;
  RealRun run;
  std::map<int, std::vector<MetricSlot>> observations;
  const double t0 = frames.front().t_s;
  double t_previous = 0.0;
  Eigen::Vector2d p_previous = Eigen::Vector2d::Zero();
  for (const SlotJsonFrame& frame : frames) {
    const double t = frame.t_s - t0;
    for (double t_empty = t_previous + kDetectorPeriodS; t_empty < t - 0.5 * kDetectorPeriodS;
         t_empty += kDetectorPeriodS) {
      tracker->associate({}, t_empty);
    }
    const SlotEgoMotionStep step = ego.update(frame.slots_b, t);
    run.ego_predicted_only += step.predicted_only ? 1 : 0;
    run.path_length_m += (step.T_w_b.translation() - p_previous).norm();
    p_previous = step.T_w_b.translation();
    std::vector<MetricSlot> slots_w;
    for (const MetricSlot& slot_b : frame.slots_b) {
      slots_w.push_back(transformSlot(step.T_w_b, completeHiddenFarCorners(slot_b, kSlotDepthM)));
    }
    const std::vector<int> ids = tracker->associate(slots_w, t);
    for (size_t d = 0; d < ids.size(); ++d) {
      ++run.detections;
      if (ids[d] < 0) continue;
      ++run.labelled;
      std::vector<MetricSlot>& seen = observations[ids[d]];
      if (!seen.empty()) {
        const MetricSlot aligned = alignCornerOrder(slots_w[d], seen.back());
        if ((entranceMid(aligned) - entranceMid(seen.back())).norm() > 1.0) ++run.jumps;
      }
      seen.push_back(slots_w[d]);
    }
    t_previous = t;
  }
  std::vector<Eigen::Vector2d> means;
  for (const auto& [id, seen] : observations) {
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    for (const MetricSlot& s : seen) sum += entranceMid(alignCornerOrder(s, seen.front()));
    means.push_back(sum / static_cast<double>(seen.size()));
    run.ids_with_3_obs += seen.size() >= 3 ? 1 : 0;
  }
  run.ids = static_cast<int>(observations.size());
  for (size_t i = 0; i < means.size(); ++i) {
    for (size_t j = i + 1; j < means.size(); ++j) {
      if ((means[i] - means[j]).norm() < 1.0) ++run.duplicates;
    }
  }
  std::vector<double> residuals;
  for (const SlotTrack& track : tracker->mapTracks()) {
    for (const MetricSlot& s : observations[track.id]) {
      const MetricSlot aligned = alignCornerOrder(s, track.slot_w);
      residuals.push_back((entranceMid(aligned) - entranceMid(track.slot_w)).norm());
    }
  }
  if (!residuals.empty()) {
    std::nth_element(residuals.begin(), residuals.begin() + residuals.size() / 2, residuals.end());
    run.median_entrance_residual_m = residuals[residuals.size() / 2];
  }
  return run;
}

std::ostream& operator<<(std::ostream& os, const RealRun& r) {
  return os << "detections " << r.detections << ", labelled " << r.labelled << ", ids " << r.ids
            << " (" << r.ids_with_3_obs << " with >= 3 obs), entrance jumps > 1 m " << r.jumps
            << ", duplicate ids " << r.duplicates << ", median entrance residual "
            << r.median_entrance_residual_m << " m";
}

TEST(SlotJson, ReadsTheRealRecording) {
  REQUIRE_SLOT_JSON();
  const std::vector<SlotJsonFrame> frames = readSlotJson(slotJsonPath());
  ASSERT_EQ(frames.size(), 275u);
  size_t slots = 0;
  for (const auto& f : frames) slots += f.slots_b.size();
  EXPECT_EQ(slots, 1199u);
  EXPECT_EQ(frames.front().timestamp_us, 1668608774072893LL);
  EXPECT_NEAR(frames.back().t_s - frames.front().t_s, 53.095274, 1e-6);
  // First slot: file points p0..p3 = (-1.187, 4.372, vis 0), (-6.504, 3.033, vis 1),
  // (-5.953, 0.437, vis 1), (-0.718, 1.514, vis 0) → corners (p0, p3, p2, p1).
  const MetricSlot& s = frames.front().slots_b.front();
  EXPECT_NEAR(s.corners[0].x(), -1.1868994235992432, 1e-12);
  EXPECT_NEAR(s.corners[1].y(), 1.5143896341323853, 1e-12);
  EXPECT_NEAR(s.corners[2].x(), -5.952958583831787, 1e-12);
  EXPECT_NEAR(s.corners[3].y(), 3.0329954624176025, 1e-12);
  EXPECT_EQ(s.corner_visible, (std::array<bool, 4>{{false, false, true, true}}));
  EXPECT_NEAR(s.confidence, 0.5 * (0.030301110818982124 + 0.474283903837204), 1e-12);
  EXPECT_EQ(s.occupancy, SlotOccupancy::kVacant);
}

TEST(SlotJson, ReportsMissingFileAndMalformedFields) {
  EXPECT_THROW(readSlotJson("/nonexistent/slot.json"), std::runtime_error);
  const std::string path =
      (std::filesystem::temp_directory_path() / "vipsodom_bad_slot.json").string();
  {
    std::ofstream out(path);
    out << R"({"frame":[{"timestamp_us":5,"slots":[[{"parkability":1,"points":[)"
        << R"({"x":1,"y":2,"visibility":1,"scores":1},{"x":1,"y":2,"visibility":1,"scores":1},)"
        << R"({"x":1,"y":2,"visibility":1,"scores":1},{"x":"oops","y":2,"visibility":1,"scores":1}]}]]}]})";
  }
  try {
    readSlotJson(path);
    FAIL() << "expected an exception";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("frame 0 slot 0 point 3"), std::string::npos) << msg;
    EXPECT_NE(msg.find("'x'"), std::string::npos) << msg;
  }
  std::filesystem::remove(path);
}

TEST(SlotTrackingReal, SortAndHardMatchOnSlotJson) {
  REQUIRE_SLOT_JSON();
  const std::vector<SlotJsonFrame> frames = readSlotJson(slotJsonPath());
  SlotTrackerOptions sort;
  SlotTrackerOptions sort_map;
  sort_map.persistent_map = true;
  SlotTrackerOptions hard;
  hard.association = SlotAssociation::kHardMatch;
  const RealRun s = runOnRealData(frames, sort);
  const RealRun m = runOnRealData(frames, sort_map);
  const RealRun h = runOnRealData(frames, hard);
  std::cout << "[ slot.json ] ego-motion: path " << s.path_length_m << " m, "
            << s.ego_predicted_only << " of " << frames.size() - 1
            << " frames without slot correspondences\n"
            << "[ slot.json ] sort: " << s << "\n"
            << "[ slot.json ] sort + persistent map: " << m << "\n"
            << "[ slot.json ] hard match: " << h << "\n";
  // The vehicle drives ~100 m along an aisle; almost every frame shares slots with the
  // previous one, so the slot-based ego-motion rarely falls back to prediction.
  EXPECT_GT(s.path_length_m, 80.0);
  EXPECT_LT(s.path_length_m, 130.0);
  EXPECT_LE(s.ego_predicted_only, 10);
  // SORT: no identity jumps; the few duplicates are slots unseen for longer than max_age
  // (0.5 s) that restart as a new track; the persistent map re-associates all of them.
  EXPECT_EQ(s.jumps, 0);
  EXPECT_LE(s.duplicates, 8);
  EXPECT_EQ(m.jumps, 0);
  EXPECT_EQ(m.duplicates, 0);
  EXPECT_GT(m.labelled, 0.85 * m.detections);
  // Tracks sit on their detections: the median entrance distance between a track and
  // its observations is ~0.15 m (measured 0.149), detector noise plus the slot-based
  // ego-motion's drift over a track's ~4 s life.
  EXPECT_LT(m.median_entrance_residual_m, 0.2);
  // Two rows of ~30 slots each are passed.
  EXPECT_GE(m.ids_with_3_obs, 45);
  EXPECT_LE(m.ids, 70);
  EXPECT_EQ(h.jumps, 0);
}

}  // namespace
}  // namespace vipsodom::perception
