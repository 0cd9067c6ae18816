// Camera models: projection of camera-frame points to pixels, unprojection of pixels to
// unit bearings, and the analytic Jacobian of the projection w.r.t. the 3-D point.
//
// Camera frame (ARCHITECTURE.md §3): z forward along the optical axis, x right, y down.
// Pixel coordinates follow OpenCV: (0, 0) is the centre of the top-left pixel, u to the
// right, v down.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <vector>

namespace vipsodom::perception {

using Matrix23d = Eigen::Matrix<double, 2, 3>;

class CameraModel {
 public:
  CameraModel(int width, int height);
  virtual ~CameraModel() = default;

  // Model name as used in calib.yaml ("kannala_brandt" or "pinhole_radtan").
  virtual std::string modelName() const = 0;
  int width() const { return width_; }
  int height() const { return height_; }

  // Projects the camera-frame point p_c to the pixel *uv. Returns false (and leaves *uv and
  // *J_uv_p unspecified) when the point lies outside the model's valid field of view (behind
  // the camera, on the optical centre, or beyond the largest incidence angle the model can
  // represent). A true result does not mean the pixel is inside the image: use isInImage().
  // J_uv_p, when not null, receives d(uv)/d(p_c).
  virtual bool project(const Eigen::Vector3d& p_c, Eigen::Vector2d* uv,
                       Matrix23d* J_uv_p = nullptr) const = 0;

  // Unit bearing (camera frame) of the ray through pixel uv; false when uv is outside the
  // region the model can invert (e.g. beyond the fisheye's largest incidence angle).
  virtual bool unproject(const Eigen::Vector2d& uv, Eigen::Vector3d* bearing_c) const = 0;

  // Largest angle between a valid ray and the optical axis, in radians.
  virtual double maxIncidenceAngle() const = 0;

  // Intrinsics (fx, fy, cx, cy) and distortion coefficients, in the calib.yaml order.
  virtual std::array<double, 4> intrinsics() const = 0;
  virtual std::vector<double> distortion() const = 0;

  virtual std::unique_ptr<CameraModel> clone() const = 0;

  // True when uv lies inside the image with at least `margin` pixels to every border.
  bool isInImage(const Eigen::Vector2d& uv, double margin = 0.0) const;

 private:
  int width_;
  int height_;
};

// Kannala–Brandt / equidistant fisheye with four coefficients, identical to cv::fisheye
// (without skew): for a point at incidence angle θ from the optical axis,
//   r(θ) = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸),
//   u = fx r cos φ + cx,  v = fy r sin φ + cy,  with φ the azimuth of (x, y).
// Unlike cv::fisheye (which uses atan(ρ/z)), θ = atan2(ρ, z), so rays beyond 90° (a 190°
// lens) are handled.
class KannalaBrandtCamera final : public CameraModel {
 public:
  // max_incidence_rad <= 0 selects the largest θ (≤ 179°) up to which r(θ) is strictly
  // increasing, i.e. the largest range where the model is invertible. A positive value is
  // clamped to that range.
  KannalaBrandtCamera(int width, int height, double fx, double fy, double cx, double cy,
                      const std::array<double, 4>& k, double max_incidence_rad = 0.0);

  std::string modelName() const override { return "kannala_brandt"; }
  bool project(const Eigen::Vector3d& p_c, Eigen::Vector2d* uv,
               Matrix23d* J_uv_p = nullptr) const override;
  bool unproject(const Eigen::Vector2d& uv, Eigen::Vector3d* bearing_c) const override;
  double maxIncidenceAngle() const override { return max_theta_; }
  std::array<double, 4> intrinsics() const override { return {fx_, fy_, cx_, cy_}; }
  std::vector<double> distortion() const override { return {k_[0], k_[1], k_[2], k_[3]}; }
  std::unique_ptr<CameraModel> clone() const override;

  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  const std::array<double, 4>& k() const { return k_; }

  // r(θ) and dr/dθ of the distortion polynomial (unitless, before fx/fy).
  double distortedRadius(double theta) const;
  double distortedRadiusDerivative(double theta) const;

 private:
  double fx_, fy_, cx_, cy_;
  std::array<double, 4> k_;
  double max_theta_;
  double max_radius_;  // r(max_theta_)
};

// Pinhole with radial-tangential distortion (k1, k2, p1, p2), identical to cv::projectPoints
// with a 4-element distortion vector. Only points with z > 0 are valid; additionally the
// normalized radius is limited to where the radial distortion is still invertible.
class PinholeRadtanCamera final : public CameraModel {
 public:
  // max_incidence_rad <= 0 selects the largest angle (< 89°) up to which the radial
  // distortion r(1 + k1 r² + k2 r⁴) is strictly increasing in r = tan(angle).
  PinholeRadtanCamera(int width, int height, double fx, double fy, double cx, double cy,
                      const std::array<double, 4>& k1_k2_p1_p2, double max_incidence_rad = 0.0);

  std::string modelName() const override { return "pinhole_radtan"; }
  bool project(const Eigen::Vector3d& p_c, Eigen::Vector2d* uv,
               Matrix23d* J_uv_p = nullptr) const override;
  bool unproject(const Eigen::Vector2d& uv, Eigen::Vector3d* bearing_c) const override;
  double maxIncidenceAngle() const override { return max_angle_; }
  std::array<double, 4> intrinsics() const override { return {fx_, fy_, cx_, cy_}; }
  std::vector<double> distortion() const override { return {d_[0], d_[1], d_[2], d_[3]}; }
  std::unique_ptr<CameraModel> clone() const override;

  // Distortion on the normalized image plane and its 2x2 Jacobian (when J is not null).
  Eigen::Vector2d distort(const Eigen::Vector2d& xy_n, Eigen::Matrix2d* J = nullptr) const;

 private:
  double fx_, fy_, cx_, cy_;
  std::array<double, 4> d_;  // k1, k2, p1, p2
  double max_angle_;
  double max_radius_;  // tan(max_angle_)
};

// Builds a model from its calib.yaml description. Throws std::invalid_argument naming the
// offending item (`context` is prefixed to messages, e.g. "calib.yaml: cameras[2]") when the
// model name is unknown or the vectors have the wrong size.
std::unique_ptr<CameraModel> makeCameraModel(const std::string& model, int width, int height,
                                             const std::vector<double>& intrinsics,
                                             const std::vector<double>& distortion,
                                             const std::string& context = "camera");

}  // namespace vipsodom::perception
