// Tests of the simulated slot detections (sim_slot_detections.h): the noise and miss/false-
// positive statistics against the configuration, determinism and stream independence, the
// slot_detections.csv round trip and its error messages; plus the (disabled) calibration run
// that measures the classical detector on the simulator's BEV images, whose figures are the
// source of the defaults (run with --gtest_also_run_disabled_tests).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <tuple>

#include "vipsodom/datasets/dataset_io.h"
#include "vipsodom/datasets/sim_slot_detections.h"
#include "vipsodom/datasets/simulator.h"
#include "vipsodom/perception/detection_metrics.h"
#include "vipsodom/perception/slot_detector_classical.h"

namespace vipsodom::datasets {
namespace {

namespace fs = std::filesystem;

// One simulation shared by the statistics tests (lot1 round: many slots, long).
const Simulation& roundSimulation() {
  static const Simulation sim = simulate("lot1", "round", 2);
  return sim;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Ground truth of a detection: the frame's bev_slots entry with the same time and slot id.
const BevSlotObservation& truthOf(const Dataset& d, const BevSlotObservation& det, int id) {
  auto it = std::lower_bound(d.bev_slots.begin(), d.bev_slots.end(), det.t,
                             [](const BevSlotObservation& s, double t) { return s.t < t; });
  for (; it != d.bev_slots.end() && it->t == det.t; ++it)
    if (it->slot_id == id) return *it;
  throw std::logic_error("no truth for a detection");
}

TEST(SimSlotDetections, CornerNoiseGrowsWithDistanceAsConfigured) {
  const Simulation& sim = roundSimulation();
  const Dataset& d = sim.dataset;
  const SlotDetectionSimConfig& c = sim.config.slot_detection;
  const perception::BevGeometry bev(d.calib.bev);
  ASSERT_EQ(d.bev_slot_detections.size(), d.bev_slot_detection_truth_ids.size());
  // Per distance band: measured variance per axis and the model's variance
  // σ(d)² + σ_offset², both averaged over the visible corners in the band.
  struct Band {
    double lo, hi, measured = 0.0, expected = 0.0;
    int n = 0;
  };
  std::vector<Band> bands = {{0.2, 0.65}, {0.8, 1.0}, {1.0, 1.42}};
  for (size_t i = 0; i < d.bev_slot_detections.size(); ++i) {
    const int id = d.bev_slot_detection_truth_ids[i];
    if (id < 0) continue;
    const BevSlotObservation& det = d.bev_slot_detections[i];
    const BevSlotObservation& gt = truthOf(d, det, id);
    for (int k = 0; k < 4; ++k) {
      if (!gt.slot.corner_visible[k]) continue;
      const double r = normalisedBevDistance(bev, gt.slot.corners_px[k]);
      for (Band& b : bands) {
        if (r < b.lo || r >= b.hi) continue;
        const Eigen::Vector2d e = det.slot.corners_px[k] - gt.slot.corners_px[k];
        b.measured += 0.5 * e.squaredNorm();
        b.expected += std::pow(c.cornerSigmaPx(r), 2) + std::pow(c.offset_sigma_px, 2);
        ++b.n;
      }
    }
  }
  for (const Band& b : bands) {
    ASSERT_GT(b.n, 200) << "corners in band [" << b.lo << ", " << b.hi << ")";
    const double measured = std::sqrt(b.measured / b.n), expected = std::sqrt(b.expected / b.n);
    std::cout << "d in [" << b.lo << ", " << b.hi << "): " << b.n << " corners, sigma " << measured
              << " px (model " << expected << ")\n";
    EXPECT_NEAR(measured, expected, 0.2 * expected) << "band [" << b.lo << ", " << b.hi << ")";
  }
  // The edge really is noisier than the centre (σ grows by 1 + k d²).
  EXPECT_GT(std::sqrt(bands[1].measured / bands[1].n),
            1.3 * std::sqrt(bands[0].measured / bands[0].n));
}

TEST(SimSlotDetections, MissAndFalsePositiveRatesFollowTheModel) {
  const Simulation& sim = roundSimulation();
  const Dataset& d = sim.dataset;
  const SlotDetectionSimConfig& c = sim.config.slot_detection;
  const perception::BevGeometry bev(d.calib.bev);
  // Expected number of reported true slots: Σ (1 − p_miss) over the ground truth.
  double expected_hits = 0.0, expected_hidden_hits = 0.0;
  int hidden_truth = 0;
  std::map<std::pair<double, int>, bool> truth_hidden;
  for (const BevSlotObservation& s : d.bev_slots) {
    const int hidden = !s.slot.corner_visible[0] + !s.slot.corner_visible[1];
    const Eigen::Vector2d mid = 0.5 * (s.slot.corners_px[0] + s.slot.corners_px[1]);
    const double p = 1.0 - c.missProbability(normalisedBevDistance(bev, mid), hidden);
    expected_hits += p;
    if (hidden > 0) {
      expected_hidden_hits += p;
      ++hidden_truth;
    }
    truth_hidden[{s.t, s.slot_id}] = hidden > 0;
  }
  int hits = 0, hidden_hits = 0, false_positives = 0, flips = 0;
  for (size_t i = 0; i < d.bev_slot_detections.size(); ++i) {
    const int id = d.bev_slot_detection_truth_ids[i];
    const BevSlotObservation& det = d.bev_slot_detections[i];
    EXPECT_EQ(det.slot_id, -1) << "detections are anonymous";
    EXPECT_GE(det.slot.confidence, c.confidence_min);
    EXPECT_LE(det.slot.confidence, 1.0);
    if (id < 0) {
      ++false_positives;
      continue;
    }
    ++hits;
    hidden_hits += truth_hidden.at({det.t, id});
    flips += det.slot.occupancy != truthOf(d, det, id).slot.occupancy;
  }
  ASSERT_GT(d.bev_slots.size(), 1000u);
  ASSERT_GT(hidden_truth, 100);
  std::cout << "truth " << d.bev_slots.size() << ", reported " << hits << " (expected "
            << expected_hits << "), hidden-corner slots reported " << hidden_hits << " of "
            << hidden_truth << " (expected " << expected_hidden_hits << "), false positives "
            << false_positives << ", occupancy flips " << flips << "\n";
  // Binomial sums: 5 standard deviations are a few per cent here.
  EXPECT_NEAR(hits, expected_hits, 5.0 * std::sqrt(expected_hits));
  EXPECT_NEAR(hidden_hits, expected_hidden_hits, 5.0 * std::sqrt(expected_hidden_hits) + 1.0);
  // Hidden entrance corners really are missed more often than the average.
  EXPECT_LT(hidden_hits / static_cast<double>(hidden_truth),
            0.8 * hits / static_cast<double>(d.bev_slots.size()));
  int frames_with_truth = 0;
  for (size_t i = 0; i < d.bev_slots.size(); ++i)
    frames_with_truth += i == 0 || d.bev_slots[i].t != d.bev_slots[i - 1].t;
  const double expected_fp = c.false_positive_rate * frames_with_truth;
  EXPECT_NEAR(false_positives, expected_fp, 5.0 * std::sqrt(expected_fp) + 1.0);
  EXPECT_NEAR(flips, c.occupancy_flip * hits, 5.0 * std::sqrt(c.occupancy_flip * hits) + 1.0);
}

TEST(SimSlotDetections, FalsePositivesAreWrongSlotsNextToRealOnes) {
  const Simulation& sim = roundSimulation();
  const Dataset& d = sim.dataset;
  const double mpp = perception::BevGeometry(d.calib.bev).metresPerPixel();
  int checked = 0;
  for (size_t i = 0; i < d.bev_slot_detections.size(); ++i) {
    if (d.bev_slot_detection_truth_ids[i] >= 0) continue;
    const BevSlotObservation& det = d.bev_slot_detections[i];
    // Far from every true slot of the frame by its centre (≥ a metre), but sharing an
    // entrance corner with one of them (within the noise).
    double nearest_center = INFINITY, nearest_corner = INFINITY;
    for (const BevSlotObservation& s : d.bev_slots) {
      if (s.t != det.t) continue;
      nearest_center = std::min(nearest_center, (s.slot.centerPx() - det.slot.centerPx()).norm());
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b)
          nearest_corner =
              std::min(nearest_corner, (s.slot.corners_px[a] - det.slot.corners_px[b]).norm());
    }
    EXPECT_GT(nearest_center * mpp, 1.0) << "t " << det.t;
    EXPECT_LT(nearest_corner * mpp, 0.4) << "t " << det.t;
    ++checked;
  }
  EXPECT_GT(checked, 5);
}

TEST(SimSlotDetections, DeterministicInTheSeedAndIndependentOfOtherStreams) {
  const fs::path root = fs::temp_directory_path() / "vipsodom_test_sim_slot_detections_det";
  fs::remove_all(root);
  SimConfig changed;
  changed.slot_detection.sigma0_px = 3.0;
  changed.slot_detection.false_positive_rate = 1.0;
  writeDataset((root / "a").string(), simulate("lot2", "right_90deg", 4).dataset);
  writeDataset((root / "b").string(), simulate("lot2", "right_90deg", 4).dataset);
  writeDataset((root / "c").string(), simulate("lot2", "right_90deg", 4, changed).dataset);
  writeDataset((root / "d").string(), simulate("lot2", "right_90deg", 5).dataset);
  int files = 0;
  for (const auto& entry : fs::directory_iterator(root / "a")) {
    const fs::path name = entry.path().filename();
    EXPECT_EQ(slurp(root / "a" / name), slurp(root / "b" / name)) << name;
    // Other settings of the detection model change only its own file.
    if (name != "slot_detections.csv") {
      EXPECT_EQ(slurp(root / "a" / name), slurp(root / "c" / name)) << name;
    }
    ++files;
  }
  EXPECT_GE(files, 10);
  EXPECT_NE(slurp(root / "a" / "slot_detections.csv"), slurp(root / "c" / "slot_detections.csv"));
  EXPECT_NE(slurp(root / "a" / "slot_detections.csv"), slurp(root / "d" / "slot_detections.csv"));
  fs::remove_all(root);
}

TEST(SimSlotDetections, NoiseFreeReportsTheGroundTruthAnonymously) {
  SimConfig config;
  config.noise_free = true;
  const Dataset d = simulate("lot1", "left_45deg", 1, config).dataset;
  ASSERT_EQ(d.bev_slot_detections.size(), d.bev_slots.size());
  for (size_t i = 0; i < d.bev_slots.size(); ++i) {
    EXPECT_EQ(d.bev_slot_detections[i].slot_id, -1);
    EXPECT_EQ(d.bev_slot_detection_truth_ids[i], d.bev_slots[i].slot_id);
    for (int k = 0; k < 4; ++k)
      EXPECT_EQ(d.bev_slot_detections[i].slot.corners_px[k], d.bev_slots[i].slot.corners_px[k]);
  }
}

TEST(SimSlotDetections, FileRoundTripAndErrors) {
  const fs::path dir = fs::temp_directory_path() / "vipsodom_test_sim_slot_detections_io";
  fs::remove_all(dir);
  const Dataset& original = roundSimulation().dataset;
  writeDataset(dir.string(), original);
  const Dataset read = readDataset(dir.string());
  ASSERT_EQ(read.bev_slot_detections.size(), original.bev_slot_detections.size());
  EXPECT_EQ(read.bev_slot_detection_truth_ids, original.bev_slot_detection_truth_ids);
  for (size_t i = 0; i < read.bev_slot_detections.size(); ++i) {
    const BevSlotObservation &a = original.bev_slot_detections[i], &b = read.bev_slot_detections[i];
    ASSERT_EQ(a.t, b.t);
    EXPECT_EQ(a.slot_id, b.slot_id);
    EXPECT_EQ(a.slot.type, b.slot.type);
    EXPECT_EQ(a.slot.occupancy, b.slot.occupancy);
    EXPECT_EQ(a.slot.confidence, b.slot.confidence);
    EXPECT_EQ(a.slot.corner_visible, b.slot.corner_visible);
    for (int k = 0; k < 4; ++k) EXPECT_EQ(a.slot.corners_px[k], b.slot.corners_px[k]);
  }
  // Malformed rows name the file and the line (line 1 is the header comment).
  const fs::path file = dir / "slot_detections.csv";
  const std::string good = slurp(file);
  auto expectError = [&](const std::string& text, const std::string& needle) {
    { std::ofstream(file, std::ios::binary) << text; }
    try {
      readDataset(dir.string());
      ADD_FAILURE() << "expected an error containing " << needle;
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const std::string header =
      "# t,slot_id,type,occupancy,u0,v0,u1,v1,u2,v2,u3,v3,visible,"
      "confidence,truth_id\n";
  const std::string row = "0.5,-1,perpendicular,vacant,1,2,3,4,5,6,7,8,1101,0.9,12\n";
  expectError(header + row + "0.4,-1,perpendicular,vacant,1,2,3,4,5,6,7,8,1101,0.9,12\n",
              "slot_detections.csv:3: timestamp 0.4");
  expectError(header + row + "0.6,-1,perpendicular,vacant,1,2,3,4,5,6,7,8,1101,0.9\n",
              "slot_detections.csv:3: expected 15 fields, got 14");
  expectError(header + "0.6,-1,perpendicular,vacant,1,2,3,4,5,6,7,x,1101,0.9,3\n",
              "slot_detections.csv:2: field 'v3'");
  expectError(header + "0.6,-1,perpendicular,vacant,1,2,3,4,5,6,7,8,1101,1.5,3\n",
              "slot_detections.csv:2: confidence");
  expectError(header + "0.6,-1,perpendicular,vacant,1,2,3,4,5,6,7,8,1101,0.9,x\n",
              "slot_detections.csv:2: field 'truth_id'");
  fs::remove_all(dir);
}

TEST(SimSlotDetections, ConfigIsReadValidatedAndTheShippedDefaultsAgree) {
  const SimConfig c =
      SimConfig::fromYaml(YAML::Load("slot_detection: {sigma0_px: 2.5, miss_edge: 0.5}"), "x");
  EXPECT_EQ(c.slot_detection.sigma0_px, 2.5);
  EXPECT_EQ(c.slot_detection.miss_edge, 0.5);
  EXPECT_THROW(SimConfig::fromYaml(YAML::Load("slot_detection: {sigma: 1}"), "x"),
               std::invalid_argument);
  try {
    SimConfig::fromYaml(YAML::Load("slot_detection: {miss_center: 1.5}"), "x.yaml");
    FAIL() << "expected an exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("x.yaml: slot_detection.miss_center"), std::string::npos)
        << e.what();
  }
  const SimConfig shipped = SimConfig::loadYaml(std::string(VIPSODOM_SOURCE_DIR) +
                                                "/experiments/configs/sim/default.yaml");
  const SlotDetectionSimConfig &a = shipped.slot_detection, b;
  EXPECT_DOUBLE_EQ(a.sigma0_px, b.sigma0_px);
  EXPECT_DOUBLE_EQ(a.sigma_growth, b.sigma_growth);
  EXPECT_DOUBLE_EQ(a.hidden_corner_sigma_factor, b.hidden_corner_sigma_factor);
  EXPECT_DOUBLE_EQ(a.offset_sigma_px, b.offset_sigma_px);
  EXPECT_DOUBLE_EQ(a.miss_center, b.miss_center);
  EXPECT_DOUBLE_EQ(a.miss_edge, b.miss_edge);
  EXPECT_DOUBLE_EQ(a.miss_hidden_corner, b.miss_hidden_corner);
  EXPECT_DOUBLE_EQ(a.false_positive_rate, b.false_positive_rate);
  EXPECT_DOUBLE_EQ(a.occupancy_flip, b.occupancy_flip);
  EXPECT_DOUBLE_EQ(a.confidence_true_mean, b.confidence_true_mean);
  EXPECT_DOUBLE_EQ(a.confidence_true_sigma, b.confidence_true_sigma);
  EXPECT_DOUBLE_EQ(a.confidence_false_mean, b.confidence_false_mean);
  EXPECT_DOUBLE_EQ(a.confidence_false_sigma, b.confidence_false_sigma);
  EXPECT_DOUBLE_EQ(a.confidence_min, b.confidence_min);
  EXPECT_EQ(shipped.bev.renderer, SimConfig().bev.renderer);
  EXPECT_EQ(shipped.bev.surround_width_px, SimConfig().bev.surround_width_px);
  EXPECT_EQ(shipped.bev.surround_height_px, SimConfig().bev.surround_height_px);
  EXPECT_EQ(shipped.bev.surround_supersampling, SimConfig().bev.surround_supersampling);
  try {
    SimConfig::fromYaml(YAML::Load("bev: {renderer: raytrace}"), "x.yaml");
    FAIL() << "expected an exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("x.yaml: bev.renderer: expected one of direct, surround"),
              std::string::npos)
        << e.what();
  }
}

// ---- calibration (disabled: a measurement, not a check) ------------------------------------
//
// Runs the classical detector on Dataset::bev_image frames of several maneuvers and matches
// its slots to the ground truth (both entrance corners within the PS2.0 tolerance, 9.6 px at
// 576 px). Prints, per distance band, the corner error σ per axis of the entrance corners,
// the common offset (from the covariance of the two corners' errors), the recall of slots
// with both entrance corners visible and with a hidden one, false positives per frame, the
// occupancy error rate and the confidence of true/false detections.
void calibrateAgainstTheClassicalDetector(const SimConfig& config, size_t frame_step) {
  perception::ClassicalSlotDetector detector;
  struct Band {
    double lo, hi;
    double sq = 0.0, cross = 0.0;
    int corners = 0, slots = 0, truth = 0, found = 0;
    std::vector<double> abs = {};
  };
  std::vector<Band> bands = {{0.0, 0.3}, {0.3, 0.5}, {0.5, 0.7}, {0.7, 0.9}, {0.9, 1.5}};
  int hidden_truth = 0, hidden_found = 0, frames = 0, false_pos = 0, occ_known = 0, occ_wrong = 0,
      occ_unknown = 0;
  double conf_t = 0, conf_t2 = 0, conf_f = 0, conf_f2 = 0;
  int n_t = 0, swapped_order = 0;
  int fp_on_corners[3] = {0, 0, 0};
  for (const auto& [lot, maneuver] :
       std::vector<std::pair<std::string, std::string>>{{"lot1", "round"},
                                                        {"lot2", "left_90deg"},
                                                        {"lot1", "right_parallel"},
                                                        {"lot2", "straight_0deg"}}) {
    const Simulation sim = simulate(lot, maneuver, 1, config);
    const Dataset& d = sim.dataset;
    const perception::BevGeometry bev(d.calib.bev);
    const double tol = perception::pointTolerancePx(bev.width());
    auto T_w_b_at = [&](double t) {
      const StampedPose& p =
          *std::lower_bound(d.groundtruth.begin(), d.groundtruth.end(), t - 1e-9,
                            [](const StampedPose& a, double time) { return a.t < time; });
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = p.q.toRotationMatrix();
      T.translation() = p.p;
      return T;
    };
    for (size_t f = 0; f < d.bev_frame_times.size(); f += frame_step) {
      const double t = d.bev_frame_times[f];
      std::vector<const BevSlotObservation*> truth;
      for (const BevSlotObservation& s : d.bev_slots)
        if (s.t == t) truth.push_back(&s);
      if (truth.empty()) continue;
      ++frames;
      const perception::SlotDetectionResult result =
          detector.detect(d.bev_image(f), bev.metresPerPixel());
      // Greedy one-to-one match on the worse entrance corner.
      std::vector<std::tuple<double, int, int>> pairs;
      for (size_t i = 0; i < result.slots.size(); ++i)
        for (size_t j = 0; j < truth.size(); ++j) {
          const auto& a = result.slots[i].corners_px;
          const auto& b = truth[j]->slot.corners_px;
          const double e = std::min(std::max((a[0] - b[0]).norm(), (a[1] - b[1]).norm()),
                                    std::max((a[0] - b[1]).norm(), (a[1] - b[0]).norm()));
          if (e <= tol) pairs.emplace_back(e, static_cast<int>(i), static_cast<int>(j));
        }
      std::sort(pairs.begin(), pairs.end());
      std::vector<int> det_match(result.slots.size(), -1), gt_match(truth.size(), -1);
      for (const auto& [e, i, j] : pairs) {
        if (det_match[i] >= 0 || gt_match[j] >= 0) continue;
        det_match[i] = j;
        gt_match[j] = i;
      }
      for (size_t i = 0; i < result.slots.size(); ++i) {
        const double c = result.slots[i].confidence;
        if (det_match[i] < 0) {
          // How many of its entrance corners lie on a painted slot corner of the world.
          int on_corner = 0;
          const Eigen::Isometry3d T_b_w = T_w_b_at(t).inverse();
          for (int k = 0; k < 2; ++k) {
            bool near = false;
            for (const WorldSlotTruth& w : d.world_slots)
              for (const Eigen::Vector2d& c : w.corners) {
                const Eigen::Vector3d c_b = T_b_w * Eigen::Vector3d(c.x(), c.y(), 0.0);
                near |=
                    (bev.bodyToPixel(c_b.head<2>()) - result.slots[i].corners_px[k]).norm() <= tol;
              }
            on_corner += near;
          }
          ++fp_on_corners[on_corner];
          ++false_pos;
          conf_f += c;
          conf_f2 += c * c;
          continue;
        }
        ++n_t;
        conf_t += c;
        conf_t2 += c * c;
        const perception::SlotDetection& gt = truth[det_match[i]]->slot;
        const perception::SlotOccupancy o = result.slots[i].occupancy;
        if (o == perception::SlotOccupancy::kUnknown) {
          ++occ_unknown;
        } else {
          ++occ_known;
          occ_wrong += o != gt.occupancy;
        }
        // The detector may list the entrance pair in the other order.
        const auto& dc = result.slots[i].corners_px;
        const bool swapped = (dc[0] - gt.corners_px[0]).norm() > (dc[0] - gt.corners_px[1]).norm();
        const Eigen::Vector2d e0 = dc[swapped ? 1 : 0] - gt.corners_px[0];
        const Eigen::Vector2d e1 = dc[swapped ? 0 : 1] - gt.corners_px[1];
        if (swapped) ++swapped_order;
        for (int k = 0; k < 2; ++k) {
          const double r = normalisedBevDistance(bev, gt.corners_px[k]);
          for (Band& b : bands)
            if (r >= b.lo && r < b.hi) {
              b.sq += 0.5 * (k == 0 ? e0 : e1).squaredNorm();
              b.abs.push_back(std::abs((k == 0 ? e0 : e1).x()));
              b.abs.push_back(std::abs((k == 0 ? e0 : e1).y()));
              ++b.corners;
            }
        }
        const double r = normalisedBevDistance(bev, 0.5 * (gt.corners_px[0] + gt.corners_px[1]));
        for (Band& b : bands)
          if (r >= b.lo && r < b.hi) {
            b.cross += 0.5 * e0.dot(e1);
            ++b.slots;
          }
      }
      for (size_t j = 0; j < truth.size(); ++j) {
        const perception::SlotDetection& gt = truth[j]->slot;
        const bool hidden = !gt.corner_visible[0] || !gt.corner_visible[1];
        if (hidden) {
          ++hidden_truth;
          hidden_found += gt_match[j] >= 0;
          continue;
        }
        const double r = normalisedBevDistance(bev, 0.5 * (gt.corners_px[0] + gt.corners_px[1]));
        for (Band& b : bands)
          if (r >= b.lo && r < b.hi) {
            ++b.truth;
            b.found += gt_match[j] >= 0;
          }
      }
    }
  }
  std::cout << "frames " << frames << ", matched slots " << n_t << " (" << swapped_order
            << " with the entrance pair swapped)\n";
  for (Band& b : bands) {
    // Robust σ per axis: 1.4826 × the median absolute error (the RMS is dominated by the few
    // errors near the matching tolerance).
    double robust = 0.0;
    if (!b.abs.empty()) {
      std::nth_element(b.abs.begin(), b.abs.begin() + b.abs.size() / 2, b.abs.end());
      robust = 1.4826 * b.abs[b.abs.size() / 2];
    }
    std::cout << "d [" << b.lo << ", " << b.hi << "): corner sigma/axis robust " << robust
              << " px, rms " << std::sqrt(b.sq / std::max(1, b.corners)) << " px (" << b.corners
              << " corners), common offset var/axis " << b.cross / std::max(1, b.slots)
              << " px^2, recall (visible) " << b.found << "/" << b.truth << "\n";
  }
  std::cout << "false positives with 0/1/2 entrance corners on painted slot corners: "
            << fp_on_corners[0] << "/" << fp_on_corners[1] << "/" << fp_on_corners[2] << "\n";
  std::cout << "hidden-entrance slots found " << hidden_found << "/" << hidden_truth
            << ", false positives " << false_pos << " (" << false_pos / double(frames)
            << " per frame), occupancy wrong " << occ_wrong << "/" << occ_known << " (unknown "
            << occ_unknown << ")\n";
  const double mt = conf_t / std::max(1, n_t), mf = conf_f / std::max(1, false_pos);
  std::cout << "confidence true " << mt << " +- "
            << std::sqrt(std::max(0.0, conf_t2 / std::max(1, n_t) - mt * mt)) << ", false " << mf
            << " +- " << std::sqrt(std::max(0.0, conf_f2 / std::max(1, false_pos) - mf * mf))
            << "\n";
}

TEST(SimSlotDetections, DISABLED_CalibrateAgainstTheClassicalDetector) {
  calibrateAgainstTheClassicalDetector(SimConfig{}, 10);
}

// The same on the IPM of the ray-cast fisheye views (bev.renderer: surround), which has the
// real stretching towards the border; every 20th frame (about a second per frame).
TEST(SimSlotDetections, DISABLED_CalibrateAgainstTheClassicalDetectorOnSurroundIpm) {
  SimConfig config;
  config.bev.renderer = "surround";
  calibrateAgainstTheClassicalDetector(config, 20);
}

}  // namespace
}  // namespace vipsodom::datasets
