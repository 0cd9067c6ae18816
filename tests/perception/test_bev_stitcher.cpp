#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vipsodom/perception/bev_stitcher.h"

namespace vipsodom::perception {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string sharedDataDir() {
  if (const char* env = std::getenv("VIPS_SHARED_DATA")) return env;
  return VIPSODOM_SHARED_DATA_DIR;
}

std::filesystem::path outputDir() {
  const auto dir = std::filesystem::temp_directory_path() / "vipsodom_test_bev";
  std::filesystem::create_directories(dir);
  return dir;
}

// ---------------------------------------------------------------------------------------
// Synthetic rig shaped like the real one (hw.prototxt), independent of the data folder.

Eigen::Isometry3d lookingAt(const Eigen::Vector3d& position, double heading, double pitch_down) {
  const Eigen::Vector3d z(std::cos(pitch_down) * std::cos(heading),
                          std::cos(pitch_down) * std::sin(heading), -std::sin(pitch_down));
  const Eigen::Vector3d x(std::sin(heading), -std::cos(heading), 0.0);  // image right
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = position;
  return T;
}

CameraRig syntheticRig(double scale) {
  CameraRig rig;
  auto camera = [scale] {
    return std::make_shared<KannalaBrandtCamera>(
        static_cast<int>(1920 * scale), static_cast<int>(1080 * scale), 470.0 * scale,
        470.5 * scale, (955.0 + 0.5) * scale - 0.5, (540.0 + 0.5) * scale - 0.5,
        std::array<double, 4>{0.064, -0.0110, 0.0015, -0.0006});
  };
  const double deg = kPi / 180.0;
  rig.addCamera("front", camera(), lookingAt({3.9, 0.0, 0.5}, 0.0, 30 * deg));
  rig.addCamera("left", camera(), lookingAt({2.1, 1.0, 0.66}, 90 * deg, 23 * deg));
  rig.addCamera("rear", camera(), lookingAt({-0.94, 0.0, 0.66}, 180 * deg, 23 * deg));
  rig.addCamera("right", camera(), lookingAt({2.1, -1.0, 0.66}, -90 * deg, 20 * deg));
  return rig;
}

// A smooth ground texture: sensitive to geometric errors (gradient up to 700 levels/m, i.e.
// 7 grey levels per centimetre of misplacement) but hardly affected by interpolation.
float groundTexture(const Eigen::Vector2d& xy) {
  return static_cast<float>(128.0 + 100.0 * std::sin(2.0 * kPi * xy.x() / 1.3) *
                                        std::cos(2.0 * kPi * xy.y() / 0.9));
}

// Renders what each camera sees of the textured ground plane z = 0 (0 above the horizon).
std::vector<cv::Mat> renderGround(const CameraRig& rig) {
  std::vector<cv::Mat> images;
  for (const auto& cam : rig.cameras()) {
    cv::Mat image(cam.model->height(), cam.model->width(), CV_32F, cv::Scalar(0));
    for (int v = 0; v < image.rows; ++v) {
      for (int u = 0; u < image.cols; ++u) {
        Eigen::Vector3d f_c;
        if (!cam.model->unproject(Eigen::Vector2d(u, v), &f_c)) continue;
        const Eigen::Vector3d f_b = cam.T_b_c.linear() * f_c;
        if (f_b.z() > -1e-3) continue;
        const double s = -cam.T_b_c.translation().z() / f_b.z();
        image.at<float>(v, u) = groundTexture((cam.T_b_c.translation() + s * f_b).head<2>());
      }
    }
    images.push_back(image);
  }
  return images;
}

struct ErrorStats {
  double mean_abs = 0.0;
  double p99_abs = 0.0;
  int count = 0;
};

// Compared within `range_m` of the car's outline: further out, a 960x540 fisheye pixel
// covers decimetres of ground at grazing incidence and the texture aliases.
ErrorStats compareWithTexture(const cv::Mat& bev_image, const cv::Mat& valid,
                              const BevGeometry& bev, const Eigen::AlignedBox2d& car,
                              double range_m) {
  std::vector<double> errors;
  for (int v = 0; v < bev_image.rows; ++v) {
    for (int u = 0; u < bev_image.cols; ++u) {
      if (!valid.at<std::uint8_t>(v, u)) continue;
      const Eigen::Vector2d xy = bev.pixelToBody(Eigen::Vector2d(u, v));
      if (car.exteriorDistance(xy) > range_m) continue;
      const float expected = groundTexture(xy);
      errors.push_back(std::abs(bev_image.at<float>(v, u) - expected));
    }
  }
  ErrorStats stats;
  stats.count = static_cast<int>(errors.size());
  if (errors.empty()) return stats;
  stats.mean_abs = std::accumulate(errors.begin(), errors.end(), 0.0) / errors.size();
  std::nth_element(errors.begin(), errors.begin() + errors.size() * 99 / 100, errors.end());
  stats.p99_abs = errors[errors.size() * 99 / 100];
  return stats;
}

TEST(BevStitcher, SyntheticGroundTextureIsReproduced) {
  const CameraRig rig = syntheticRig(0.5);
  BevGeometryConfig config;
  config.center_b = Eigen::Vector2d(1.46, 0.0);
  const BevGeometry bev(config);
  BevStitcherOptions options;
  options.masked_region_b =
      Eigen::AlignedBox2d(Eigen::Vector2d(-0.94, -0.98), Eigen::Vector2d(3.87, 0.98));
  const std::vector<cv::Mat> images = renderGround(rig);
  for (double band : {0.0, 8.0}) {
    SCOPED_TRACE(band);
    options.blend_band_deg = band;
    const BevStitcher stitcher(rig, bev, options);
    cv::Mat bev_image;
    stitcher.stitch(images, bev_image);
    ASSERT_EQ(bev_image.type(), CV_32F);
    ASSERT_EQ(bev_image.size(), cv::Size(576, 576));
    // Everything around the car is seen, nothing under it.
    const double valid_fraction =
        cv::countNonZero(stitcher.validMask()) / static_cast<double>(576 * 576);
    const double footprint_fraction = (4.81 * 1.96) / (11.32 * 11.32);
    EXPECT_GT(valid_fraction, 1.0 - footprint_fraction - 0.02);
    EXPECT_LE(valid_fraction, 1.0 - footprint_fraction + 0.002);
    const Eigen::Vector2d under_car = bev.bodyToPixel({1.5, 0.0});
    EXPECT_EQ(stitcher.validMask().at<std::uint8_t>(static_cast<int>(under_car.y()),
                                                    static_cast<int>(under_car.x())),
              0);
    const ErrorStats stats =
        compareWithTexture(bev_image, stitcher.validMask(), bev, *options.masked_region_b, 2.5);
    std::cout << "[synthetic IPM, band " << band << " deg] mean |error| " << stats.mean_abs
              << " grey levels, 99th percentile " << stats.p99_abs << " over " << stats.count
              << " px within 2.5 m of the car\n";
    EXPECT_LT(stats.mean_abs, 0.5);
    EXPECT_LT(stats.p99_abs, 3.0);
    // Weights are a partition of unity on the valid area.
    cv::Mat weight_sum = cv::Mat::zeros(576, 576, CV_32F);
    for (std::size_t i = 0; i < rig.size(); ++i) weight_sum += stitcher.cameraWeight(i);
    double lo, hi;
    cv::minMaxLoc(weight_sum, &lo, &hi, nullptr, nullptr, stitcher.validMask());
    EXPECT_NEAR(lo, 1.0, 1e-5);
    EXPECT_NEAR(hi, 1.0, 1e-5);
  }
}

TEST(BevStitcher, ChoosesTheCameraFacingTheGroundPoint) {
  const CameraRig rig = syntheticRig(0.5);
  BevGeometryConfig config;
  config.center_b = Eigen::Vector2d(1.46, 0.0);
  const BevGeometry bev(config);
  const BevStitcher stitcher(rig, bev);
  auto cameraAt = [&](double x, double y) {
    const Eigen::Vector2d uv = bev.bodyToPixel({x, y});
    return stitcher.cameraIndexMap().at<std::uint8_t>(static_cast<int>(std::lround(uv.y())),
                                                      static_cast<int>(std::lround(uv.x())));
  };
  EXPECT_EQ(cameraAt(6.0, 0.0), 0);   // front
  EXPECT_EQ(cameraAt(2.0, 3.0), 1);   // left
  EXPECT_EQ(cameraAt(-3.0, 0.3), 2);  // rear
  EXPECT_EQ(cameraAt(2.0, -3.0), 3);  // right
  // sourcePixel agrees with the camera model.
  const Eigen::Vector2d uv_bev = bev.bodyToPixel({6.0, 0.5});
  const auto uv = stitcher.sourcePixel(0, uv_bev);
  ASSERT_TRUE(uv);
  Eigen::Vector2d expected;
  ASSERT_TRUE(rig.camera(0).model->project(
      rig.camera(0).T_b_c.inverse() * bev.pixelToGroundPoint(uv_bev), &expected));
  EXPECT_LT((*uv - expected).norm(), 1e-9);
  EXPECT_FALSE(stitcher.sourcePixel(0, bev.bodyToPixel({-3.0, 0.0})));  // behind the front
  // Wrong input is reported with the camera's name.
  std::vector<cv::Mat> images(4, cv::Mat(540, 960, CV_8UC3, cv::Scalar::all(0)));
  images[2] = cv::Mat(1080, 1920, CV_8UC3);
  try {
    cv::Mat out;
    stitcher.stitch(images, out);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'rear'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(
      {
        cv::Mat out;
        stitcher.stitch({images[0]}, out);
      },
      std::invalid_argument);
}

// ---------------------------------------------------------------------------------------
// Real calibration-room images: geometric quality of the IPM, measured on the floor
// checkerboards and white rectangles.

struct EdgeFit {
  Eigen::Vector2d point, direction;  // line in crop pixels
  double rms_px = 0.0;               // RMS distance of inlier edge points to the line
  double inlier_fraction = 0.0;
  int samples = 0;
};

// Bilinear sample of a CV_32F image.
double sample(const cv::Mat& img, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= img.cols || y0 + 1 >= img.rows) return NAN;
  const double ax = x - x0, ay = y - y0;
  return (1 - ay) * ((1 - ax) * img.at<float>(y0, x0) + ax * img.at<float>(y0, x0 + 1)) +
         ay * ((1 - ax) * img.at<float>(y0 + 1, x0) + ax * img.at<float>(y0 + 1, x0 + 1));
}

// Total-least-squares line through points with iterative rejection of points further than
// max(3 robust sigmas, 1 px) (light reflections touching the edge).
EdgeFit fitLineRobust(const std::vector<Eigen::Vector2d>& points) {
  EdgeFit fit;
  fit.samples = static_cast<int>(points.size());
  std::vector<bool> inlier(points.size(), true);
  for (int round = 0; round < 5; ++round) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    int n = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (inlier[i]) {
        mean += points[i];
        ++n;
      }
    }
    if (n < 2) return fit;
    mean /= n;
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (inlier[i]) cov += (points[i] - mean) * (points[i] - mean).transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    fit.point = mean;
    fit.direction = eig.eigenvectors().col(1);
    const Eigen::Vector2d normal = eig.eigenvectors().col(0);
    std::vector<double> abs_res;
    for (const auto& p : points) abs_res.push_back(std::abs(normal.dot(p - mean)));
    std::vector<double> sorted;
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (inlier[i]) sorted.push_back(abs_res[i]);
    }
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double threshold = std::max(3.0 * 1.4826 * sorted[sorted.size() / 2], 1.0);
    double sum2 = 0.0;
    int kept = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      inlier[i] = abs_res[i] <= threshold;
      if (inlier[i]) {
        sum2 += abs_res[i] * abs_res[i];
        ++kept;
      }
    }
    fit.rms_px = std::sqrt(sum2 / std::max(kept, 1));
    fit.inlier_fraction = static_cast<double>(kept) / points.size();
  }
  return fit;
}

// Edge points of one side of a bright quadrilateral: along the outward normal of the rough
// side, the position of the steepest bright → dark transition within [t_min, t_max] px,
// refined to sub-pixel by a parabola. Scan lines leaving the valid BEV area are skipped.
std::vector<Eigen::Vector2d> edgePoints(const cv::Mat& gray, const cv::Mat& valid,
                                        const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                        const Eigen::Vector2d& outward, double t_min,
                                        double t_max) {
  std::vector<Eigen::Vector2d> points;
  const double length = (b - a).norm();
  const Eigen::Vector2d along = (b - a) / length;
  constexpr double kStep = 0.5;
  for (double s = 0.1 * length; s <= 0.9 * length; s += 2.0) {
    const Eigen::Vector2d base = a + s * along;
    std::vector<double> profile;
    bool ok = true;
    for (double t = t_min - kStep; t <= t_max + kStep + 1e-9; t += kStep) {
      const Eigen::Vector2d p = base + t * outward;
      const int px = static_cast<int>(std::lround(p.x())),
                py = static_cast<int>(std::lround(p.y()));
      if (px < 0 || py < 0 || px >= valid.cols || py >= valid.rows ||
          !valid.at<std::uint8_t>(py, px)) {
        ok = false;
        break;
      }
      profile.push_back(sample(gray, p.x(), p.y()));
    }
    if (!ok || profile.size() < 5) continue;
    // The first strong bright → dark transition seen from the inside (a reflection touching
    // the object from outside must not win over the object's own edge).
    std::vector<double> deriv(profile.size(), 0.0);
    double strongest = 0.0;
    for (std::size_t i = 1; i + 1 < profile.size(); ++i) {
      deriv[i] = profile[i + 1] - profile[i - 1];
      strongest = std::min(strongest, deriv[i]);
    }
    int best = -1;
    for (std::size_t i = 2; i + 2 < profile.size(); ++i) {
      if (deriv[i] < 0.5 * strongest && deriv[i] <= deriv[i - 1] && deriv[i] <= deriv[i + 1]) {
        best = static_cast<int>(i);
        break;
      }
    }
    const double best_d = best >= 0 ? deriv[best] : 0.0;
    if (best < 2 || best + 2 >= static_cast<int>(profile.size())) continue;
    const double dm = profile[best] - profile[best - 2];
    const double d0 = best_d;
    const double dp = profile[best + 2] - profile[best];
    const double denom = dm - 2 * d0 + dp;
    const double offset = std::abs(denom) > 1e-12 ? 0.5 * (dm - dp) / denom : 0.0;
    const double t = t_min - kStep + (best + std::clamp(offset, -1.0, 1.0)) * kStep;
    points.push_back(base + t * outward);
  }
  return points;
}

struct ObjectMeasurement {
  bool complete = false;  // all four sides measured
  std::array<EdgeFit, 4> edges;
  std::array<Eigen::Vector2d, 4> corners_b;  // body frame, metres
  double side_long_m = 0.0, side_short_m = 0.0;
  std::vector<double> cell_side_m;  // boards only: side of each plain dark square
};

Eigen::Vector2d intersect(const EdgeFit& l1, const EdgeFit& l2) {
  Eigen::Matrix2d A;
  A << l1.direction, -l2.direction;
  const Eigen::Vector2d st = A.colPivHouseholderQr().solve(l2.point - l1.point);
  return l1.point + st[0] * l1.direction;
}

// Rough outline (4 corners, counter-clockwise in the image) from a rotated rectangle.
std::array<Eigen::Vector2d, 4> cornersOf(const cv::RotatedRect& rect) {
  cv::Point2f pts[4];
  rect.points(pts);
  std::array<Eigen::Vector2d, 4> out;
  for (int i = 0; i < 4; ++i) out[i] = Eigen::Vector2d(pts[i].x, pts[i].y);
  return out;
}

// Measures a white rectangle (is_board = false) or a checkerboard (true) near the centre of a
// BEV crop of geometry `bev` (fine resolution, object in the middle).
ObjectMeasurement measureObject(const cv::Mat& bgr, const cv::Mat& valid, const BevGeometry& bev,
                                bool is_board) {
  ObjectMeasurement m;
  cv::Mat gray, hsv;
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  gray.convertTo(gray, CV_32F);
  cv::GaussianBlur(gray, gray, cv::Size(0, 0), 1.0);
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  std::vector<cv::Mat> ch;
  cv::split(hsv, ch);
  const cv::Point centre(bgr.cols / 2, bgr.rows / 2);

  cv::RotatedRect rough;
  double t_min, t_max;
  if (is_board) {
    // Dark grey squares: low saturation (the floor is saturated green) and dark. Eroded by
    // 2 px and 4-connected, since the plain squares of a checkerboard touch at the corners.
    const cv::Mat dark = (ch[1] < 120) & (ch[2] < 140) & valid;
    cv::Mat eroded;
    cv::erode(dark, eroded, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5)));
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(eroded, labels, stats, centroids, 4);
    std::vector<cv::Point> cell_pixels;
    const double expected_cell_px = 0.085 / bev.metresPerPixel();
    for (int i = 1; i < n; ++i) {
      const int w = stats.at<int>(i, cv::CC_STAT_WIDTH) + 4;
      const int h = stats.at<int>(i, cv::CC_STAT_HEIGHT) + 4;
      if (w < 0.6 * expected_cell_px || h < 0.6 * expected_cell_px || w > 1.4 * expected_cell_px ||
          h > 1.4 * expected_cell_px || w > 1.3 * h || h > 1.3 * w) {
        continue;
      }
      const cv::Point2d c(centroids.at<double>(i, 0), centroids.at<double>(i, 1));
      if (std::hypot(c.x - centre.x, c.y - centre.y) > 0.45 / bev.metresPerPixel()) continue;
      std::vector<cv::Point> pix;
      cv::findNonZero(labels == i, pix);
      cell_pixels.insert(cell_pixels.end(), pix.begin(), pix.end());
      // Plain squares are solid; marker squares have white bits inside.
      const cv::RotatedRect r = cv::minAreaRect(pix);
      if (stats.at<int>(i, cv::CC_STAT_AREA) > 0.9 * r.size.area()) {
        m.cell_side_m.push_back((0.5 * (r.size.width + r.size.height) + 5.0) *
                                bev.metresPerPixel());
      }
    }
    if (cell_pixels.size() < 100) return m;
    rough = cv::minAreaRect(cell_pixels);
    // The board's white border lies outside the cell array: search up to 5 cm out.
    t_min = 1.0;
    t_max = 0.05 / bev.metresPerPixel();
  } else {
    // Opening (4 cm) breaks up the striped light reflections that touch some rectangles.
    cv::Mat bright = (ch[1] < 100) & (ch[2] > 140) & valid;
    cv::morphologyEx(bright, bright, cv::MORPH_OPEN,
                     cv::getStructuringElement(cv::MORPH_RECT, cv::Size(21, 21)));
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(bright, labels, stats, centroids, 8);
    int best = -1;
    double best_dist = 1e9;
    for (int i = 1; i < n; ++i) {
      if (stats.at<int>(i, cv::CC_STAT_AREA) < 2000) continue;
      const double d =
          std::hypot(centroids.at<double>(i, 0) - centre.x, centroids.at<double>(i, 1) - centre.y);
      if (d < best_dist) {
        best_dist = d;
        best = i;
      }
    }
    if (best < 0) return m;
    std::vector<cv::Point> pix;
    cv::findNonZero(labels == best, pix);
    rough = cv::minAreaRect(pix);
    t_min = -0.12 / bev.metresPerPixel();
    t_max = 0.03 / bev.metresPerPixel();
  }

  const auto c = cornersOf(rough);
  const Eigen::Vector2d mid = 0.25 * (c[0] + c[1] + c[2] + c[3]);
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d a = c[i], b = c[(i + 1) % 4];
    Eigen::Vector2d normal(-(b - a).y(), (b - a).x());
    normal.normalize();
    if (normal.dot(0.5 * (a + b) - mid) < 0) normal = -normal;
    const auto points = edgePoints(gray, valid, a, b, normal, t_min, t_max);
    if (points.size() < 20) return m;
    m.edges[i] = fitLineRobust(points);
    if (m.edges[i].inlier_fraction < 0.7) return m;
  }
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d corner_px = intersect(m.edges[(i + 3) % 4], m.edges[i]);
    m.corners_b[i] = bev.pixelToBody(corner_px);
  }
  const double s01 =
      (m.corners_b[1] - m.corners_b[0]).norm() + (m.corners_b[3] - m.corners_b[2]).norm();
  const double s12 =
      (m.corners_b[2] - m.corners_b[1]).norm() + (m.corners_b[0] - m.corners_b[3]).norm();
  m.side_long_m = 0.5 * std::max(s01, s12);
  m.side_short_m = 0.5 * std::min(s01, s12);
  m.complete = true;
  return m;
}

struct FloorObject {
  const char* name;
  Eigen::Vector2d xy_v;  // nominal centre, vehicle frame [m]
  bool is_board;
};

TEST(BevStitcher, RealCalibrationRoomBevIsMetric) {
  const std::string dir = sharedDataDir() + "/surround-rig/";
  if (!std::filesystem::exists(dir + "hw.prototxt")) {
    GTEST_SKIP() << "real rig data not found in " << dir;
  }
  const SurroundRigImport imported = importSurroundRigPrototxt(dir + "hw.prototxt");
  std::vector<cv::Mat> images;
  for (const auto& name : imported.rig.names()) {
    images.push_back(cv::imread(dir + name + "_fisheye_camera.jpg", cv::IMREAD_COLOR));
    ASSERT_FALSE(images.back().empty()) << name;
  }
  BevStitcherOptions options;
  options.masked_region_b = imported.footprint_b;

  // 1. The paper's BEV (576 px over 11.32 m), centred on the car (1.464 m ahead of the rear
  // axle, the vehicle frame's origin), written for inspection.
  BevGeometryConfig config;
  config.center_b = Eigen::Vector2d(1.464, 0.0);
  const BevGeometry bev(config);
  const BevStitcher stitcher(imported.rig, bev, options);
  cv::Mat bev_image;
  stitcher.stitch(images, bev_image);
  const auto png = outputDir() / "real_rig_bev.png";
  ASSERT_TRUE(cv::imwrite(png.string(), bev_image));
  std::cout << "[real IPM] BEV written to " << png << "\n";
  // Everything but the car body and the two small blind spots beside the side mirrors.
  EXPECT_GT(cv::countNonZero(stitcher.validMask()), 0.90 * 576 * 576);

  // 2. Measurements on fine crops (2 mm/px) around the floor targets, with the same rig
  // and stitcher; figures are converted back to pixels of the 576 px BEV.
  // (The rectangle at (3.61, 1.545) is left out: a light reflection on the floor lies along
  // its whole outer side, which this simple segmentation cannot separate.)
  const std::vector<FloorObject> objects = {
      {"front board", {4.31, 0.015}, true},        {"left board", {2.09, 1.505}, true},
      {"right board", {2.11, -1.475}, true},       {"rear board", {-1.47, -0.055}, true},
      {"rect front-left", {4.24, 1.07}, false},    {"rect front-right", {4.18, -1.025}, false},
      {"rect right-front", {3.49, -1.485}, false}, {"rect left-rear", {-0.27, 1.525}, false},
      {"rect right-rear", {-0.26, -1.505}, false}, {"rect rear-left", {-1.41, 1.095}, false},
      {"rect rear-right", {-1.40, -1.205}, false}};
  const double fine_mpp = 0.002;
  const double to_bev_px = fine_mpp / bev.metresPerPixel();
  double sum_sq = 0.0, worst_rms = 0.0;
  int n_edges = 0;
  struct BoardSize {
    std::string name;
    double long_side, short_side, square;
  };
  std::vector<BoardSize> boards;
  for (const FloorObject& object : objects) {
    BevGeometryConfig crop_config;
    crop_config.width_px = crop_config.height_px = 600;
    crop_config.extent_m = 600 * fine_mpp;
    crop_config.center_b = object.xy_v;
    const BevGeometry crop_bev(crop_config);
    const BevStitcher crop_stitcher(imported.rig, crop_bev, options);
    cv::Mat crop;
    crop_stitcher.stitch(images, crop);
    const ObjectMeasurement m =
        measureObject(crop, crop_stitcher.validMask(), crop_bev, object.is_board);
    EXPECT_TRUE(m.complete) << object.name;
    if (!m.complete) continue;
    std::cout << "[real IPM] " << object.name << ": " << m.side_long_m << " x " << m.side_short_m
              << " m, edge RMS (fine px)";
    for (const EdgeFit& e : m.edges) {
      std::cout << " " << e.rms_px << " (" << static_cast<int>(100 * e.inlier_fraction + 0.5)
                << "%)";
      sum_sq += e.rms_px * e.rms_px;
      worst_rms = std::max(worst_rms, e.rms_px);
      ++n_edges;
    }
    std::cout << "\n";
    // The same object in each single camera that sees it whole: seam consistency.
    for (std::size_t k = 0; k < imported.rig.size(); ++k) {
      CameraRig single;
      single.addCamera(imported.rig.camera(k).name, imported.rig.camera(k).model,
                       imported.rig.camera(k).T_b_c);
      const BevStitcher single_stitcher(single, crop_bev, options);
      cv::Mat single_crop;
      single_stitcher.stitch({images[k]}, single_crop);
      const ObjectMeasurement mk =
          measureObject(single_crop, single_stitcher.validMask(), crop_bev, object.is_board);
      if (!mk.complete) continue;
      double corner_offset = 0.0;
      for (int i = 0; i < 4; ++i) {
        corner_offset = std::max(corner_offset, (mk.corners_b[i] - m.corners_b[i]).norm());
      }
      std::cout << "[real IPM]   seen by " << single.camera(0).name << " alone: " << mk.side_long_m
                << " x " << mk.side_short_m << " m, corners within " << corner_offset
                << " m of the stitched BEV's\n";
    }
    if (object.is_board) {
      std::vector<double> sides = m.cell_side_m;
      ASSERT_GE(sides.size(), 8u) << object.name;
      std::nth_element(sides.begin(), sides.begin() + sides.size() / 2, sides.end());
      boards.push_back({object.name, m.side_long_m, m.side_short_m, sides[sides.size() / 2]});
      std::cout << "[real IPM]   median plain square " << boards.back().square << " m over "
                << m.cell_side_m.size() << " squares\n";
    }
  }
  ASSERT_GT(n_edges, 0);
  const double overall_rms = std::sqrt(sum_sq / n_edges);
  std::cout << "[real IPM] straightness over " << n_edges << " edges: RMS " << overall_rms
            << " px at 2 mm/px = " << overall_rms * to_bev_px << " px of the 576 px BEV; worst "
            << worst_rms << " px = " << worst_rms * to_bev_px << " BEV px\n";
  // Issue criterion: ≤ 2 BEV px RMS per edge. Measured (Release, this data): 44 edges, RMS
  // 0.70 px at 2 mm/px = 0.071 BEV px, worst edge 2.95 px = 0.30 BEV px.
  EXPECT_LT(worst_rms * to_bev_px, 2.0);
  EXPECT_LT(overall_rms * to_bev_px, 0.25);
  // Board sizes. The left, right and rear boards (left, right and rear cameras) agree; the
  // front board, seen only by the front camera, comes out about 11 % smaller, and so do the
  // two rectangles in front of the car. The floor layout is symmetric about the car, and
  // raising the front camera from the file's z = 0.501 m to 0.56-0.57 m makes the front
  // board measure 0.600-0.614 x 0.509-0.518 m like the others: the front camera's extrinsic
  // in hw.prototxt is inconsistent with the other three (a data property, not of the IPM,
  // whose remaining figures are sub-pixel). The test pins both facts. Measured: spread of the
  // three 2.3 % (long side), 1.5 % (short side), 4.2 % (median plain square); front / mean of
  // the three 0.893, 0.893, 0.914.
  ASSERT_EQ(boards.size(), 4u);
  auto spread = [&](double BoardSize::*field) {
    double lo = 1e9, hi = 0.0, sum = 0.0;
    for (std::size_t i = 1; i < 4; ++i) {
      lo = std::min(lo, boards[i].*field);
      hi = std::max(hi, boards[i].*field);
      sum += boards[i].*field;
    }
    return std::make_pair((hi - lo) / (sum / 3.0), (boards[0].*field) / (sum / 3.0));
  };
  for (auto [field, label] : {std::make_pair(&BoardSize::long_side, "long side"),
                              std::make_pair(&BoardSize::short_side, "short side"),
                              std::make_pair(&BoardSize::square, "plain square")}) {
    const auto [rel_spread, front_ratio] = spread(field);
    std::cout << "[real IPM] board " << label << ": left/right/rear spread (max-min)/mean "
              << rel_spread << ", front board / their mean " << front_ratio << "\n";
    EXPECT_LT(rel_spread, 0.05) << label;
    EXPECT_GT(front_ratio, 0.85) << label;
    EXPECT_LT(front_ratio, 0.95) << label;
  }
}

}  // namespace
}  // namespace vipsodom::perception
