// Deterministic synthetic inputs for the front-end tests and benchmark: a textured image and
// its views under known homographies, and 3-D point scenes seen by a camera.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "vipsodom/frontend/frontend.h"
#include "vipsodom/perception/camera_model.h"

namespace vipsodom::frontend::scenes {

// Smoothed random noise plus blurred rectangles and discs: corners everywhere, and smooth
// enough (σ ≥ 1 px) that bilinear warping does not alias, so KLT can be exact to < 0.1 px.
inline cv::Mat makeTexture(int width, int height, std::uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat noise(height, width, CV_32F);
  rng.fill(noise, cv::RNG::UNIFORM, 0.0, 1.0);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 2.5);
  cv::normalize(noise, noise, 40.0, 215.0, cv::NORM_MINMAX);
  const int shapes = width * height / 4000;
  for (int i = 0; i < shapes; ++i) {
    const cv::Point c(rng.uniform(0, width), rng.uniform(0, height));
    const double grey = rng.uniform(0.0, 255.0);
    if (i % 2 == 0) {
      const cv::Point d(rng.uniform(6, 30), rng.uniform(6, 30));
      cv::rectangle(noise, c - d, c + d, cv::Scalar(grey), cv::FILLED);
    } else {
      cv::circle(noise, c, rng.uniform(4, 20), cv::Scalar(grey), cv::FILLED);
    }
  }
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 1.2);
  cv::Mat out;
  noise.convertTo(out, CV_8U);
  return out;
}

inline Eigen::Vector2d applyHomography(const Eigen::Matrix3d& H, const Eigen::Vector2d& p) {
  return (H * p.homogeneous()).hnormalized();
}

inline cv::Mat toCv(const Eigen::Matrix3d& H) {
  cv::Mat m(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m.at<double>(r, c) = H(r, c);
  return m;
}

// View of `texture` through G (texture coordinates → frame coordinates).
inline cv::Mat renderView(const cv::Mat& texture, const Eigen::Matrix3d& G, cv::Size size) {
  cv::Mat frame;
  cv::warpPerspective(texture, frame, toCv(G), size, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return frame;
}

// G_k for frame k of a smooth camera motion over a texture larger than the frame by `margin`
// on every side: small rotation, zoom, shift and perspective per frame (a few px of motion).
inline Eigen::Matrix3d viewHomography(int k, double margin, cv::Size size) {
  const double a = 0.004 * k;  // rad
  const double s = 1.0 + 0.006 * k;
  Eigen::Matrix3d centre = Eigen::Matrix3d::Identity();
  centre(0, 2) = -0.5 * size.width;
  centre(1, 2) = -0.5 * size.height;
  Eigen::Matrix3d motion = Eigen::Matrix3d::Identity();
  motion.topLeftCorner<2, 2>() << s * std::cos(a), -s * std::sin(a), s * std::sin(a),
      s * std::cos(a);
  motion(0, 2) = 3.0 * k;
  motion(1, 2) = -2.0 * k;
  motion(2, 0) = 2e-6 * k;
  motion(2, 1) = -1.5e-6 * k;
  Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
  shift(0, 2) = -margin;
  shift(1, 2) = -margin;
  return centre.inverse() * motion * centre * shift;
}

inline double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
  return v[i];
}

inline perception::PinholeRadtanCamera pinhole(int width = 640, int height = 480,
                                               double f = 400.0) {
  return perception::PinholeRadtanCamera(width, height, f, f, 0.5 * (width - 1), 0.5 * (height - 1),
                                         {0.0, 0.0, 0.0, 0.0});
}

// Random points in front of a camera at the origin: incidence below max_angle_rad, depth
// along the ray in [near, far].
inline std::vector<Eigen::Vector3d> randomScene(int count, double max_angle_rad, double near,
                                                double far, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<Eigen::Vector3d> points;
  const double cos_max = std::cos(max_angle_rad);
  while (static_cast<int>(points.size()) < count) {
    // Uniform on the spherical cap.
    const double z = cos_max + (1.0 - cos_max) * u01(rng);
    const double phi = 2.0 * M_PI * u01(rng);
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const Eigen::Vector3d f(r * std::cos(phi), r * std::sin(phi), z);
    points.push_back(f * (near + (far - near) * u01(rng)));
  }
  return points;
}

}  // namespace vipsodom::frontend::scenes
