#include "vipsodom/perception/camera_model.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace vipsodom::perception {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;

// Largest x in (0, x_cap] such that derivative(t) > 0 for all t in [0, x]: coarse scan for
// the first non-positive sample, then bisection on the sign change.
template <typename Derivative>
double monotoneLimit(Derivative derivative, double x_cap) {
  constexpr int kSteps = 4000;
  const double step = x_cap / kSteps;
  for (int i = 1; i <= kSteps; ++i) {
    const double x = i * step;
    if (derivative(x) <= 0.0) {
      double lo = x - step, hi = x;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        (derivative(mid) > 0.0 ? lo : hi) = mid;
      }
      // Stay strictly inside the monotone range so that unprojection stays well posed.
      return lo * (1.0 - 1e-6);
    }
  }
  return x_cap;
}

void checkPositiveFocal(double fx, double fy, int width, int height, const char* model) {
  if (!(fx > 0.0) || !(fy > 0.0) || width <= 0 || height <= 0) {
    std::ostringstream msg;
    msg << model << ": expected positive focal lengths and image size, got fx=" << fx
        << " fy=" << fy << " width=" << width << " height=" << height;
    throw std::invalid_argument(msg.str());
  }
}

}  // namespace

CameraModel::CameraModel(int width, int height) : width_(width), height_(height) {}

bool CameraModel::isInImage(const Eigen::Vector2d& uv, double margin) const {
  return uv.x() >= margin && uv.y() >= margin && uv.x() <= width_ - 1 - margin &&
         uv.y() <= height_ - 1 - margin;
}

// ---------------------------------------------------------------------------------------
// Kannala–Brandt

KannalaBrandtCamera::KannalaBrandtCamera(int width, int height, double fx, double fy, double cx,
                                         double cy, const std::array<double, 4>& k,
                                         double max_incidence_rad)
    : CameraModel(width, height), fx_(fx), fy_(fy), cx_(cx), cy_(cy), k_(k) {
  checkPositiveFocal(fx, fy, width, height, "kannala_brandt");
  const double limit = monotoneLimit(
      [this](double theta) { return distortedRadiusDerivative(theta); }, 179.0 * kDegToRad);
  max_theta_ = max_incidence_rad > 0.0 ? std::min(max_incidence_rad, limit) : limit;
  max_radius_ = distortedRadius(max_theta_);
}

double KannalaBrandtCamera::distortedRadius(double theta) const {
  const double t2 = theta * theta;
  return theta * (1.0 + t2 * (k_[0] + t2 * (k_[1] + t2 * (k_[2] + t2 * k_[3]))));
}

double KannalaBrandtCamera::distortedRadiusDerivative(double theta) const {
  const double t2 = theta * theta;
  return 1.0 + t2 * (3.0 * k_[0] + t2 * (5.0 * k_[1] + t2 * (7.0 * k_[2] + t2 * 9.0 * k_[3])));
}

bool KannalaBrandtCamera::project(const Eigen::Vector3d& p_c, Eigen::Vector2d* uv,
                                  Matrix23d* J_uv_p) const {
  const double x = p_c.x(), y = p_c.y(), z = p_c.z();
  const double rho2 = x * x + y * y;
  const double rho = std::sqrt(rho2);
  const double norm2 = rho2 + z * z;
  if (!(norm2 > 0.0)) return false;
  const double theta = std::atan2(rho, z);
  if (theta > max_theta_) return false;

  // On the optical axis r(θ)/ρ → 1/z; the residual (k1 − 1/3)ρ²/z³ is below 1e-18 here.
  if (rho < 1e-9 * z) {
    const double inv_z = 1.0 / z;
    (*uv) << fx_ * x * inv_z + cx_, fy_ * y * inv_z + cy_;
    if (J_uv_p) {
      *J_uv_p << fx_ * inv_z, 0.0, -fx_ * x * inv_z * inv_z,  //
          0.0, fy_ * inv_z, -fy_ * y * inv_z * inv_z;
    }
    return true;
  }

  const double r = distortedRadius(theta);
  const double s = r / rho;  // pixel radius per unit of ρ (before the focal lengths)
  (*uv) << fx_ * s * x + cx_, fy_ * s * y + cy_;
  if (J_uv_p) {
    const double dr_dtheta = distortedRadiusDerivative(theta);
    const double dtheta_drho = z / norm2;  // θ = atan2(ρ, z)
    const double dtheta_dz = -rho / norm2;
    // s(ρ, z) = r(θ(ρ, z)) / ρ
    const double ds_drho = (dr_dtheta * dtheta_drho - s) / rho;
    const double ds_dz = dr_dtheta * dtheta_dz / rho;
    const Eigen::Vector3d ds_dp(ds_drho * x / rho, ds_drho * y / rho, ds_dz);
    J_uv_p->row(0) = fx_ * x * ds_dp.transpose();
    J_uv_p->row(1) = fy_ * y * ds_dp.transpose();
    (*J_uv_p)(0, 0) += fx_ * s;
    (*J_uv_p)(1, 1) += fy_ * s;
  }
  return true;
}

bool KannalaBrandtCamera::unproject(const Eigen::Vector2d& uv, Eigen::Vector3d* bearing_c) const {
  const double mx = (uv.x() - cx_) / fx_;
  const double my = (uv.y() - cy_) / fy_;
  const double rd = std::hypot(mx, my);
  if (!std::isfinite(rd) || rd > max_radius_ * (1.0 + 1e-12)) return false;
  if (rd < 1e-15) {
    *bearing_c = Eigen::Vector3d::UnitZ();
    return true;
  }
  // Safeguarded Newton on r(θ) = rd: r is strictly increasing on [0, max_theta_], so the
  // root is bracketed; a Newton step leaving the bracket is replaced by bisection.
  double lo = 0.0, hi = max_theta_;
  double theta = std::min(rd, max_theta_);
  for (int it = 0; it < 100; ++it) {
    const double f = distortedRadius(theta) - rd;
    if (f > 0.0) {
      hi = theta;
    } else {
      lo = theta;
    }
    const double step = f / distortedRadiusDerivative(theta);
    double next = theta - step;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    const bool converged = std::abs(next - theta) < 1e-15;
    theta = next;
    if (converged || hi - lo < 1e-15) break;
  }
  const double sin_theta = std::sin(theta);
  *bearing_c << sin_theta * mx / rd, sin_theta * my / rd, std::cos(theta);
  return true;
}

std::unique_ptr<CameraModel> KannalaBrandtCamera::clone() const {
  return std::make_unique<KannalaBrandtCamera>(*this);
}

// ---------------------------------------------------------------------------------------
// Pinhole + radial-tangential

PinholeRadtanCamera::PinholeRadtanCamera(int width, int height, double fx, double fy, double cx,
                                         double cy, const std::array<double, 4>& k1_k2_p1_p2,
                                         double max_incidence_rad)
    : CameraModel(width, height), fx_(fx), fy_(fy), cx_(cx), cy_(cy), d_(k1_k2_p1_p2) {
  checkPositiveFocal(fx, fy, width, height, "pinhole_radtan");
  const double k1 = d_[0], k2 = d_[1];
  // Radial map r ↦ r(1 + k1 r² + k2 r⁴) as a function of the incidence angle a = atan(r).
  const double limit = monotoneLimit(
      [k1, k2](double angle) {
        const double r2 = std::pow(std::tan(angle), 2);
        return 1.0 + 3.0 * k1 * r2 + 5.0 * k2 * r2 * r2;
      },
      89.0 * kDegToRad);
  max_angle_ = max_incidence_rad > 0.0 ? std::min(max_incidence_rad, limit) : limit;
  max_radius_ = std::tan(max_angle_);
}

Eigen::Vector2d PinholeRadtanCamera::distort(const Eigen::Vector2d& xy_n,
                                             Eigen::Matrix2d* J) const {
  const double k1 = d_[0], k2 = d_[1], p1 = d_[2], p2 = d_[3];
  const double x = xy_n.x(), y = xy_n.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + k2 * r2);
  const Eigen::Vector2d xy_d(x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                             y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y);
  if (J) {
    const double dradial_dr2x2 = 2.0 * k1 + 4.0 * k2 * r2;  // d(radial)/dx = this · x
    (*J)(0, 0) = radial + dradial_dr2x2 * x * x + 2.0 * p1 * y + 6.0 * p2 * x;
    (*J)(0, 1) = dradial_dr2x2 * x * y + 2.0 * p1 * x + 2.0 * p2 * y;
    (*J)(1, 0) = dradial_dr2x2 * x * y + 2.0 * p1 * x + 2.0 * p2 * y;
    (*J)(1, 1) = radial + dradial_dr2x2 * y * y + 6.0 * p1 * y + 2.0 * p2 * x;
  }
  return xy_d;
}

bool PinholeRadtanCamera::project(const Eigen::Vector3d& p_c, Eigen::Vector2d* uv,
                                  Matrix23d* J_uv_p) const {
  const double z = p_c.z();
  if (!(z > 0.0)) return false;
  const double inv_z = 1.0 / z;
  const Eigen::Vector2d xy_n(p_c.x() * inv_z, p_c.y() * inv_z);
  if (xy_n.norm() > max_radius_) return false;
  Eigen::Matrix2d J_d;
  const Eigen::Vector2d xy_d = distort(xy_n, J_uv_p ? &J_d : nullptr);
  (*uv) << fx_ * xy_d.x() + cx_, fy_ * xy_d.y() + cy_;
  if (J_uv_p) {
    Matrix23d J_n_p;
    J_n_p << inv_z, 0.0, -xy_n.x() * inv_z,  //
        0.0, inv_z, -xy_n.y() * inv_z;
    *J_uv_p = Eigen::Vector2d(fx_, fy_).asDiagonal() * J_d * J_n_p;
  }
  return true;
}

bool PinholeRadtanCamera::unproject(const Eigen::Vector2d& uv, Eigen::Vector3d* bearing_c) const {
  const Eigen::Vector2d target((uv.x() - cx_) / fx_, (uv.y() - cy_) / fy_);
  if (!target.allFinite()) return false;
  Eigen::Vector2d xy_n = target;
  bool converged = false;
  for (int it = 0; it < 50 && !converged; ++it) {
    Eigen::Matrix2d J;
    const Eigen::Vector2d err = distort(xy_n, &J) - target;
    if (err.norm() < 1e-14) {
      converged = true;
      break;
    }
    const Eigen::Vector2d step = J.partialPivLu().solve(err);
    if (!step.allFinite()) return false;
    xy_n -= step;
  }
  if (!converged) {
    converged = (distort(xy_n) - target).norm() < 1e-10;
  }
  if (!converged || xy_n.norm() > max_radius_) return false;
  *bearing_c = Eigen::Vector3d(xy_n.x(), xy_n.y(), 1.0).normalized();
  return true;
}

std::unique_ptr<CameraModel> PinholeRadtanCamera::clone() const {
  return std::make_unique<PinholeRadtanCamera>(*this);
}

// ---------------------------------------------------------------------------------------

std::unique_ptr<CameraModel> makeCameraModel(const std::string& model, int width, int height,
                                             const std::vector<double>& intrinsics,
                                             const std::vector<double>& distortion,
                                             const std::string& context) {
  auto expectSize = [&](const std::vector<double>& v, std::size_t n, const char* key) {
    if (v.size() != n) {
      std::ostringstream msg;
      msg << context << ": '" << key << "' of model '" << model << "' needs " << n
          << " values, got " << v.size();
      throw std::invalid_argument(msg.str());
    }
  };
  if (model != "kannala_brandt" && model != "pinhole_radtan") {
    throw std::invalid_argument(context + ": unknown camera 'model' '" + model +
                                "' (accepted: kannala_brandt, pinhole_radtan)");
  }
  expectSize(intrinsics, 4, "intrinsics");
  expectSize(distortion, 4, "distortion");
  const std::array<double, 4> d{distortion[0], distortion[1], distortion[2], distortion[3]};
  try {
    if (model == "kannala_brandt") {
      return std::make_unique<KannalaBrandtCamera>(width, height, intrinsics[0], intrinsics[1],
                                                   intrinsics[2], intrinsics[3], d);
    }
    return std::make_unique<PinholeRadtanCamera>(width, height, intrinsics[0], intrinsics[1],
                                                 intrinsics[2], intrinsics[3], d);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(context + ": " + e.what());
  }
}

}  // namespace vipsodom::perception
