#include "vipsodom/perception/bev_stitcher.h"

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

namespace vipsodom::perception {
namespace {
constexpr double kPi = 3.14159265358979323846;
}

BevStitcher::BevStitcher(const CameraRig& rig, const BevGeometry& bev,
                         const BevStitcherOptions& options)
    : rig_(rig), bev_(bev), options_(options) {
  if (rig.empty()) throw std::invalid_argument("BevStitcher: the rig has no cameras");
  if (rig.size() >= kNoCamera) throw std::invalid_argument("BevStitcher: too many cameras");
  if (!(options.max_incidence_deg > 0.0 && options.max_incidence_deg < 180.0) ||
      !(options.blend_band_deg >= 0.0) || !(options.image_margin_px >= 0.0)) {
    throw std::invalid_argument(
        "BevStitcher: expected max_incidence_deg in (0, 180), blend_band_deg >= 0 and "
        "image_margin_px >= 0");
  }
  for (const auto& cam : rig.cameras()) T_c_b_.push_back(cam.T_b_c.inverse());

  const int W = bev.width(), H = bev.height();
  const std::size_t n = rig.size();
  const float kInvalid = std::numeric_limits<float>::infinity();
  std::vector<cv::Mat> theta(n), map_x(n), map_y(n);
  for (std::size_t i = 0; i < n; ++i) {
    theta[i] = cv::Mat(H, W, CV_32F, cv::Scalar(kInvalid));
    map_x[i] = cv::Mat(H, W, CV_32F, cv::Scalar(-1.0f));
    map_y[i] = cv::Mat(H, W, CV_32F, cv::Scalar(-1.0f));
  }
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const Eigen::Vector3d p_b = bev.pixelToGroundPoint(Eigen::Vector2d(u, v));
      if (options.masked_region_b && options.masked_region_b->contains(p_b.head<2>())) continue;
      for (std::size_t i = 0; i < n; ++i) {
        double th;
        Eigen::Vector2d uv;
        if (!look(i, p_b, &th, &uv)) continue;
        theta[i].at<float>(v, u) = static_cast<float>(th);
        map_x[i].at<float>(v, u) = static_cast<float>(uv.x());
        map_y[i].at<float>(v, u) = static_cast<float>(uv.y());
      }
    }
  }

  // Per-pixel best camera and (normalised) weights.
  camera_index_ = cv::Mat(H, W, CV_8U, cv::Scalar(kNoCamera));
  valid_mask_ = cv::Mat::zeros(H, W, CV_8U);
  std::vector<cv::Mat> weight(n);
  for (auto& w : weight) w = cv::Mat::zeros(H, W, CV_32F);
  const double band = options.blend_band_deg * kPi / 180.0;
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      float best = kInvalid;
      int best_i = -1;
      for (std::size_t i = 0; i < n; ++i) {
        const float th = theta[i].at<float>(v, u);
        if (th < best) {
          best = th;
          best_i = static_cast<int>(i);
        }
      }
      if (best_i < 0) continue;
      camera_index_.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(best_i);
      valid_mask_.at<std::uint8_t>(v, u) = 255;
      if (band <= 0.0) {
        weight[best_i].at<float>(v, u) = 1.0f;
        continue;
      }
      double sum = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        const double th = theta[i].at<float>(v, u);
        const double w = std::isfinite(th) ? std::max(0.0, 1.0 - (th - best) / band) : 0.0;
        weight[i].at<float>(v, u) = static_cast<float>(w);
        sum += w;
      }
      for (std::size_t i = 0; i < n; ++i) weight[i].at<float>(v, u) /= static_cast<float>(sum);
    }
  }

  tables_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    CameraTables& t = tables_[i];
    const cv::Mat used = weight[i] > 0.0f;
    t.roi = cv::boundingRect(used);
    if (t.roi.empty()) continue;
    t.mask = used(t.roi).clone();
    t.weight = weight[i](t.roi).clone();
    const cv::Mat mx = map_x[i](t.roi).clone(), my = map_y[i](t.roi).clone();
    if (options.fixed_point_maps) {
      cv::convertMaps(mx, my, t.map1, t.map2, CV_16SC2);
    } else {
      t.map1 = mx;
      t.map2 = my;
    }
  }
}

bool BevStitcher::look(std::size_t i, const Eigen::Vector3d& p_b, double* theta,
                       Eigen::Vector2d* uv) const {
  const Eigen::Vector3d p_c = T_c_b_[i] * p_b;
  *theta = std::atan2(p_c.head<2>().norm(), p_c.z());
  if (*theta > options_.max_incidence_deg * kPi / 180.0) return false;
  const CameraModel& model = *rig_.camera(i).model;
  return model.project(p_c, uv) && model.isInImage(*uv, options_.image_margin_px);
}

std::optional<Eigen::Vector2d> BevStitcher::sourcePixel(std::size_t camera_index,
                                                        const Eigen::Vector2d& uv_bev) const {
  if (camera_index >= rig_.size()) return std::nullopt;
  double theta;
  Eigen::Vector2d uv;
  if (!look(camera_index, bev_.pixelToGroundPoint(uv_bev), &theta, &uv)) return std::nullopt;
  return uv;
}

cv::Mat BevStitcher::cameraWeight(std::size_t camera_index) const {
  if (camera_index >= tables_.size()) {
    throw std::out_of_range("BevStitcher::cameraWeight: camera index out of range");
  }
  cv::Mat w = cv::Mat::zeros(bev_.height(), bev_.width(), CV_32F);
  const CameraTables& t = tables_[camera_index];
  if (!t.roi.empty()) t.weight.copyTo(w(t.roi));
  return w;
}

void BevStitcher::stitch(const std::vector<cv::Mat>& images, cv::Mat& bev_image) const {
  if (images.size() != rig_.size()) {
    throw std::invalid_argument("BevStitcher::stitch: expected " + std::to_string(rig_.size()) +
                                " images (one per rig camera), got " +
                                std::to_string(images.size()));
  }
  const int type = images.front().type();
  for (std::size_t i = 0; i < images.size(); ++i) {
    const CameraModel& model = *rig_.camera(i).model;
    if (images[i].cols != model.width() || images[i].rows != model.height() ||
        images[i].type() != type) {
      throw std::invalid_argument(
          "BevStitcher::stitch: image of camera '" + rig_.camera(i).name + "' is " +
          std::to_string(images[i].cols) + "x" + std::to_string(images[i].rows) + " (type " +
          std::to_string(images[i].type()) + "), expected " + std::to_string(model.width()) + "x" +
          std::to_string(model.height()) + " of the first image's type " + std::to_string(type));
    }
  }
  const int H = bev_.height(), W = bev_.width();
  cv::Mat patch;
  if (options_.blend_band_deg <= 0.0) {
    bev_image.create(H, W, type);
    bev_image.setTo(cv::Scalar::all(0));
    for (std::size_t i = 0; i < images.size(); ++i) {
      const CameraTables& t = tables_[i];
      if (t.roi.empty()) continue;
      cv::remap(images[i], patch, t.map1, t.map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
      patch.copyTo(bev_image(t.roi), t.mask);
    }
    return;
  }
  const int channels = CV_MAT_CN(type);
  cv::Mat sum = cv::Mat::zeros(H, W, CV_32FC(channels));
  cv::Mat patch_f, weight_c;
  for (std::size_t i = 0; i < images.size(); ++i) {
    const CameraTables& t = tables_[i];
    if (t.roi.empty()) continue;
    cv::remap(images[i], patch, t.map1, t.map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    patch.convertTo(patch_f, CV_32F);
    if (channels == 1) {
      weight_c = t.weight;
    } else {
      cv::merge(std::vector<cv::Mat>(channels, t.weight), weight_c);
    }
    cv::Mat target = sum(t.roi);
    target += patch_f.mul(weight_c);
  }
  sum.convertTo(bev_image, type);
}

}  // namespace vipsodom::perception
