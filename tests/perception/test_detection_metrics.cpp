// Detection metrics (PS2.0 rules) and the PS2.0 annotation reader.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "vipsodom/perception/detection_metrics.h"
#include "vipsodom/perception/ps2_labels.h"

namespace vipsodom::perception {
namespace {

MarkingPoint pointAt(double x, double y) {
  MarkingPoint p;
  p.position_px = {x, y};
  return p;
}

SlotDetection slotWithEntrance(Eigen::Vector2d a, Eigen::Vector2d b) {
  SlotDetection s;
  s.corners_px = {a, b, b + Eigen::Vector2d(0, 300), a + Eigen::Vector2d(0, 300)};
  return s;
}

TEST(DetectionMetrics, ToleranceScalesWithImageWidth) {
  EXPECT_DOUBLE_EQ(pointTolerancePx(600), 10.0);
  EXPECT_DOUBLE_EQ(pointTolerancePx(576), 9.6);
  EXPECT_DOUBLE_EQ(pointTolerancePx(1200), 20.0);
}

TEST(DetectionMetrics, PointsMatchOneToOneWithinTolerance) {
  SlotGroundTruth truth;
  truth.marking_points_px = {{100, 100}, {300, 100}, {500, 500}};
  SlotDetectionResult det;
  // Two detections near the first label (only one may count), one at 9 px from the second
  // (inside 10 px), one at 11 px from the third (outside), one far away.
  det.marking_points = {pointAt(101, 100), pointAt(103, 100), pointAt(300, 109), pointAt(511, 500),
                        pointAt(50, 550)};
  DetectionMetrics m;
  m.add(det, truth, pointTolerancePx(600));
  EXPECT_EQ(m.labelled_points, 3);
  EXPECT_EQ(m.detected_points, 5);
  EXPECT_EQ(m.matched_points, 2);
  EXPECT_DOUBLE_EQ(m.pointPrecision(), 2.0 / 5.0);
  EXPECT_DOUBLE_EQ(m.pointRecall(), 2.0 / 3.0);
  // The nearest detection wins the first label: errors 1 and 9.
  EXPECT_DOUBLE_EQ(m.meanPointErrorPx(), 5.0);
}

TEST(DetectionMetrics, SlotNeedsBothEntrancePointsInEitherOrder) {
  SlotGroundTruth truth;
  truth.slot_entrances_px = {{Eigen::Vector2d(100, 100), Eigen::Vector2d(250, 100)},
                             {Eigen::Vector2d(250, 100), Eigen::Vector2d(400, 100)}};
  SlotDetectionResult det;
  det.slots = {slotWithEntrance({252, 100}, {102, 100}),   // first slot, corners swapped
               slotWithEntrance({250, 100}, {420, 100})};  // second: one corner 20 px off
  DetectionMetrics m;
  m.add(det, truth, 10.0);
  EXPECT_EQ(m.matched_slots, 1);
  EXPECT_DOUBLE_EQ(m.slotPrecision(), 0.5);
  EXPECT_DOUBLE_EQ(m.slotRecall(), 0.5);
  EXPECT_DOUBLE_EQ(m.meanSlotCornerErrorPx(), 2.0);
  // Accumulates over images.
  m.add(det, truth, 25.0);
  EXPECT_EQ(m.images, 2);
  EXPECT_EQ(m.matched_slots, 3);
  EXPECT_NE(m.report().find("precision 0.750"), std::string::npos) << m.report();
}

TEST(DetectionMetrics, EmptyInputsGiveUnitRatios) {
  DetectionMetrics m;
  m.add({}, {}, 10.0);
  EXPECT_DOUBLE_EQ(m.pointPrecision(), 1.0);
  EXPECT_DOUBLE_EQ(m.slotRecall(), 1.0);
}

std::filesystem::path writeTemp(const std::string& name, const std::string& content) {
  const auto path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path) << content;
  return path;
}

TEST(Ps2Labels, PairsSlotBoxesWithTheirMarkingPoints) {
  // Same layout as the sample: points as 50x50 boxes, slot boxes 40 px beyond the points.
  const auto path = writeTemp("vipsodom_ps2_test.txt",
                              "a.jpg 215,32,265,82,0 201,363,251,413,0 210,202,260,252,0 "
                              "195,17,280,267,1 186,187,275,428,1\n"
                              "\n"
                              "b.jpg\n");
  const auto images = readPs2Annotations(path.string());
  ASSERT_EQ(images.size(), 2u);
  EXPECT_EQ(images[0].file_name, "a.jpg");
  ASSERT_EQ(images[0].truth.marking_points_px.size(), 3u);
  EXPECT_TRUE(images[0].truth.marking_points_px[0].isApprox(Eigen::Vector2d(240, 57)));
  ASSERT_EQ(images[0].truth.slot_entrances_px.size(), 2u);
  const auto& first = images[0].truth.slot_entrances_px[0];
  EXPECT_TRUE(first[0].isApprox(Eigen::Vector2d(240, 57)));
  EXPECT_TRUE(first[1].isApprox(Eigen::Vector2d(235, 227)));
  const auto& second = images[0].truth.slot_entrances_px[1];
  EXPECT_TRUE(second[0].isApprox(Eigen::Vector2d(226, 388)) ||
              second[1].isApprox(Eigen::Vector2d(226, 388)));
  EXPECT_EQ(images[0].slot_classes, (std::vector<int>{1, 1}));
  EXPECT_TRUE(images[1].truth.marking_points_px.empty());
}

TEST(Ps2Labels, MalformedInputNamesFileAndLine) {
  const auto path = writeTemp("vipsodom_ps2_bad.txt", "a.jpg 1,2,3,4,0\nb.jpg 1,2,3\n");
  try {
    readPs2Annotations(path.string());
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("vipsodom_ps2_bad.txt:2"), std::string::npos) << e.what();
  }
  const auto orphan = writeTemp("vipsodom_ps2_orphan.txt", "a.jpg 0,0,50,50,0 100,100,300,300,2\n");
  EXPECT_THROW(readPs2Annotations(orphan.string()), std::runtime_error);
  EXPECT_THROW(readPs2Annotations("/no/such/annotations.txt"), std::runtime_error);
}

std::filesystem::path sharedDataDir() {
  if (const char* env = std::getenv("VIPS_SHARED_DATA")) return env;
  return VIPSODOM_SHARED_DATA_DIR;
}

TEST(Ps2Labels, ReadsTheRealSample) {
  const auto path = sharedDataDir() / "ps2-sample" / "annotations.txt";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "PS2.0 sample not found at " << path;
  const auto images = readPs2Annotations(path.string());
  ASSERT_EQ(images.size(), 20u);
  size_t points = 0, slots = 0;
  for (const auto& image : images) {
    points += image.truth.marking_points_px.size();
    slots += image.truth.slot_entrances_px.size();
    // Every slot entrance is a pair of distinct labelled points 1.5-8 m (10 m image) apart.
    for (const auto& pair : image.truth.slot_entrances_px) {
      const double length = (pair[0] - pair[1]).norm();
      EXPECT_GT(length, 90.0) << image.file_name;
      EXPECT_LT(length, 480.0) << image.file_name;
    }
  }
  EXPECT_EQ(points, 49u);
  EXPECT_EQ(slots, 28u);
}

}  // namespace
}  // namespace vipsodom::perception
