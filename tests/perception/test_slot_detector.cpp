// The parking-slot detector: factory/config, the classical detector on drawn BEV scenes with
// known corners, on the simulator's BEV renderer, and on the real PS2.0 sample.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "simulated_bev_frames.h"
#include "vipsodom/datasets/lot_world.h"
#include "vipsodom/datasets/sim_bev.h"
#include "vipsodom/datasets/simulator.h"
#include "vipsodom/perception/detection_metrics.h"
#include "vipsodom/perception/ps2_labels.h"
#include "vipsodom/perception/slot_detector_classical.h"

namespace vipsodom::perception {
namespace {

// --- factory ---------------------------------------------------------------------------

TEST(SlotDetectorFactory, BuildsClassicalFromYamlWithThreshold) {
  const auto detector = makeSlotDetector(
      YAML::Load("{type: classical, confidence_threshold: 0.7, lines: {ground_window_m: 1.0}}"));
  EXPECT_EQ(detector->type(), "classical");
  EXPECT_DOUBLE_EQ(detector->confidenceThreshold(), 0.7);
  const auto* classical = dynamic_cast<const ClassicalSlotDetector*>(detector.get());
  ASSERT_NE(classical, nullptr);
  EXPECT_DOUBLE_EQ(classical->options().lines.ground_window_m, 1.0);
  // Defaults: classical with the paper's threshold.
  EXPECT_DOUBLE_EQ(makeSlotDetector(YAML::Node())->confidenceThreshold(), 0.5);
}

TEST(SlotDetectorFactory, UnknownTypeListsKnownTypes) {
  try {
    makeSlotDetector(YAML::Load("{type: yolo}"), "cfg.yaml: detector");
    FAIL() << "expected an exception";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("yolo"), std::string::npos) << what;
    EXPECT_NE(what.find("classical"), std::string::npos) << what;
    EXPECT_NE(what.find("cfg.yaml"), std::string::npos) << what;
  }
}

TEST(SlotDetectorFactory, BadKeysAndValuesAreNamed) {
  try {
    makeSlotDetector(YAML::Load("{type: classical, points: {min_junction_angel_deg: 20}}"));
    FAIL() << "expected an exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("min_junction_angel_deg"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("min_junction_angle_deg"), std::string::npos);
  }
  EXPECT_THROW(makeSlotDetector(YAML::Load("{confidence_threshold: 1.5}")), std::invalid_argument);
  EXPECT_THROW(makeSlotDetector(YAML::Load("{slots: {third_point_distance_m: far}}")),
               std::invalid_argument);
}

// A stand-in for a learned model: registered by name, built by config.
class FixedDetector : public SlotDetector {
 public:
  using SlotDetector::SlotDetector;
  std::string type() const override { return "fixed_for_test"; }

 protected:
  SlotDetectionResult detectCandidates(const cv::Mat&, double) const override {
    SlotDetectionResult r;
    for (double c : {0.2, 0.6, 0.9}) {
      MarkingPoint p;
      p.confidence = c;
      r.marking_points.push_back(p);
    }
    return r;
  }
};

TEST(SlotDetectorFactory, RegisteredTypeIsSelectableAndThresholdApplies) {
  registerSlotDetectorType("fixed_for_test", [](const YAML::Node& node, const std::string&) {
    return std::make_unique<FixedDetector>(node["confidence_threshold"].as<double>(0.5));
  });
  EXPECT_THROW(registerSlotDetectorType("fixed_for_test", nullptr), std::invalid_argument);
  const auto types = knownSlotDetectorTypes();
  EXPECT_NE(std::find(types.begin(), types.end(), "fixed_for_test"), types.end());
  const cv::Mat image(10, 10, CV_8UC3, cv::Scalar::all(100));
  EXPECT_EQ(makeSlotDetector(YAML::Load("{type: fixed_for_test}"))
                ->detect(image, 0.02)
                .marking_points.size(),
            2u);
  EXPECT_EQ(makeSlotDetector(YAML::Load("{type: fixed_for_test, confidence_threshold: 0.8}"))
                ->detect(image, 0.02)
                .marking_points.size(),
            1u);
  EXPECT_THROW(makeSlotDetector(YAML::Node())->detect(cv::Mat(), 0.02), std::invalid_argument);
  EXPECT_THROW(makeSlotDetector(YAML::Node())->detect(image, 0.0), std::invalid_argument);
}

// --- drawn scenes --------------------------------------------------------------------------

constexpr int kSize = 576;
constexpr double kMpp = 11.32 / kSize;

// Concrete-like ground: grey with low-frequency shading and pixel noise.
cv::Mat groundImage(std::uint64_t seed) {
  cv::Mat low(9, 9, CV_32F);
  cv::RNG rng(seed);
  rng.fill(low, cv::RNG::UNIFORM, 70, 120);
  cv::resize(low, low, cv::Size(kSize, kSize), 0, 0, cv::INTER_CUBIC);
  cv::Mat noise(kSize, kSize, CV_32F);
  rng.fill(noise, cv::RNG::NORMAL, 0, 6);
  cv::Mat gray;
  cv::Mat(low + noise).convertTo(gray, CV_8U);
  cv::Mat bgr;
  cv::cvtColor(gray, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

void paint(cv::Mat& img, const Eigen::Vector2d& a, const Eigen::Vector2d& b, double width_m) {
  // Sub-pixel endpoints (shift 4) so that the true corners are not rounded.
  const int s = 16;
  cv::line(img, cv::Point(int(a.x() * s), int(a.y() * s)),
           cv::Point(int(b.x() * s), int(b.y() * s)), cv::Scalar(205, 210, 210),
           std::max(1, int(std::lround(width_m / kMpp))), cv::LINE_AA, 4);
}

struct Scene {
  cv::Mat image;
  SlotGroundTruth truth;
  std::vector<Eigen::Vector2d> into;  // per slot, the direction into it
};

// A row of `count` slots: entrance line through `origin` along `along` with separators
// leaving it in direction `into` every `spacing_m`; `depth_m` long.
void drawRow(Scene& scene, const Eigen::Vector2d& origin, const Eigen::Vector2d& along,
             const Eigen::Vector2d& into, double spacing_m, double depth_m, int count) {
  const double line_w = 0.15, px = 1.0 / kMpp;
  paint(scene.image, origin - 0.6 * px * along, origin + (count * spacing_m + 0.6) * px * along,
        line_w);
  std::vector<Eigen::Vector2d> corners;
  for (int k = 0; k <= count; ++k) {
    const Eigen::Vector2d c = origin + k * spacing_m * px * along;
    paint(scene.image, c, c + depth_m * px * into, line_w);
    corners.push_back(c);
    scene.truth.marking_points_px.push_back(c);
  }
  for (int k = 0; k < count; ++k) {
    scene.truth.slot_entrances_px.push_back({corners[k], corners[k + 1]});
    scene.into.push_back(into);
  }
}

// A parked car seen from above and stretched by IPM: strong texture, not paint-like.
void drawCar(cv::Mat& img, const std::vector<cv::Point>& footprint, std::uint64_t seed) {
  // Body panels, windows and their edges: patches of strongly different shades.
  cv::Mat texture(img.size(), CV_8UC3, cv::Scalar::all(40));
  cv::RNG rng(seed);
  for (int k = 0; k < 6000; ++k) {
    const cv::Point corner(rng.uniform(0, img.cols), rng.uniform(0, img.rows));
    const cv::Point size(rng.uniform(3, 15), rng.uniform(3, 15));
    cv::rectangle(texture, corner, corner + size, cv::Scalar::all(rng.uniform(0, 140)), cv::FILLED);
  }
  cv::Mat mask = cv::Mat::zeros(img.size(), CV_8U);
  cv::fillConvexPoly(mask, footprint, cv::Scalar(255));
  texture.copyTo(img, mask);
}

// A drawn scene blurred like a BEV image (the IPM's interpolation softens the paint edges).
cv::Mat blurredLikeBev(const cv::Mat& image, double sigma_px = 0.8) {
  cv::Mat blurred;
  cv::GaussianBlur(image, blurred, cv::Size(0, 0), sigma_px);
  return blurred;
}

SlotDetectionResult detectScene(const Scene& scene) {
  return ClassicalSlotDetector().detect(blurredLikeBev(scene.image), kMpp);
}

// Marking points the detector reports within the matching tolerance of `at`.
int pointsDetectedNear(const cv::Mat& image, const ClassicalSlotDetectorOptions& options,
                       const Eigen::Vector2d& at) {
  int n = 0;
  for (const MarkingPoint& p : ClassicalSlotDetector(options).detect(image, kMpp).marking_points)
    n += (p.position_px - at).norm() < pointTolerancePx(kSize);
  return n;
}

// A painted line is a ridge (ground on both sides); the border of a bright area (a kerb, a
// sunlit patch) passes the top-hat on its bright side but is an edge, and must not become
// a marking line. Without the ridge test it does: the test can fail.
TEST(MarkingLines, RidgeTestKeepsPaintAndRejectsOneSidedEdges) {
  cv::Mat image = groundImage(11);
  const double px = 1.0 / kMpp;
  paint(image, {100, 150}, {100 + 3.0 * px, 150}, 0.15);
  // A kerb-like bright strip 0.25 m wide: the dark ground above it, a lighter surface below
  // it (brighter than the ground, a little darker than the strip). The median makes the
  // strip stand out against the lighter surface, so it passes the top-hat threshold.
  cv::rectangle(image, cv::Rect(80, 400, 420, 13), cv::Scalar::all(205), cv::FILLED);
  cv::rectangle(image, cv::Rect(80, 413, 420, 120), cv::Scalar::all(178), cv::FILLED);
  image = blurredLikeBev(image);
  MarkingLineOptions options;
  const MarkingImages stages = extractMarkingImages(image, kMpp, options);
  auto linesNear = [&](double y, const MarkingLineOptions& o) {
    int count = 0;
    for (const MarkingLineSegment& s : extractMarkingLines(stages, kMpp, o))
      if (std::abs(0.5 * (s.p0.y() + s.p1.y()) - y) < 12 && std::abs(s.p1.x() - s.p0.x()) > 40)
        ++count;
    return count;
  };
  EXPECT_GE(linesNear(150, options), 1);
  for (const MarkingLineSegment& s : extractMarkingLines(stages, kMpp, options))
    if (std::abs(0.5 * (s.p0.y() + s.p1.y()) - 150) < 12) {
      EXPECT_GT(s.flank_balance, 0.9);
    }
  EXPECT_EQ(linesNear(406, options), 0);
  MarkingLineOptions no_ridge_test = options;
  no_ridge_test.min_flank_balance = 0.0;
  EXPECT_GE(linesNear(406, no_ridge_test), 1) << "the edge should pass without the ridge test";
}

// Hysteresis on the paint mask (lines.weak_contrast_factor, off by default): a line that
// fades keeps its faint part where it is connected to the bright part; a faint patch on its
// own stays out.
TEST(MarkingLines, HysteresisKeepsFadedPaintConnectedToPaint) {
  cv::Mat image(kSize, kSize, CV_8UC3, cv::Scalar::all(90));
  cv::line(image, cv::Point(100, 200), cv::Point(300, 200), cv::Scalar::all(200), 8);
  cv::line(image, cv::Point(300, 200), cv::Point(400, 200), cv::Scalar::all(101), 8);  // faded
  cv::line(image, cv::Point(100, 400), cv::Point(300, 400), cv::Scalar::all(101), 8);  // alone
  MarkingLineOptions options;
  auto painted = [&](const MarkingLineOptions& o, int x, int y) {
    return extractMarkingImages(image, kMpp, o).mask.at<uchar>(y, x) != 0;
  };
  EXPECT_TRUE(painted(options, 200, 200));
  EXPECT_FALSE(painted(options, 350, 200)) << "the faded part is below the thresholds";
  options.weak_contrast_factor = 0.5;
  EXPECT_TRUE(painted(options, 350, 200));
  EXPECT_FALSE(painted(options, 200, 400)) << "faint paint not connected to paint";
}

// T marks with short stubs (the separators painted only 0.28 m into the slot): the stubs
// thin to skeletons shorter than the minimum segment; with min_stub_length_m (default
// 0.15 m) below it they are kept as stubs and pair with the long entrance line.
TEST(MarkingPoints, ShortStubsJoinLongLinesOnlyWhenEnabled) {
  Scene scene{groundImage(13), {}, {}};
  const double px = 1.0 / kMpp;
  const Eigen::Vector2d origin(90, 200), along(1, 0), into(0, 1);
  paint(scene.image, origin - 0.6 * px * along, origin + 5.6 * px * along, 0.15);
  for (int k = 0; k <= 2; ++k) {
    const Eigen::Vector2d c = origin + k * 2.5 * px * along;
    paint(scene.image, c, c + 0.28 * px * into, 0.15);
    scene.truth.marking_points_px.push_back(c);
  }
  const cv::Mat blurred = blurredLikeBev(scene.image);
  auto matched = [&](const ClassicalSlotDetectorOptions& options) {
    DetectionMetrics metrics;
    metrics.add(ClassicalSlotDetector(options).detect(blurred, kMpp), scene.truth,
                pointTolerancePx(kSize));
    return std::make_pair(metrics.matched_points, metrics.detected_points);
  };
  ClassicalSlotDetectorOptions no_stubs;
  no_stubs.lines.min_stub_length_m = no_stubs.lines.min_segment_length_m;
  EXPECT_LT(matched(no_stubs).first, 3);
  const auto [found, detected] = matched(ClassicalSlotDetectorOptions());  // stubs by default
  EXPECT_EQ(found, 3);
  EXPECT_EQ(detected, 3);
}

// The pairing rule itself, on given segments over a painted L: a stub makes a junction
// only with a non-stub at least min_stub_partner_length_m long, never with another stub.
TEST(MarkingPoints, StubsPairOnlyWithLongLines) {
  cv::Mat image = groundImage(17);
  const double px = 1.0 / kMpp;
  const Eigen::Vector2d corner(200, 300);
  paint(image, corner, corner + Eigen::Vector2d(1.5 * px, 0), 0.15);
  paint(image, corner, corner + Eigen::Vector2d(0, 0.6 * px), 0.15);
  image = blurredLikeBev(image);
  const ClassicalSlotDetectorOptions options;
  const MarkingImages images = extractMarkingImages(image, kMpp, options.lines);
  auto segment = [&](const Eigen::Vector2d& end, double length_m, bool stub) {
    MarkingLineSegment s;
    s.p0 = corner;
    s.p1 = corner + length_m * px * (end - corner).normalized();
    s.width_px = 0.15 * px;
    s.relative_contrast = 1.0;
    s.coverage = 1.0;
    s.flank_balance = 1.0;
    s.is_stub = stub;
    return s;
  };
  const Eigen::Vector2d right = corner + Eigen::Vector2d(1, 0),
                        down = corner + Eigen::Vector2d(0, 1);
  auto pointsAtCorner = [&](const MarkingLineSegment& a, const MarkingLineSegment& b,
                            double min_partner_m =
                                MarkingPointOptions().min_stub_partner_length_m) {
    MarkingPointOptions point_options = options.points;
    point_options.min_stub_partner_length_m = min_partner_m;
    int n = 0;
    for (const MarkingPoint& p : findMarkingPoints({a, b}, images, kMpp, point_options))
      n += (p.position_px - corner).norm() < 10.0;
    return n;
  };
  EXPECT_EQ(pointsAtCorner(segment(right, 1.5, false), segment(down, 0.6, false)), 1);
  EXPECT_EQ(pointsAtCorner(segment(right, 1.5, false), segment(down, 0.2, true)), 1);
  EXPECT_EQ(pointsAtCorner(segment(right, 0.6, false), segment(down, 0.2, true)), 0)
      << "partner shorter than min_stub_partner_length_m";
  // Even when the length bound would accept it, a stub is no partner for a stub.
  EXPECT_EQ(pointsAtCorner(segment(right, 0.2, false), segment(down, 0.2, true), 0.1), 1);
  EXPECT_EQ(pointsAtCorner(segment(right, 0.2, true), segment(down, 0.2, true), 0.1), 0)
      << "two stubs";
}

// Compact T marks (a 0.9 m bar and a 0.6 m stem instead of full lines, as in the
// simulator's marked rows) have no long branch; the paint-run check on all three branches
// gives them full length confidence. The same strokes as an L (two branches) stay below the
// threshold: the check needs three.
TEST(MarkingPoints, CompactTMarksCountWithoutALongBranch) {
  Scene scene{groundImage(19), {}, {}};
  const double px = 1.0 / kMpp;
  const Eigen::Vector2d t_mark(150, 200), l_mark(400, 380);
  const Eigen::Vector2d along(1, 0), into(0, 1);
  paint(scene.image, t_mark - 0.45 * px * along, t_mark + 0.45 * px * along, 0.15);
  paint(scene.image, t_mark, t_mark + 0.6 * px * into, 0.15);
  paint(scene.image, l_mark, l_mark + 0.45 * px * along, 0.15);
  paint(scene.image, l_mark, l_mark + 0.6 * px * into, 0.15);
  scene.truth.marking_points_px.push_back(t_mark);
  const cv::Mat blurred = blurredLikeBev(scene.image);
  const ClassicalSlotDetectorOptions defaults;
  EXPECT_EQ(pointsDetectedNear(blurred, defaults, t_mark), 1);
  EXPECT_EQ(pointsDetectedNear(blurred, defaults, l_mark), 0) << "a short L is not a compact T";
  ClassicalSlotDetectorOptions no_compact;
  no_compact.points.compact_min_branch_m = 0.0;
  EXPECT_EQ(pointsDetectedNear(blurred, no_compact, t_mark), 0)
      << "without the check the T should be too weak";
}

// Thick, short stems at 45 deg (compact Y marks far from the cameras: a 1 m bar, a 0.6 m
// stem, 0.2 m wide and blurred): thinning turns the stem into a spur that is too short or
// points the wrong way, so the junction is missed or lands off the corner. The stem search
// (lines.min_stem_length_m) finds the stem on the paint beside the bar.
TEST(MarkingLines, StemSearchRecoversThickShortStems) {
  Scene scene{groundImage(31), {}, {}};
  const double px = 1.0 / kMpp;
  const Eigen::Vector2d along(0, 1), stem_dir = Eigen::Vector2d(1, -1).normalized();
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector2d c(120.0 + 150.0 * k, 150.0 + 120.0 * k);
    paint(scene.image, c - 0.5 * px * along, c + 0.5 * px * along, 0.2);
    paint(scene.image, c, c + 0.6 * px * stem_dir, 0.2);
    scene.truth.marking_points_px.push_back(c);
  }
  const cv::Mat blurred = blurredLikeBev(scene.image, 2.0);
  auto matched = [&](const ClassicalSlotDetectorOptions& options) {
    DetectionMetrics metrics;
    metrics.add(ClassicalSlotDetector(options).detect(blurred, kMpp), scene.truth,
                pointTolerancePx(kSize));
    return std::make_pair(metrics.matched_points, metrics.detected_points);
  };
  const auto [found, detected] = matched(ClassicalSlotDetectorOptions());
  EXPECT_EQ(found, 3);
  EXPECT_EQ(detected, 3);
  ClassicalSlotDetectorOptions no_stem_search;
  no_stem_search.lines.min_stem_length_m = 0.0;
  EXPECT_LT(matched(no_stem_search).first, 3) << "the skeleton alone should miss a stem";
}

// An L corner whose two lines stop 0.45 m short of it (given segments, as the mask would
// give them for paint that fades at the corner): beyond max_gap_m (0.35 m), the corner is
// accepted only when the gaps are faint paint, brighter than the ground on both flanks.
TEST(MarkingPoints, FaintGapsAtCornersAreBridged) {
  const double px = 1.0 / kMpp;
  const Eigen::Vector2d corner(200, 300), right(1, 0), down(0, 1);
  auto segment = [&](const Eigen::Vector2d& dir) {
    MarkingLineSegment s;
    s.p0 = corner + 0.45 * px * dir;
    s.p1 = corner + 2.0 * px * dir;
    s.width_px = 0.15 * px;
    s.relative_contrast = 1.0;
    s.coverage = 1.0;
    s.flank_balance = 1.0;
    return s;
  };
  auto pointsAtCorner = [&](bool faint_gap, double max_bridged_gap_m) {
    cv::Mat image = groundImage(37);
    for (const Eigen::Vector2d& dir : {right, down}) {
      paint(image, corner + 0.45 * px * dir, corner + 2.0 * px * dir, 0.15);
      if (faint_gap) {
        const Eigen::Vector2d a = corner, b = corner + 0.45 * px * dir;
        cv::line(image, cv::Point(a.x(), a.y()), cv::Point(b.x(), b.y()), cv::Scalar::all(150),
                 static_cast<int>(std::lround(0.15 * px)));
      }
    }
    image = blurredLikeBev(image);
    const ClassicalSlotDetectorOptions options;
    MarkingPointOptions point_options = options.points;
    point_options.max_bridged_gap_m = max_bridged_gap_m;
    const MarkingImages images = extractMarkingImages(image, kMpp, options.lines);
    int n = 0;
    for (const MarkingPoint& p :
         findMarkingPoints({segment(right), segment(down)}, images, kMpp, point_options))
      n += (p.position_px - corner).norm() < pointTolerancePx(kSize);
    return n;
  };
  const double bridged = MarkingPointOptions().max_bridged_gap_m;
  EXPECT_EQ(pointsAtCorner(true, bridged), 1);
  EXPECT_EQ(pointsAtCorner(false, bridged), 0) << "bare ground in the gaps";
  EXPECT_EQ(pointsAtCorner(true, 0.0), 0) << "without bridging the gaps are too long";
}

// A junction next to the image border has a branch cut by it: not reported within
// points.border_margin_m (0.4 m), reported without the margin.
TEST(MarkingPoints, NoJunctionsAtTheImageBorder) {
  Scene scene{groundImage(41), {}, {}};
  const double px = 1.0 / kMpp;
  const Eigen::Vector2d inside(250, 250), at_border(250, 18);
  for (const Eigen::Vector2d& c : {inside, at_border}) {
    paint(scene.image, c - 1.5 * px * Eigen::Vector2d(1, 0), c + 1.5 * px * Eigen::Vector2d(1, 0),
          0.15);
    paint(scene.image, c, c + 2.0 * px * Eigen::Vector2d(0, 1), 0.15);
  }
  const cv::Mat blurred = blurredLikeBev(scene.image);
  const ClassicalSlotDetectorOptions defaults;
  EXPECT_EQ(pointsDetectedNear(blurred, defaults, inside), 1);
  EXPECT_EQ(pointsDetectedNear(blurred, defaults, at_border), 0);
  ClassicalSlotDetectorOptions no_margin;
  no_margin.points.border_margin_m = 0.0;
  EXPECT_EQ(pointsDetectedNear(blurred, no_margin, at_border), 1)
      << "the border T should be found without it";
}

// Two rows facing each other across a 6 m aisle: their entrance points pair at a parallel
// slot's width, with the entrance lines as "side lines" to the same side. Those go on far
// beyond a parallel slot's depth, which parallel_max_side_m rejects.
TEST(ClassicalSlotDetector, NoParallelSlotAcrossAnAisle) {
  Scene scene{groundImage(23), {}, {}};
  const double px = 1.0 / kMpp;
  drawRow(scene, {40, 130}, {1, 0}, {0, -1}, 2.5, 2.5, 3);
  drawRow(scene, {40, 130 + 6.0 * px}, {1, 0}, {0, 1}, 2.5, 2.5, 3);
  const cv::Mat blurred = blurredLikeBev(scene.image);
  auto slotsAcross = [&](const ClassicalSlotDetectorOptions& options) {
    int n = 0;
    for (const SlotDetection& s : ClassicalSlotDetector(options).detect(blurred, kMpp).slots)
      n += std::abs(s.corners_px[1].y() - s.corners_px[0].y()) > 3.0 * px;
    return n;
  };
  EXPECT_EQ(slotsAcross(ClassicalSlotDetectorOptions()), 0);
  ClassicalSlotDetectorOptions unbounded;
  unbounded.slots.parallel_max_side_m = 100.0;
  EXPECT_GE(slotsAcross(unbounded), 1) << "the scene should produce the cross-aisle pair";
  DetectionMetrics m;
  m.add(ClassicalSlotDetector().detect(blurred, kMpp), scene.truth, pointTolerancePx(kSize));
  EXPECT_EQ(m.matched_slots, 6) << m.report();
}

// Slot inference on given points: two junctions 2.5 m apart whose separating lines both go
// down pair into a slot only when both have a branch along the entrance (the bar of a T,
// the arm of an L); a junction of a separator with a line at 50 deg to the entrance (a kerb,
// a car edge) is no entrance corner.
TEST(SlotInference, EntrancePointsNeedABranchAlongTheEntrance) {
  const double px = 1.0 / kMpp;
  const MarkingImages images =
      extractMarkingImages(groundImage(29), kMpp, ClassicalSlotDetectorOptions().lines);
  auto point = [&](const Eigen::Vector2d& at, const std::vector<Eigen::Vector2d>& branches) {
    MarkingPoint p;
    p.position_px = at;
    for (const Eigen::Vector2d& d : branches) {
      p.branch_directions.push_back(d.normalized());
      p.branch_lengths_px.push_back(1.5 * px);
    }
    p.confidence = 0.9;
    return p;
  };
  const Eigen::Vector2d left(150, 200), right = left + Eigen::Vector2d(2.5 * px, 0);
  const Eigen::Vector2d down(0, 1), along(1, 0), slanted(std::cos(0.87), std::sin(0.87));
  const SlotInferenceOptions options;
  const MarkingPoint t_left = point(left, {down, along, -along});
  const MarkingPoint t_right = point(right, {down, along, -along});
  const MarkingPoint kerb_right = point(right, {down, -slanted});
  EXPECT_EQ(inferSlots({t_left, t_right}, images, kMpp, options).size(), 1u);
  EXPECT_EQ(inferSlots({t_left, kerb_right}, images, kMpp, options).size(), 0u);
  SlotInferenceOptions unchecked = options;
  unchecked.entrance_branch_tolerance_deg = 0.0;
  EXPECT_EQ(inferSlots({t_left, kerb_right}, images, kMpp, unchecked).size(), 1u)
      << "without the check the pair should make a slot";
}

// Slot rows: the last separator of a row is faint paint (10 grey levels over the ground, under
// the paint mask's thresholds), so the junction stage misses it. One slot width beyond the
// detected row the entrance line goes on and a faint separator leaves it: completed, a T.
// At the other end the entrance line goes on too but no separator leaves it: nothing there.
TEST(SlotRows, MissingJunctionOfARowIsCompleted) {
  Scene scene{groundImage(43), {}, {}};
  const double px = 1.0 / kMpp, spacing = 2.3;
  const Eigen::Vector2d origin(160, 200), along(1, 0), into(0, 1);
  drawRow(scene, origin, along, into, spacing, 3.0, 2);
  const Eigen::Vector2d faint_corner = origin + 3 * spacing * px * along;
  const Eigen::Vector2d bare_end = origin - spacing * px * along;
  paint(scene.image, bare_end, faint_corner + 0.6 * px * along, 0.15);
  cv::Mat faint = cv::Mat::zeros(scene.image.size(), scene.image.type());
  cv::line(faint, cv::Point(faint_corner.x(), faint_corner.y()),
           cv::Point(faint_corner.x(), faint_corner.y() + 3.0 * px), cv::Scalar::all(10),
           static_cast<int>(std::lround(0.15 * px)));
  scene.image += faint;
  scene.truth.marking_points_px.push_back(faint_corner);
  scene.truth.slot_entrances_px.push_back({origin + 2 * spacing * px * along, faint_corner});
  const cv::Mat blurred = blurredLikeBev(scene.image);

  const ClassicalSlotDetectorOptions defaults;
  const SlotDetectionResult result = ClassicalSlotDetector(defaults).detect(blurred, kMpp);
  DetectionMetrics m;
  m.add(result, scene.truth, pointTolerancePx(kSize));
  EXPECT_EQ(m.matched_points, 4) << m.report();
  EXPECT_EQ(m.detected_points, 4) << m.report();
  EXPECT_EQ(m.matched_slots, 3) << m.report();
  for (const MarkingPoint& p : result.marking_points)
    if ((p.position_px - faint_corner).norm() < pointTolerancePx(kSize)) {
      EXPECT_EQ(p.shape, MarkingPointShape::kT);
      EXPECT_LT((p.position_px - faint_corner).norm(), 2.0);
    }
  EXPECT_EQ(pointsDetectedNear(blurred, defaults, bare_end), 0);

  ClassicalSlotDetectorOptions without = defaults;
  without.slots.row_separator_m = 0.0;
  EXPECT_EQ(pointsDetectedNear(blurred, without, faint_corner), 0)
      << "the faint separator should be below the junction stage";
}

TEST(ClassicalSlotDetector, PerpendicularRowCornersTypesAndOccupancy) {
  Scene scene{groundImage(3), {}, {}};
  drawRow(scene, {60, 200}, {1, 0}, {0, 1}, 2.5, 5.0, 3);
  // A car in the middle slot (between x = 187 and 314 px), clear of the painted lines.
  drawCar(scene.image, {{200, 240}, {300, 240}, {300, 470}, {200, 470}}, 11);
  const SlotDetectionResult result = detectScene(scene);
  DetectionMetrics m;
  m.add(result, scene.truth, pointTolerancePx(kSize));
  EXPECT_GE(m.pointPrecision(), 0.95) << m.report();
  EXPECT_GE(m.pointRecall(), 0.99) << m.report();
  EXPECT_LT(m.meanPointErrorPx(), 1.0) << m.report();
  ASSERT_EQ(result.slots.size(), 3u) << m.report();
  EXPECT_EQ(m.matched_slots, 3);
  for (const SlotDetection& s : result.slots) {
    EXPECT_EQ(s.type, SlotType::kPerpendicular);
    EXPECT_NEAR((s.corners_px[1] - s.corners_px[0]).norm() * kMpp, 2.5, 0.05);
    // Depth from the separating lines, slot to the right of 0 -> 1 (clockwise on screen).
    EXPECT_GT((s.corners_px[3] - s.corners_px[0]).normalized().dot(Eigen::Vector2d(0, 1)), 0.99);
    EXPECT_GT((s.corners_px[1] - s.corners_px[0]).x() * (s.corners_px[3] - s.corners_px[0]).y(), 0);
    EXPECT_GE(s.confidence, 0.5);
    const bool middle = std::abs(s.centerPx().x() - 250.0) < 30.0;
    EXPECT_EQ(s.occupancy, middle ? SlotOccupancy::kOccupied : SlotOccupancy::kVacant)
        << "slot at x " << s.centerPx().x();
    // The far corners are 5 m away (inside the image here).
    EXPECT_TRUE(s.corner_visible[2] && s.corner_visible[3]);
  }
}

TEST(ClassicalSlotDetector, AngledAndParallelRows) {
  Scene scene{groundImage(5), {}, {}};
  // Angled row at the top (45 deg, 2.5 m wide slots => 3.54 m along the entrance) and a
  // parallel row at the bottom (6 m long, 2.5 m deep).
  const Eigen::Vector2d into_angled = Eigen::Vector2d(1, -1).normalized();
  drawRow(scene, {60, 300}, {1, 0}, into_angled, 2.5 / std::sin(M_PI / 4), 3.5, 2);
  drawRow(scene, {100, 420}, {1, 0}, {0, 1}, 6.0, 2.5, 1);
  const SlotDetectionResult result = detectScene(scene);
  DetectionMetrics m;
  m.add(result, scene.truth, pointTolerancePx(kSize));
  EXPECT_GE(m.pointPrecision(), 0.95) << m.report();
  EXPECT_GE(m.pointRecall(), 0.99) << m.report();
  EXPECT_EQ(m.matched_slots, 3) << m.report();
  int angled = 0, parallel = 0;
  for (const SlotDetection& s : result.slots) {
    angled += s.type == SlotType::kAngled;
    parallel += s.type == SlotType::kParallel;
    if (s.type == SlotType::kParallel) {
      EXPECT_NEAR((s.corners_px[3] - s.corners_px[0]).norm() * kMpp, 2.5, 1e-6);
    }
    if (s.type == SlotType::kAngled) {
      EXPECT_GT((s.corners_px[3] - s.corners_px[0]).normalized().dot(into_angled), 0.99);
    }
  }
  EXPECT_EQ(angled, 2);
  EXPECT_EQ(parallel, 1);
}

TEST(ClassicalSlotDetector, ThirdPointSuppressesLongPairs) {
  // Three collinear marking points 2.5 m apart: the outer pair (5 m) fits no prior once the
  // middle point is known; with parallel priors covering 5 m it would without suppression.
  Scene scene{groundImage(9), {}, {}};
  drawRow(scene, {80, 200}, {1, 0}, {0, 1}, 2.5, 5.0, 2);
  ClassicalSlotDetectorOptions options;
  options.slots.parallel_min_entrance_m = 4.0;
  const cv::Mat blurred = blurredLikeBev(scene.image);
  const auto result = ClassicalSlotDetector(options).detect(blurred, kMpp);
  ASSERT_EQ(result.marking_points.size(), 3u);
  EXPECT_EQ(result.slots.size(), 2u);
  for (const SlotDetection& s : result.slots) EXPECT_EQ(s.type, SlotType::kPerpendicular);
}

TEST(ClassicalSlotDetector, IsScaleInvariant) {
  // The same scene at twice the resolution (half the metres per pixel) gives the same
  // corners in metres.
  Scene scene{groundImage(7), {}, {}};
  drawRow(scene, {80, 200}, {1, 0}, {0, 1}, 2.5, 5.0, 2);
  cv::Mat big;
  cv::resize(scene.image, big, cv::Size(), 2.0, 2.0, cv::INTER_LINEAR);
  const auto small_result = detectScene(scene);
  const auto big_result = ClassicalSlotDetector().detect(big, kMpp / 2.0);
  ASSERT_EQ(small_result.marking_points.size(), 3u);
  ASSERT_EQ(big_result.marking_points.size(), 3u);
  for (const auto& p : small_result.marking_points) {
    double best = 1e9;
    for (const auto& q : big_result.marking_points)
      best = std::min(best, (q.position_px / 2.0 - p.position_px).norm());
    EXPECT_LT(best * kMpp, 0.03);
  }
}

// --- simulator -------------------------------------------------------------------------

// Declared in simulated_bev_frames.h (also scores the learned detector).

}  // namespace

DetectionMetrics simulatedBevFrameMetrics(const SlotDetector& detector, int* frames_out) {
  using namespace datasets;
  LotWorld world = makeLotLayout("lot1");
  populateLot(&world, LotOptions{}, 17, {});
  const CameraRig rig = datasets::defaultSurroundRigVehicleFrame();
  BevGeometryConfig bev_config;
  const BevGeometry bev(bev_config);
  const Eigen::AlignedBox2d footprint(Eigen::Vector2d(-1.0, -0.95), Eigen::Vector2d(3.9, 0.95));
  const BevRenderer renderer(world, rig, bev, footprint);
  DetectionMetrics metrics;
  int frames = 0;
  // Drive past slots of every row: the car 3.2 m in front of a slot entrance, along the row.
  for (size_t k = 0; k < world.slots.size() && frames < 12; k += 5) {
    const WorldSlot& slot = world.slots[k];
    const Eigen::Vector2d along = (slot.corners[1] - slot.corners[0]).normalized();
    const Eigen::Vector2d p = slot.entranceMid() - 3.2 * slot.inward() - 1.4 * along;
    Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
    T_w_b.translation() << p.x(), p.y(), 0.0;
    T_w_b.linear() = Eigen::AngleAxisd(std::atan2(along.y(), along.x()), Eigen::Vector3d::UnitZ())
                         .toRotationMatrix();
    const cv::Mat image = renderer.render(T_w_b, 100 + k);
    // Truth: the entrance corners of every slot that are inside the image and not hidden.
    SlotGroundTruth truth;
    const Eigen::Isometry3d T_b_w = T_w_b.inverse();
    auto toPixel = [&](const Eigen::Vector2d& xy_w) {
      const Eigen::Vector3d xyz_b = T_b_w * Eigen::Vector3d(xy_w.x(), xy_w.y(), 0.0);
      return bev.bodyToPixel(xyz_b.head<2>());
    };
    const double margin = 10.0;
    auto visible = [&](const Eigen::Vector2d& xy_w) {
      const Eigen::Vector2d uv = toPixel(xy_w);
      const Eigen::Vector3d xyz_b = T_b_w * Eigen::Vector3d(xy_w.x(), xy_w.y(), 0.0);
      return uv.x() > margin && uv.y() > margin && uv.x() < bev.width() - margin &&
             uv.y() < bev.height() - margin && !renderer.groundPointHidden(T_w_b, xyz_b.head<2>());
    };
    for (const WorldSlot& s : world.slots) {
      // A marking point is labelled when the junction is visible: its corner and its
      // separating line 0.2 m into the slot (a parked car often hides the line; the bare
      // entrance line left in view is no junction for anyone to see).
      auto junctionVisible = [&](int c) {
        const Eigen::Vector2d side = (s.corners[c == 0 ? 3 : 2] - s.corners[c]).normalized();
        return visible(s.corners[c]) && visible(s.corners[c] + 0.2 * side);
      };
      for (int c = 0; c < 2; ++c) {
        if (!junctionVisible(c)) continue;
        const Eigen::Vector2d uv = toPixel(s.corners[c]);
        bool duplicate = false;
        for (const auto& q : truth.marking_points_px) duplicate |= (q - uv).norm() < 3.0;
        if (!duplicate) truth.marking_points_px.push_back(uv);
      }
      if (junctionVisible(0) && junctionVisible(1))
        truth.slot_entrances_px.push_back({toPixel(s.corners[0]), toPixel(s.corners[1])});
    }
    if (truth.marking_points_px.empty()) continue;
    metrics.add(detector.detect(image, bev.metresPerPixel()), truth, pointTolerancePx(bev.width()));
    ++frames;
  }
  *frames_out = frames;
  return metrics;
}

namespace {

TEST(ClassicalSlotDetector, SimulatedBevFrames) {
  int frames = 0;
  const DetectionMetrics metrics = simulatedBevFrameMetrics(ClassicalSlotDetector(), &frames);
  ASSERT_GE(frames, 5);
  std::cout << "simulated BEV frames:\n" << metrics.report();
  EXPECT_GE(metrics.pointPrecision(), 0.95) << metrics.report();
  // Issue 5's targets on simulated frames (precision >= 0.95, recall >= 0.90) are met:
  // measured 1.000 / 0.955 (2026-12-16, session 5: 85 of 89 points; slots 0.792 / 0.891).
  // Session 4 without the slot-row completion: 1.000 / 0.944. With session 3's labels (every
  // unhidden corner, also those whose separating line is under a car: 95 points) recall was
  // 0.884; 0.758 before the compact-T check, the stem search and the gap bridging. Left:
  // marks cut by the image border or half hidden.
  EXPECT_GE(metrics.pointRecall(), 0.90) << metrics.report();
}

// --- real images ---------------------------------------------------------------------------

std::filesystem::path sharedDataDir() {
  if (const char* env = std::getenv("VIPS_SHARED_DATA")) return env;
  return VIPSODOM_SHARED_DATA_DIR;
}

TEST(ClassicalSlotDetector, RealPs2Sample) {
  const auto dir = sharedDataDir() / "ps2-sample";
  if (!std::filesystem::exists(dir / "annotations.txt"))
    GTEST_SKIP() << "PS2.0 sample not found at " << dir;
  const DetectionMetrics metrics = evaluateOnPs2Folder(ClassicalSlotDetector(), dir.string());
  std::cout << "PS2.0 sample (20 real images):\n" << metrics.report();
  // Measured with the defaults (2026-12-16, session 5): point precision 0.860, recall 0.755
  // (37 of 43 detections correct, 49 labelled); slots 0.905 / 0.679. Both of the issue's
  // targets (0.80 / 0.70) are asserted. Session 4, before the slot-row completion (which
  // finds the three separators half hidden next to the ego car in 20160725-3-*): 0.850 /
  // 0.694. The misses left are faint, blurred far-field lines and lines in shadow.
  EXPECT_GE(metrics.pointPrecision(), 0.80) << metrics.report();
  EXPECT_GE(metrics.pointRecall(), 0.70) << metrics.report();
  EXPECT_GE(metrics.slotPrecision(), 0.85) << metrics.report();
  EXPECT_GE(metrics.slotRecall(), 0.60) << metrics.report();
  EXPECT_LT(metrics.meanPointErrorPx(), 2.0) << metrics.report();
}

}  // namespace
}  // namespace vipsodom::perception
