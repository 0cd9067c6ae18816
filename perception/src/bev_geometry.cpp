#include "vipsodom/perception/bev_geometry.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>

namespace vipsodom::perception {

BevGeometry::BevGeometry(const BevGeometryConfig& config) : config_(config) {
  if (config.width_px <= 0 || config.height_px <= 0 || !(config.extent_m > 0.0) ||
      !config.center_b.allFinite() || !std::isfinite(config.ground_z_b)) {
    std::ostringstream msg;
    msg << "BevGeometry: expected positive width/height/extent_m and finite center_b and "
           "ground_z_b, got width="
        << config.width_px << " height=" << config.height_px << " extent_m=" << config.extent_m;
    throw std::invalid_argument(msg.str());
  }
  metres_per_pixel_ = config.extent_m / config.width_px;
}

BevGeometry BevGeometry::fromYaml(const YAML::Node& node, const std::string& context) {
  if (!node.IsMap()) throw std::invalid_argument(context + ": expected a map");
  static const std::set<std::string> kKeys = {
      "width", "height", "extent_m", "metres_per_pixel", "center_b", "ground_z_b"};
  for (const auto& item : node) {
    const std::string key = item.first.as<std::string>();
    if (!kKeys.count(key)) {
      throw std::invalid_argument(context + ": unknown key '" + key +
                                  "' (accepted: width, height, extent_m, metres_per_pixel, "
                                  "center_b, ground_z_b)");
    }
  }
  BevGeometryConfig config;
  try {
    if (node["width"]) config.width_px = node["width"].as<int>();
    config.height_px = node["height"] ? node["height"].as<int>() : config.width_px;
    if (node["extent_m"] && node["metres_per_pixel"]) {
      throw std::invalid_argument("give either 'extent_m' or 'metres_per_pixel', not both");
    }
    if (node["extent_m"]) config.extent_m = node["extent_m"].as<double>();
    if (node["metres_per_pixel"]) {
      config.extent_m = node["metres_per_pixel"].as<double>() * config.width_px;
    }
    if (node["center_b"]) {
      const auto c = node["center_b"].as<std::vector<double>>();
      if (c.size() != 2) throw std::invalid_argument("'center_b' needs 2 values [x, y]");
      config.center_b = Eigen::Vector2d(c[0], c[1]);
    }
    if (node["ground_z_b"]) config.ground_z_b = node["ground_z_b"].as<double>();
    return BevGeometry(config);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(context + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(context + ": " + e.what());
  }
}

Eigen::Vector2d BevGeometry::centerPixel() const {
  return Eigen::Vector2d(0.5 * (config_.width_px - 1), 0.5 * (config_.height_px - 1));
}

Eigen::Vector2d BevGeometry::bodyToPixel(const Eigen::Vector2d& xy_b) const {
  const Eigen::Vector2d d = xy_b - config_.center_b;
  return centerPixel() + Eigen::Vector2d(-d.y(), -d.x()) / metres_per_pixel_;
}

Eigen::Vector2d BevGeometry::pixelToBody(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d d = (uv - centerPixel()) * metres_per_pixel_;
  return config_.center_b + Eigen::Vector2d(-d.y(), -d.x());
}

Eigen::Vector3d BevGeometry::pixelToGroundPoint(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d xy_b = pixelToBody(uv);
  return Eigen::Vector3d(xy_b.x(), xy_b.y(), config_.ground_z_b);
}

Eigen::Matrix3d BevGeometry::bodyFromPixel() const {
  const double m = metres_per_pixel_;
  const Eigen::Vector2d c = centerPixel();
  Eigen::Matrix3d H;
  H << 0.0, -m, config_.center_b.x() + m * c.y(),  //
      -m, 0.0, config_.center_b.y() + m * c.x(),   //
      0.0, 0.0, 1.0;
  return H;
}

Eigen::Matrix3d BevGeometry::pixelFromBody() const {
  const double s = 1.0 / metres_per_pixel_;
  const Eigen::Vector2d c = centerPixel();
  Eigen::Matrix3d H;
  H << 0.0, -s, c.x() + s * config_.center_b.y(),  //
      -s, 0.0, c.y() + s * config_.center_b.x(),   //
      0.0, 0.0, 1.0;
  return H;
}

bool BevGeometry::contains(const Eigen::Vector2d& uv) const {
  return uv.x() >= -0.5 && uv.y() >= -0.5 && uv.x() < config_.width_px - 0.5 &&
         uv.y() < config_.height_px - 0.5;
}

}  // namespace vipsodom::perception
