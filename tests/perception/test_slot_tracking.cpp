// SORT and hard-match slot association on simulated drives with ground-truth slot ids.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <set>

#include "vipsodom/perception/slot_tracker.h"
#include "vipsodom/perception/slot_tracker_egomotion.h"

namespace vipsodom::perception {
namespace {

// ---- a tiny parking-lot simulator ------------------------------------------------------

struct TrueSlot {
  int gt_id;
  MetricSlot slot_w;
};

// A row of perpendicular slots (width × depth) along +x, entrance on the line y = y_entrance,
// extending away from the aisle (towards −y for a row on the right).
std::vector<TrueSlot> slotRow(int count, double x0, double y_entrance, double side, int first_id,
                              double width = 2.5, double depth = 5.0) {
  std::vector<TrueSlot> row;
  for (int i = 0; i < count; ++i) {
    const double xa = x0 + i * width;
    TrueSlot s;
    s.gt_id = first_id + i;
    s.slot_w.corners = {Eigen::Vector2d(xa, y_entrance), Eigen::Vector2d(xa + width, y_entrance),
                        Eigen::Vector2d(xa + width, y_entrance + side * depth),
                        Eigen::Vector2d(xa, y_entrance + side * depth)};
    row.push_back(s);
  }
  return row;
}

struct Drive {
  // True vehicle pose at time t.
  std::function<Eigen::Isometry2d(double)> T_w_b_true;
  double duration_s = 20.0;
  double rate_hz = 10.0;
  // Estimated-world drift D(t) (T_w_b_est = D(t) · T_w_b_true): translation velocity and
  // yaw rate about the origin, the error an odometry accumulates.
  Eigen::Vector2d drift_velocity = Eigen::Vector2d::Zero();
  double drift_yaw_rate = 0.0;
  double visible_half_extent_m = 5.66;  // BEV of 11.32 m centred on the vehicle
  double corner_sigma_m = 0.05;
  double far_corner_sigma_m = 0.15;
  double miss_probability = 0.1;
};

struct Frame {
  double t_s;
  std::vector<MetricSlot> detections_w;
  std::vector<int> gt_ids;
};

std::vector<Frame> simulate(const std::vector<TrueSlot>& slots, const Drive& drive, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Frame> frames;
  const int n = static_cast<int>(drive.duration_s * drive.rate_hz);
  for (int i = 0; i <= n; ++i) {
    Frame frame;
    frame.t_s = i / drive.rate_hz;
    const Eigen::Isometry2d T_w_b = drive.T_w_b_true(frame.t_s);
    const Eigen::Isometry2d drift = Eigen::Translation2d(drive.drift_velocity * frame.t_s) *
                                    Eigen::Rotation2Dd(drive.drift_yaw_rate * frame.t_s);
    const Eigen::Isometry2d T_west_b = drift * T_w_b;
    for (const TrueSlot& s : slots) {
      const MetricSlot slot_b = transformSlot(T_w_b.inverse(), s.slot_w);
      const Eigen::Vector2d c = slot_b.center();
      if (std::abs(c.x()) > drive.visible_half_extent_m ||
          std::abs(c.y()) > drive.visible_half_extent_m || unit(rng) < drive.miss_probability) {
        continue;
      }
      MetricSlot det_b = slot_b;
      for (int k = 0; k < 4; ++k) {
        // Far corners (2, 3) are often outside the BEV: noisier and flagged hidden.
        const bool far = k >= 2;
        const double sigma = far ? drive.far_corner_sigma_m : drive.corner_sigma_m;
        det_b.corners[k] += sigma * Eigen::Vector2d(gauss(rng), gauss(rng));
        det_b.corner_visible[k] = !far;
      }
      frame.detections_w.push_back(transformSlot(T_west_b, det_b));
      frame.gt_ids.push_back(s.gt_id);
    }
    frames.push_back(std::move(frame));
  }
  return frames;
}

// CLEAR-MOT style bookkeeping over the (gt id, output id) pairs of all frames.
struct TrackingScore {
  int detections = 0;
  int labelled = 0;       // detections that received an id (≠ −1)
  int id_switches = 0;    // a slot's id differs from the id it had last time it got one
  int fragmentation = 0;  // Σ over slots of (distinct ids − 1)
  int merges = 0;         // Σ over ids of (distinct slots − 1): one id on several slots
  int slots_with_id = 0;
  int distinct_ids = 0;
};

TrackingScore runAndScore(SlotAssociator& associator, const std::vector<Frame>& frames) {
  TrackingScore score;
  std::map<int, int> last_id;
  std::map<int, std::set<int>> ids_of_slot, slots_of_id;
  for (const Frame& frame : frames) {
    const std::vector<int> ids = associator.associate(frame.detections_w, frame.t_s);
    EXPECT_EQ(ids.size(), frame.detections_w.size());
    for (size_t d = 0; d < ids.size(); ++d) {
      ++score.detections;
      if (ids[d] < 0) continue;
      ++score.labelled;
      const int gt = frame.gt_ids[d];
      auto it = last_id.find(gt);
      if (it != last_id.end() && it->second != ids[d]) ++score.id_switches;
      last_id[gt] = ids[d];
      ids_of_slot[gt].insert(ids[d]);
      slots_of_id[ids[d]].insert(gt);
    }
  }
  for (const auto& [gt, ids] : ids_of_slot) score.fragmentation += static_cast<int>(ids.size()) - 1;
  for (const auto& [id, gts] : slots_of_id) score.merges += static_cast<int>(gts.size()) - 1;
  score.slots_with_id = static_cast<int>(ids_of_slot.size());
  score.distinct_ids = static_cast<int>(slots_of_id.size());
  return score;
}

std::ostream& operator<<(std::ostream& os, const TrackingScore& s) {
  return os << "detections " << s.detections << ", labelled " << s.labelled << ", id switches "
            << s.id_switches << ", fragmentation " << s.fragmentation << ", merges " << s.merges
            << ", slots with id " << s.slots_with_id << ", ids " << s.distinct_ids;
}

SlotTrackerOptions sortOptions() { return SlotTrackerOptions{}; }

SlotTrackerOptions hardMatchOptions() {
  SlotTrackerOptions o;
  o.association = SlotAssociation::kHardMatch;
  return o;
}

// Vehicle along the aisle y = 0 at constant speed, heading +x.
std::function<Eigen::Isometry2d(double)> straight(double x0, double speed) {
  return [=](double t) { return Eigen::Isometry2d(Eigen::Translation2d(x0 + speed * t, 0.0)); };
}

std::vector<TrueSlot> twoRows(int per_row) {
  std::vector<TrueSlot> slots = slotRow(per_row, 0.0, -2.5, -1.0, 0);
  const std::vector<TrueSlot> left = slotRow(per_row, 0.0, 2.5, 1.0, 100);
  slots.insert(slots.end(), left.begin(), left.end());
  return slots;
}

// ---- unit behaviour --------------------------------------------------------------------

MetricSlot box(double x, double y, double w = 2.5, double d = 5.0) {
  MetricSlot s;
  s.corners = {Eigen::Vector2d(x, y), Eigen::Vector2d(x + w, y), Eigen::Vector2d(x + w, y - d),
               Eigen::Vector2d(x, y - d)};
  return s;
}

TEST(SortSlotTracker, ConfirmsAfterMinHitsAndDeletesAfterMaxAge) {
  SlotTrackerOptions o;
  o.min_hits = 3;
  o.max_age = 2;
  SortSlotTracker tracker(o);
  EXPECT_EQ(tracker.associate({box(0, 0)}, 0.0), std::vector<int>{-1});
  EXPECT_EQ(tracker.associate({box(0.05, 0)}, 0.1), std::vector<int>{-1});
  EXPECT_EQ(tracker.associate({box(0.0, 0.05)}, 0.2), std::vector<int>{0});
  EXPECT_EQ(tracker.activeTracks().size(), 1u);
  // Two empty frames: still coasting (age 2 ≤ max_age); the third removes it.
  tracker.associate({}, 0.3);
  tracker.associate({}, 0.4);
  EXPECT_EQ(tracker.activeTracks().size(), 1u);
  EXPECT_EQ(tracker.associate({box(0, 0)}, 0.5), std::vector<int>{0});  // re-found in time
  for (double t : {0.6, 0.7, 0.8}) tracker.associate({}, t);
  EXPECT_TRUE(tracker.activeTracks().empty());
  // A slot found again after deletion is a new track with the next id.
  for (double t : {0.9, 1.0}) tracker.associate({box(0, 0)}, t);
  EXPECT_EQ(tracker.associate({box(0, 0)}, 1.1), std::vector<int>{1});
}

TEST(SortSlotTracker, RejectsLowIoUAndAssignsOneToOne) {
  SlotTrackerOptions o;
  o.min_hits = 1;
  SortSlotTracker tracker(o);
  EXPECT_EQ(tracker.associate({box(0, 0), box(2.5, 0)}, 0.0), (std::vector<int>{0, 1}));
  // Shift of 1.9 m along a 2.5 m slot: IoU 0.6/4.4 = 0.14 < 0.3 → a new slot, not slot 0.
  // Slot 1 moved by 0.2 m (IoU 0.85) keeps its id even though listed first.
  EXPECT_EQ(tracker.associate({box(2.7, 0), box(-1.9, 0)}, 0.1), (std::vector<int>{1, 2}));
  // Two detections overlapping slot 0 equally well: only one may take it.
  const std::vector<int> ids = tracker.associate({box(0.3, 0), box(-0.3, 0)}, 0.2);
  EXPECT_TRUE((ids[0] == 0) != (ids[1] == 0)) << ids[0] << " " << ids[1];
}

TEST(SortSlotTracker, KalmanFilterAveragesCornerNoise) {
  SlotTrackerOptions o;
  o.min_hits = 1;
  o.drift_sigma_m_per_sqrt_s = 0.01;
  SortSlotTracker tracker(o);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.1);
  const MetricSlot truth = box(10, 4);
  for (int i = 0; i < 100; ++i) {
    MetricSlot det = truth;
    for (auto& c : det.corners) c += Eigen::Vector2d(noise(rng), noise(rng));
    ASSERT_EQ(tracker.associate({det}, 0.1 * i), std::vector<int>{0});
  }
  const auto tracks = tracker.activeTracks();
  ASSERT_EQ(tracks.size(), 1u);
  double sq = 0.0;
  for (int k = 0; k < 4; ++k) sq += (tracks[0].slot_w.corners[k] - truth.corners[k]).squaredNorm();
  const double rms = std::sqrt(sq / 8.0);
  EXPECT_LT(rms, 0.04) << "per-axis corner noise 0.1 m should be averaged down";
  EXPECT_EQ(tracks[0].hits, 100);
}

TEST(SortSlotTracker, RejectsTimeGoingBackwards) {
  SortSlotTracker tracker(SlotTrackerOptions{});
  tracker.associate({}, 1.0);
  EXPECT_THROW(tracker.associate({}, 0.5), std::invalid_argument);
}

TEST(HardMatchAssociator, ThresholdsDecideSameNewOrDiscarded) {
  HardMatchAssociator hard(hardMatchOptions());
  EXPECT_EQ(hard.associate({box(0, 0)}, 0.0), std::vector<int>{0});
  EXPECT_EQ(hard.associate({box(0.3, 0)}, 0.1), std::vector<int>{0});    // 0.3 m < th1
  EXPECT_EQ(hard.associate({box(1.15, 0)}, 0.2), std::vector<int>{-1});  // 1.0 m: ambiguous
  EXPECT_EQ(hard.associate({box(2.65, 0)}, 0.3), std::vector<int>{1});   // 2.5 m > th2: new
  // The map centre is the average of the matched observations: x of slot 0 = 0.15 + 1.25.
  const auto tracks = hard.activeTracks();
  ASSERT_EQ(tracks.size(), 2u);
  EXPECT_NEAR(tracks[0].slot_w.center().x(), 1.40, 1e-12);
  EXPECT_EQ(tracks[0].hits, 2);
}

// ---- simulated sequences -----------------------------------------------------------------

TEST(SlotTrackingSimulation, SortKeepsIdsDrivingPastTwoRowsWithDrift) {
  const std::vector<TrueSlot> slots = twoRows(16);  // 32 slots, 40 m of aisle
  Drive drive;
  drive.T_w_b_true = straight(-6.0, 3.0);
  drive.duration_s = 17.0;
  // 2 % scale error along the motion and 0.3°/s of yaw drift: typical VIO without loop
  // closure over tens of metres.
  drive.drift_velocity = Eigen::Vector2d(0.06, 0.0);
  drive.drift_yaw_rate = 0.3 * M_PI / 180.0;
  TrackingScore sort_total, hard_total;
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const std::vector<Frame> frames = simulate(slots, drive, seed);
    auto sort = makeSlotAssociator(sortOptions());
    auto hard = makeSlotAssociator(hardMatchOptions());
    const TrackingScore s = runAndScore(*sort, frames);
    const TrackingScore h = runAndScore(*hard, frames);
    sort_total.detections += s.detections;
    sort_total.labelled += s.labelled;
    sort_total.id_switches += s.id_switches;
    sort_total.fragmentation += s.fragmentation;
    sort_total.merges += s.merges;
    sort_total.slots_with_id += s.slots_with_id;
    sort_total.distinct_ids += s.distinct_ids;
    hard_total.detections += h.detections;
    hard_total.labelled += h.labelled;
    hard_total.id_switches += h.id_switches;
    hard_total.fragmentation += h.fragmentation;
    hard_total.merges += h.merges;
    hard_total.slots_with_id += h.slots_with_id;
    hard_total.distinct_ids += h.distinct_ids;
  }
  std::cout << "[ drive past, 5 seeds ] sort: " << sort_total << "\n"
            << "[ drive past, 5 seeds ] hard match: " << hard_total << "\n";
  EXPECT_EQ(sort_total.id_switches, 0);
  EXPECT_EQ(sort_total.fragmentation, 0);
  EXPECT_EQ(sort_total.merges, 0);
  EXPECT_EQ(sort_total.slots_with_id, 5 * 32);
  // All but the first min_hits − 1 sightings of each slot get an id.
  EXPECT_GT(sort_total.labelled, 0.9 * sort_total.detections);
}

TEST(SlotTrackingSimulation, HardMatchDuplicatesUnderDriftSortDoesNot) {
  // Creeping along the aisle (1 m/s, a slot stays in view ~11 s) while the estimate
  // drifts 0.2 m/s sideways (e.g. a velocity error without wheel odometry): a slot's
  // observed centre walks ~2 m during its visibility. VISSLAM's averaged centre lags
  // behind: first the detections fall between th1 and th2 (discarded), then beyond th2
  // (a duplicate slot). SORT's filter follows the slow drift.
  const std::vector<TrueSlot> slots = slotRow(8, 0.0, -2.5, -1.0, 0);
  Drive drive;
  drive.T_w_b_true = straight(-6.0, 0.7);
  drive.duration_s = 40.0;
  drive.drift_velocity = Eigen::Vector2d(0.0, 0.25);
  const std::vector<Frame> frames = simulate(slots, drive, 42);
  auto sort = makeSlotAssociator(sortOptions());
  auto hard = makeSlotAssociator(hardMatchOptions());
  const TrackingScore s = runAndScore(*sort, frames);
  const TrackingScore h = runAndScore(*hard, frames);
  std::cout << "[ creeping, lateral drift ] sort: " << s << "\n"
            << "[ creeping, lateral drift ] hard match: " << h << "\n";
  EXPECT_EQ(s.fragmentation, 0);
  EXPECT_EQ(s.id_switches, 0);
  EXPECT_EQ(s.distinct_ids, 8);
  EXPECT_GE(h.distinct_ids, 12) << "hard match should create duplicate slots";
  EXPECT_GE(h.fragmentation, 4);
  EXPECT_LT(h.labelled, 0.8 * h.detections) << "hard match should discard many detections";
}

TEST(SlotTrackingSimulation, PersistentMapKeepsIdsWhenTheVehicleReturns) {
  // Forward along the row for 20 s, then back in reverse: the first slots leave the view
  // for ~20 s and come back. Without the persistent map they get new ids.
  const std::vector<TrueSlot> slots = slotRow(14, 0.0, -2.5, -1.0, 0);
  Drive drive;
  drive.T_w_b_true = [](double t) {
    const double x = t < 12.0 ? -4.0 + 3.0 * t : 32.0 - 3.0 * (t - 12.0);
    return Eigen::Isometry2d(Eigen::Translation2d(x, 0.0));
  };
  drive.duration_s = 24.0;
  drive.drift_velocity = Eigen::Vector2d(0.02, 0.01);
  const std::vector<Frame> frames = simulate(slots, drive, 7);
  SlotTrackerOptions with_map = sortOptions();
  with_map.persistent_map = true;
  auto plain = makeSlotAssociator(sortOptions());
  auto persistent = makeSlotAssociator(with_map);
  const TrackingScore p = runAndScore(*plain, frames);
  const TrackingScore m = runAndScore(*persistent, frames);
  std::cout << "[ out and back ] sort: " << p << "\n[ out and back ] sort + map: " << m << "\n";
  EXPECT_EQ(m.fragmentation, 0);
  EXPECT_EQ(m.merges, 0);
  EXPECT_EQ(m.distinct_ids, 14);
  EXPECT_EQ(persistent->mapTracks().size(), 14u);
  // Slots near the turning point never leave the view; the others get a second id.
  EXPECT_GE(p.fragmentation, 8);
  EXPECT_EQ(p.merges, 0);
}

// ---- slot-based ego-motion (used where a recording has no pose) -------------------------

TEST(SlotEgoMotion, FitRigid2dRecoversAnExactMotion) {
  const Eigen::Isometry2d T_b_a = Eigen::Translation2d(1.5, -0.7) * Eigen::Rotation2Dd(0.3);
  std::vector<Eigen::Vector2d> a = {{0, 0}, {2.5, 0}, {2.5, -5}, {0, -5}, {7, 3}};
  std::vector<Eigen::Vector2d> b;
  for (const auto& p : a) b.push_back(T_b_a * p);
  b.back() += Eigen::Vector2d(3.0, 3.0);  // an outlier with zero weight is ignored
  Eigen::Isometry2d fitted;
  ASSERT_TRUE(fitRigid2d(a, b, {1, 1, 0.5, 0.5, 0.0}, fitted));
  EXPECT_TRUE(fitted.matrix().isApprox(T_b_a.matrix(), 1e-12));
  // One point cannot fix the rotation.
  EXPECT_FALSE(fitRigid2d({a[0]}, {b[0]}, {1.0}, fitted));
}

TEST(SlotEgoMotion, FollowsACurvedDriveFromNoisySlots) {
  // 3 m/s for 15 s on an arc of 0.02 rad/s past two rows; detections in the body frame.
  const std::vector<TrueSlot> slots = twoRows(24);
  Drive drive;
  drive.T_w_b_true = [](double t) {
    const double w = 0.02, v = 3.0;
    const double yaw = w * t;
    return Eigen::Isometry2d(
        Eigen::Translation2d(v / w * std::sin(yaw), v / w * (1.0 - std::cos(yaw))) *
        Eigen::Rotation2Dd(yaw));
  };
  drive.duration_s = 15.0;
  // Bend the rows with the path: a slot's corners (x, y) of the straight layout are put
  // at lateral offset y beside the path point reached at arc length x. Slots are in view
  // from the first frame: without any slot the motion is unobservable.
  std::vector<TrueSlot> curved = slots;
  for (TrueSlot& s : curved) {
    for (Eigen::Vector2d& c : s.slot_w.corners) {
      c = drive.T_w_b_true(c.x() / 3.0) * Eigen::Vector2d(0.0, c.y());
    }
  }
  const std::vector<Frame> frames = simulate(curved, drive, 11);
  SlotEgoMotion ego;
  Eigen::Isometry2d last = Eigen::Isometry2d::Identity();
  int predicted_only = 0;
  for (const Frame& frame : frames) {
    const Eigen::Isometry2d T_b_w = drive.T_w_b_true(frame.t_s).inverse();
    std::vector<MetricSlot> slots_b;
    for (const MetricSlot& s : frame.detections_w) slots_b.push_back(transformSlot(T_b_w, s));
    const SlotEgoMotionStep step = ego.update(slots_b, frame.t_s);
    predicted_only += step.predicted_only ? 1 : 0;
    last = step.T_w_b;
  }
  // Truth relative to the first pose.
  const Eigen::Isometry2d truth =
      drive.T_w_b_true(0.0).inverse() * drive.T_w_b_true(frames.back().t_s);
  const double path = 3.0 * frames.back().t_s;
  const double position_error = (last.translation() - truth.translation()).norm();
  const double yaw_error =
      std::abs(Eigen::Rotation2Dd(last.linear().transpose() * truth.linear()).smallestAngle());
  std::cout << "[ slot ego-motion ] " << path << " m: position error " << position_error
            << " m, yaw error " << yaw_error * 180.0 / M_PI << " deg\n";
  // Frame-to-frame odometry drifts like a random walk: over seeds 11–14 the error was
  // 0.14–0.90 m and 0.07–1.2°. Bounds leave room for that spread.
  EXPECT_LT(position_error, 0.03 * path);
  EXPECT_LT(yaw_error, 2.0 * M_PI / 180.0);
  EXPECT_LE(predicted_only, 2);
}

}  // namespace
}  // namespace vipsodom::perception
