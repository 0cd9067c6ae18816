// Camera images in the data model (issue 21): the dataset format's camK/NNNNNN.png, EuRoC
// folders as a Dataset (calibration, lazy images, pre-tracked per-frame feature files), and
// the errors for missing or unreadable images. The real-data tests use
// ../shared/data/euroc-v101-micro and ../shared/data/euroc-imu-april and skip without them.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "common/factor_testing.h"
#include "vipsodom/datasets/dataset_io.h"
#include "vipsodom/datasets/euroc.h"

namespace vipsodom::datasets {
namespace {

namespace fs = std::filesystem;

class CameraImagesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("vipsodom_test_camera_images_" +
             std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }

  static void write(const fs::path& path, const std::string& text) {
    fs::create_directories(path.parent_path());
    std::ofstream(path) << text;
  }
  // A minimal EuRoC folder: 3 IMU rows, cam0 with two indexed images (only the first
  // written unless `both_images`).
  fs::path tinyEuroc(bool both_images) {
    const fs::path mav0 = root_ / "seq" / "mav0";
    write(mav0 / "imu0" / "data.csv",
          "#t,wx,wy,wz,ax,ay,az\n1000000000,0,0,0,0,0,9.81\n1005000000,0,0,0,0,0,9.81\n"
          "1010000000,0,0,0,0,0,9.81\n");
    write(mav0 / "imu0" / "sensor.yaml",
          "%YAML:1.0\nT_BS:\n  cols: 4\n  rows: 4\n  data: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n"
          "rate_hz: 200\ngyroscope_noise_density: 1.0e-4\ngyroscope_random_walk: 2.0e-5\n"
          "accelerometer_noise_density: 2.0e-3\naccelerometer_random_walk: 3.0e-3\n");
    write(mav0 / "cam0" / "sensor.yaml",
          "%YAML:1.0\nT_BS:\n  cols: 4\n  rows: 4\n  data: [0,-1,0,0.1, 1,0,0,0.2, 0,0,1,0.3, "
          "0,0,0,1]\nrate_hz: 20\nresolution: [64, 48]\ncamera_model: pinhole\n"
          "intrinsics: [50, 50, 32, 24]\ndistortion_model: radial-tangential\n"
          "distortion_coefficients: [0, 0, 0, 0]\n");
    write(mav0 / "cam0" / "data.csv", "#t,filename\n1000000000,a.png\n1050000000,b.png\n");
    const cv::Mat image(48, 64, CV_8UC1, cv::Scalar(77));
    fs::create_directories(mav0 / "cam0" / "data");
    cv::imwrite((mav0 / "cam0" / "data" / "a.png").string(), image);
    if (both_images) cv::imwrite((mav0 / "cam0" / "data" / "b.png").string(), image);
    return root_ / "seq";
  }

  fs::path root_;
};

TEST_F(CameraImagesTest, EurocFolderBecomesADatasetWithLazyImages) {
  const fs::path seq = tinyEuroc(false);
  ASSERT_TRUE(isEurocSequence(seq.string()));
  const Dataset d = datasetFromEuroc(seq.string());
  ASSERT_EQ(d.calib.rig.size(), 1u);
  EXPECT_EQ(d.calib.rig.camera(0).model->modelName(), "pinhole_radtan");
  EXPECT_NEAR(d.calib.rig.camera(0).T_b_c.translation().y(), 0.2, 1e-12);
  EXPECT_NEAR(d.calib.rig.camera(0).T_b_c.linear()(1, 0), 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(d.calib.imu.gyro_noise_density, 1.0e-4);
  EXPECT_DOUBLE_EQ(d.calib.imu_rate_hz, 200.0);
  EXPECT_TRUE(d.wheel.empty());
  ASSERT_EQ(d.camera_frame_times.size(), 2u);
  ASSERT_TRUE(d.camera_image);
  const cv::Mat first = d.camera_image(0, 0);
  EXPECT_EQ(first.type(), CV_8UC1);
  EXPECT_EQ(first.at<unsigned char>(10, 10), 77);
  // b.png is listed but missing: the error names it.
  try {
    d.camera_image(0, 1);
    FAIL() << "missing image accepted";
  } catch (const DatasetFormatError& error) {
    EXPECT_NE(std::string(error.what()).find("b.png"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("missing"), std::string::npos) << error.what();
  }
  EXPECT_THROW(d.camera_image(0, 2), std::out_of_range);
}

TEST_F(CameraImagesTest, UnreadableImageAndBadSensorYamlNameTheFile) {
  const fs::path seq = tinyEuroc(true);
  write(seq / "mav0" / "cam0" / "data" / "b.png", "not a png");
  const Dataset d = datasetFromEuroc(seq.string());
  try {
    d.camera_image(0, 1);
    FAIL() << "corrupt image accepted";
  } catch (const DatasetFormatError& error) {
    EXPECT_NE(std::string(error.what()).find("b.png"), std::string::npos) << error.what();
  }
  write(seq / "mav0" / "cam0" / "sensor.yaml", "%YAML:1.0\ncamera_model: omni\n");
  try {
    datasetFromEuroc(seq.string());
    FAIL() << "bad sensor.yaml accepted";
  } catch (const DatasetFormatError& error) {
    EXPECT_NE(std::string(error.what()).find("cam0/sensor.yaml"), std::string::npos)
        << error.what();
  }
}

TEST_F(CameraImagesTest, DatasetFormatRoundTripsCameraImages) {
  const Dataset euroc = datasetFromEuroc(tinyEuroc(true).string());
  DatasetWriteOptions options;
  options.write_camera_images = true;
  const fs::path dir = root_ / "written";
  writeDataset(dir.string(), euroc, options);
  EXPECT_TRUE(fs::is_regular_file(dir / "cam0" / "000000.png"));
  EXPECT_TRUE(fs::is_regular_file(dir / "cam0" / "000001.png"));
  const Dataset read = readDataset(dir.string());
  ASSERT_TRUE(read.camera_image);
  EXPECT_EQ(cv::countNonZero(read.camera_image(0, 1) != euroc.camera_image(0, 1)), 0);
  fs::remove(dir / "cam0" / "000001.png");
  const Dataset broken = readDataset(dir.string());
  try {
    broken.camera_image(0, 1);
    FAIL() << "missing image accepted";
  } catch (const DatasetFormatError& error) {
    EXPECT_NE(std::string(error.what()).find("cam0/000001.png"), std::string::npos) << error.what();
  }
  // Without a cam0 folder there are no images at all.
  fs::remove_all(dir / "cam0");
  EXPECT_FALSE(readDataset(dir.string()).camera_image);
}

TEST(EurocRealData, MicroSequenceImagesAndCalibration) {
  VIPSODOM_REQUIRE_SHARED_DATA(path, "euroc-v101-micro");
  const Dataset d = datasetFromEuroc(path);
  // Figures from the folder's README (../shared/data/README.md) and cam0/sensor.yaml.
  ASSERT_EQ(d.camera_frame_times.size(), 95u);
  EXPECT_NEAR(d.camera_frame_times.back() - d.camera_frame_times.front(), 4.7, 0.05);
  ASSERT_EQ(d.calib.rig.size(), 1u);
  const auto intrinsics = d.calib.rig.camera(0).model->intrinsics();
  EXPECT_DOUBLE_EQ(intrinsics[0], 458.654);
  EXPECT_DOUBLE_EQ(intrinsics[3], 248.375);
  EXPECT_NEAR(d.calib.rig.camera(0).T_b_c.translation().x(), -0.0216401454975, 1e-12);
  EXPECT_NEAR(d.calib.imu.accel_noise_density, 2.0e-3, 1e-15);
  EXPECT_NEAR(d.imu.back().t - d.imu.front().t, 145.0, 1.0);
  EXPECT_FALSE(d.groundtruth.empty());
  ASSERT_TRUE(d.camera_image);
  for (std::size_t frame : {std::size_t{0}, std::size_t{94}}) {
    const cv::Mat image = d.camera_image(0, frame);
    EXPECT_EQ(image.cols, 752);
    EXPECT_EQ(image.rows, 480);
    EXPECT_EQ(image.type(), CV_8UC1);
  }
  EXPECT_TRUE(d.features.empty());
}

TEST(EurocRealData, AprilSequencePreTrackedCorners) {
  VIPSODOM_REQUIRE_SHARED_DATA(path, "euroc-imu-april");
  const Dataset d = datasetFromEuroc(path);
  // README: 1,439 feature frames at 20 Hz, median 140 corners, 14,374 IMU rows, 1,416 poses.
  ASSERT_EQ(d.camera_frame_times.size(), 1439u);
  EXPECT_EQ(d.imu.size(), 14374u);
  EXPECT_EQ(d.groundtruth.size(), 1416u);
  EXPECT_FALSE(d.camera_image);
  std::vector<int> per_frame;
  std::set<std::int64_t> ids;
  std::size_t index = 0;
  for (const double t : d.camera_frame_times) {
    int count = 0;
    std::set<std::int64_t> frame_ids;
    while (index < d.features.size() && d.features[index].t <= t + 1e-6) {
      EXPECT_TRUE(frame_ids.insert(d.features[index].feature_id).second) << "duplicate id";
      ids.insert(d.features[index].feature_id);
      ++count;
      ++index;
    }
    per_frame.push_back(count);
  }
  EXPECT_EQ(index, d.features.size());
  std::nth_element(per_frame.begin(), per_frame.begin() + per_frame.size() / 2, per_frame.end());
  EXPECT_EQ(per_frame[per_frame.size() / 2], 140);
  // A 6×6 grid of tags with 4 corners each: ids tag_id·4 + corner_idx in [0, 144).
  EXPECT_LE(*ids.rbegin(), 143);
  EXPECT_GE(*ids.begin(), 0);
}

}  // namespace
}  // namespace vipsodom::datasets
