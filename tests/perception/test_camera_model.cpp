#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <random>

#include "vipsodom/perception/camera_model.h"

namespace vipsodom::perception {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// The real front fisheye of ../shared/data/surround-rig/hw.prototxt (H190 lens).
KannalaBrandtCamera realFisheye() {
  return KannalaBrandtCamera(1920, 1080, 470.145721, 470.931427, 949.934387, 542.910217,
                             {0.0637737662, -0.0107594291, 0.00140405376, -0.000608808594});
}

PinholeRadtanCamera somePinhole() {
  return PinholeRadtanCamera(1280, 800, 640.5, 642.25, 633.1, 401.7, {-0.28, 0.071, 1.2e-3, -8e-4});
}

// Direction at incidence angle theta from the optical axis, azimuth phi, at distance depth.
Eigen::Vector3d ray(double theta, double phi, double depth) {
  return depth * Eigen::Vector3d(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                                 std::cos(theta));
}

Matrix23d numericalJacobian(const CameraModel& camera, const Eigen::Vector3d& p) {
  Matrix23d J;
  for (int i = 0; i < 3; ++i) {
    const double h = 1e-6 * std::max(1.0, p.norm());
    Eigen::Vector3d dp = Eigen::Vector3d::Zero();
    dp[i] = h;
    Eigen::Vector2d plus, minus;
    EXPECT_TRUE(camera.project(p + dp, &plus));
    EXPECT_TRUE(camera.project(p - dp, &minus));
    J.col(i) = (plus - minus) / (2.0 * h);
  }
  return J;
}

TEST(KannalaBrandtCamera, RoundTripAcrossFullFieldOfView) {
  const KannalaBrandtCamera camera = realFisheye();
  EXPECT_GT(camera.maxIncidenceAngle(), 95.0 * kDeg);  // H190: 190° total field of view
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> theta_dist(0.0, 95.0 * kDeg);
  std::uniform_real_distribution<double> phi_dist(-kPi, kPi);
  std::uniform_real_distribution<double> depth_dist(0.2, 30.0);
  double worst_bearing_error = 0.0;
  for (int i = 0; i < 5000; ++i) {
    const Eigen::Vector3d p = ray(theta_dist(rng), phi_dist(rng), depth_dist(rng));
    Eigen::Vector2d uv;
    ASSERT_TRUE(camera.project(p, &uv)) << p.transpose();
    Eigen::Vector3d f;
    ASSERT_TRUE(camera.unproject(uv, &f)) << uv.transpose();
    EXPECT_NEAR(f.norm(), 1.0, 1e-12);
    worst_bearing_error = std::max(worst_bearing_error, (f - p.normalized()).norm());
  }
  EXPECT_LT(worst_bearing_error, 1e-10);
  // Including the exact axis and the edge of the requested range.
  for (double theta : {0.0, 1e-12, 1e-6, 95.0 * kDeg}) {
    const Eigen::Vector3d p = ray(theta, 0.3, 2.0);
    Eigen::Vector2d uv;
    Eigen::Vector3d f;
    ASSERT_TRUE(camera.project(p, &uv));
    ASSERT_TRUE(camera.unproject(uv, &f));
    EXPECT_LT((f - p.normalized()).norm(), 1e-10) << "theta " << theta;
  }
}

TEST(KannalaBrandtCamera, PixelRoundTripOverTheImage) {
  const KannalaBrandtCamera camera = realFisheye();
  const double r_95 = camera.distortedRadius(95.0 * kDeg);
  const double r_max = camera.distortedRadius(camera.maxIncidenceAngle());
  int inverted = 0, rejected = 0;
  for (int v = 0; v < camera.height(); v += 37) {
    for (int u = 0; u < camera.width(); u += 41) {
      const double r = std::hypot((u - camera.cx()) / camera.fx(), (v - camera.cy()) / camera.fy());
      Eigen::Vector3d f;
      const bool ok = camera.unproject(Eigen::Vector2d(u, v), &f);
      // Inside the 190° image circle every pixel inverts; beyond the fold of r(θ) none does.
      if (r < r_95) {
        EXPECT_TRUE(ok) << u << " " << v;
      }
      if (r > r_max) {
        EXPECT_FALSE(ok) << u << " " << v;
      }
      if (!ok) {
        ++rejected;
        continue;
      }
      ++inverted;
      Eigen::Vector2d uv;
      ASSERT_TRUE(camera.project(f, &uv));
      EXPECT_NEAR(uv.x(), u, 1e-8);
      EXPECT_NEAR(uv.y(), v, 1e-8);
    }
  }
  EXPECT_GT(inverted, 1000);
  EXPECT_GT(rejected, 0);  // the image corners lie beyond the fold (~117°)
}

TEST(KannalaBrandtCamera, AgreesWithOpenCvFisheye) {
  // cv::fisheye uses θ = atan(ρ/z): only valid in front of the camera (z > 0).
  for (const KannalaBrandtCamera& camera :
       {realFisheye(), KannalaBrandtCamera(640, 480, 290.0, 285.5, 322.0, 238.0,
                                           {-0.013, 0.021, -0.0087, 0.0011})}) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> theta_dist(0.0, 88.0 * kDeg);
    std::uniform_real_distribution<double> phi_dist(-kPi, kPi);
    std::uniform_real_distribution<double> depth_dist(0.5, 20.0);
    std::vector<cv::Point3d> points;
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d p = ray(theta_dist(rng), phi_dist(rng), depth_dist(rng));
      points.emplace_back(p.x(), p.y(), p.z());
    }
    const auto in = camera.intrinsics();
    const cv::Matx33d K(in[0], 0, in[2], 0, in[1], in[3], 0, 0, 1);
    const auto k = camera.k();
    const cv::Vec4d D(k[0], k[1], k[2], k[3]);
    std::vector<cv::Point2d> expected;
    cv::fisheye::projectPoints(points, expected, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D);
    double worst = 0.0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(camera.project(Eigen::Vector3d(points[i].x, points[i].y, points[i].z), &uv));
      worst = std::max(worst, std::hypot(uv.x() - expected[i].x, uv.y() - expected[i].y));
    }
    EXPECT_LT(worst, 1e-6) << "largest difference to cv::fisheye::projectPoints [px]";
  }
}

TEST(KannalaBrandtCamera, AnalyticJacobianMatchesNumerical) {
  const KannalaBrandtCamera camera = realFisheye();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> theta_dist(0.0, 95.0 * kDeg);
  std::uniform_real_distribution<double> phi_dist(-kPi, kPi);
  std::uniform_real_distribution<double> depth_dist(0.3, 15.0);
  std::vector<Eigen::Vector3d> points = {ray(0.0, 0.0, 2.0), ray(1e-10, 1.0, 2.0),
                                         ray(90.0 * kDeg, 0.4, 1.0)};
  for (int i = 0; i < 300; ++i)
    points.push_back(ray(theta_dist(rng), phi_dist(rng), depth_dist(rng)));
  for (const Eigen::Vector3d& p : points) {
    Eigen::Vector2d uv;
    Matrix23d J;
    ASSERT_TRUE(camera.project(p, &uv, &J));
    const Matrix23d J_num = numericalJacobian(camera, p);
    EXPECT_LT((J - J_num).norm(), 1e-5 * std::max(1.0, J.norm()))
        << "p = " << p.transpose() << "\nJ=\n"
        << J << "\nJ_num=\n"
        << J_num;
  }
}

TEST(KannalaBrandtCamera, RejectsRaysOutsideTheFieldOfView) {
  const KannalaBrandtCamera camera(1920, 1080, 470.0, 470.0, 960.0, 540.0,
                                   {0.064, -0.011, 0.0014, -0.0006}, 97.0 * kDeg);
  EXPECT_NEAR(camera.maxIncidenceAngle(), 97.0 * kDeg, 1e-12);
  Eigen::Vector2d uv;
  EXPECT_TRUE(camera.project(ray(96.9 * kDeg, 0.2, 1.0), &uv));
  EXPECT_FALSE(camera.project(ray(97.1 * kDeg, 0.2, 1.0), &uv));
  EXPECT_FALSE(camera.project(Eigen::Vector3d(0.0, 0.0, -1.0), &uv));  // straight behind
  EXPECT_FALSE(camera.project(Eigen::Vector3d::Zero(), &uv));
  // A pixel beyond r(97°) cannot be unprojected.
  const double r_max = 470.0 * camera.distortedRadius(97.0 * kDeg);
  Eigen::Vector3d f;
  EXPECT_TRUE(camera.unproject(Eigen::Vector2d(960.0 + r_max - 0.5, 540.0), &f));
  EXPECT_FALSE(camera.unproject(Eigen::Vector2d(960.0 + r_max + 0.5, 540.0), &f));
}

TEST(KannalaBrandtCamera, AutomaticLimitIsWhereTheModelStopsBeingInvertible) {
  // With k1 = -0.1 (others 0), r'(θ) = 1 - 0.3 θ² vanishes at θ = sqrt(1/0.3).
  const KannalaBrandtCamera camera(640, 480, 300, 300, 320, 240, {-0.1, 0.0, 0.0, 0.0});
  EXPECT_NEAR(camera.maxIncidenceAngle(), std::sqrt(1.0 / 0.3), 1e-5);
  // Equidistant without distortion is monotone up to the 179° cap.
  const KannalaBrandtCamera ideal(640, 480, 300, 300, 320, 240, {0.0, 0.0, 0.0, 0.0});
  EXPECT_NEAR(ideal.maxIncidenceAngle(), 179.0 * kDeg, 1e-9);
}

TEST(PinholeRadtanCamera, AgreesWithOpenCvProjectPoints) {
  const PinholeRadtanCamera camera = somePinhole();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> theta_dist(0.0, 50.0 * kDeg);
  std::uniform_real_distribution<double> phi_dist(-kPi, kPi);
  std::uniform_real_distribution<double> depth_dist(0.5, 20.0);
  std::vector<cv::Point3d> points;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d p = ray(theta_dist(rng), phi_dist(rng), depth_dist(rng));
    points.emplace_back(p.x(), p.y(), p.z());
  }
  const auto in = camera.intrinsics();
  const auto d = camera.distortion();
  const cv::Matx33d K(in[0], 0, in[2], 0, in[1], in[3], 0, 0, 1);
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, d, expected);
  double worst = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(camera.project(Eigen::Vector3d(points[i].x, points[i].y, points[i].z), &uv));
    worst = std::max(worst, std::hypot(uv.x() - expected[i].x, uv.y() - expected[i].y));
  }
  EXPECT_LT(worst, 1e-6) << "largest difference to cv::projectPoints [px]";
}

TEST(PinholeRadtanCamera, RoundTripAndJacobian) {
  const PinholeRadtanCamera camera = somePinhole();
  // k2 > 0 and k1 < 0: radial map r(1 - 0.28 r² + 0.071 r⁴) is monotone everywhere, so the
  // limit is the 89° cap.
  EXPECT_NEAR(camera.maxIncidenceAngle(), 89.0 * kDeg, 1e-9);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> theta_dist(0.0, 55.0 * kDeg);
  std::uniform_real_distribution<double> phi_dist(-kPi, kPi);
  std::uniform_real_distribution<double> depth_dist(0.5, 20.0);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d p = ray(theta_dist(rng), phi_dist(rng), depth_dist(rng));
    Eigen::Vector2d uv;
    Matrix23d J;
    ASSERT_TRUE(camera.project(p, &uv, &J));
    Eigen::Vector3d f;
    ASSERT_TRUE(camera.unproject(uv, &f)) << uv.transpose();
    EXPECT_LT((f - p.normalized()).norm(), 1e-10);
    if (i < 300) {
      EXPECT_LT((J - numericalJacobian(camera, p)).norm(), 1e-5 * std::max(1.0, J.norm()));
    }
  }
  Eigen::Vector2d uv;
  EXPECT_FALSE(camera.project(Eigen::Vector3d(0.1, 0.2, -1.0), &uv));
  EXPECT_FALSE(camera.project(Eigen::Vector3d(0.1, 0.2, 0.0), &uv));
}

TEST(PinholeRadtanCamera, LimitWhereRadialDistortionFolds) {
  // r(1 + k1 r²) with k1 = -0.2 folds at r² = 1/0.6.
  const PinholeRadtanCamera camera(640, 480, 300, 300, 320, 240, {-0.2, 0.0, 0.0, 0.0});
  EXPECT_NEAR(std::tan(camera.maxIncidenceAngle()), std::sqrt(1.0 / 0.6), 1e-5);
  Eigen::Vector2d uv;
  EXPECT_FALSE(camera.project(Eigen::Vector3d(1.4, 0.0, 1.0), &uv));
  EXPECT_TRUE(camera.project(Eigen::Vector3d(1.2, 0.0, 1.0), &uv));
}

TEST(CameraModel, IsInImage) {
  const KannalaBrandtCamera camera = realFisheye();
  EXPECT_TRUE(camera.isInImage({0.0, 0.0}));
  EXPECT_TRUE(camera.isInImage({1919.0, 1079.0}));
  EXPECT_FALSE(camera.isInImage({1919.5, 500.0}));
  EXPECT_FALSE(camera.isInImage({-0.1, 500.0}));
  EXPECT_FALSE(camera.isInImage({5.0, 500.0}, 10.0));
}

TEST(CameraModel, FactoryBuildsModelsAndNamesBadInput) {
  auto kb = makeCameraModel("kannala_brandt", 640, 480, {300, 301, 320, 240}, {0.1, 0, 0, 0});
  EXPECT_EQ(kb->modelName(), "kannala_brandt");
  EXPECT_EQ(kb->intrinsics()[1], 301.0);
  auto pin = makeCameraModel("pinhole_radtan", 640, 480, {300, 301, 320, 240}, {0.1, 0, 0, 0});
  EXPECT_EQ(pin->modelName(), "pinhole_radtan");
  auto clone = pin->clone();
  EXPECT_EQ(clone->distortion()[0], 0.1);

  try {
    makeCameraModel("fov", 640, 480, {1, 1, 1, 1}, {0, 0, 0, 0}, "calib.yaml: cameras[1]");
    FAIL() << "unknown model accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("calib.yaml: cameras[1]"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("kannala_brandt"), std::string::npos);
  }
  try {
    makeCameraModel("kannala_brandt", 640, 480, {1, 1, 1, 1}, {0, 0, 0}, "cam0");
    FAIL() << "3 distortion values accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("distortion"), std::string::npos);
  }
  EXPECT_THROW(makeCameraModel("pinhole_radtan", 640, 480, {-1, 1, 1, 1}, {0, 0, 0, 0}),
               std::invalid_argument);
}

}  // namespace
}  // namespace vipsodom::perception
