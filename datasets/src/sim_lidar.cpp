#include "vipsodom/datasets/sim_lidar.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "ray_box.h"
#include "vipsodom/datasets/sim_random.h"

namespace vipsodom::datasets {

namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr int kAzimuthBins = 720;  // 0.5° bins of the per-scan box lookup

// Box in the form the ray test wants: world → box frame is a rotation about z by −yaw.
struct CastBox {
  Eigen::Vector2d center;
  double c = 1.0, s = 0.0;  // cos/sin of −yaw
  Eigen::Vector3d lo, hi;
  double radius = 0.0;  // of the footprint's circumscribed circle
  BoxKind kind = BoxKind::kWall;
};

int azimuthBin(double azimuth) {
  double a = std::fmod(azimuth, 2.0 * M_PI);
  if (a < 0.0) a += 2.0 * M_PI;
  return std::min(kAzimuthBins - 1, static_cast<int>(a / (2.0 * M_PI) * kAzimuthBins));
}

}  // namespace

std::vector<int> LidarSimConfig::firingOrder() const {
  std::vector<int> order;
  if (rings == 16 && vertical_min_deg == -15.0 && vertical_max_deg == 15.0) {
    // VLP-16 User Manual §9, laser ID 0..15 → elevation −15, 1, −13, 3, …, −1, 15 (degrees):
    // the ring of laser ID k (by elevation, 0 = −15°) is k/2 for even k and 8 + k/2 for odd k.
    for (int id = 0; id < 16; ++id) order.push_back(id % 2 == 0 ? id / 2 : 8 + id / 2);
    return order;
  }
  for (int r = 0; r < rings; ++r) order.push_back(r);
  return order;
}

double LidarSimConfig::elevationDeg(int ring) const {
  if (rings == 1) return vertical_min_deg;
  return vertical_min_deg + (vertical_max_deg - vertical_min_deg) * ring / (rings - 1);
}

void LidarSimConfig::validate(const std::string& context) const {
  auto fail = [&](const std::string& key, const std::string& what) {
    throw std::invalid_argument(context + ": lidar." + key + ": " + what);
  };
  if (rings < 1 || rings > 256) fail("rings", "expected 1..256");
  if (!(vertical_max_deg >= vertical_min_deg) || vertical_min_deg < -90.0 ||
      vertical_max_deg > 90.0)
    fail("vertical_max_deg", "expected -90 <= vertical_min_deg <= vertical_max_deg <= 90");
  if (!(scan_rate_hz > 0.0)) fail("scan_rate_hz", "expected > 0");
  if (!(azimuth_step_deg > 0.0 && azimuth_step_deg <= 10.0))
    fail("azimuth_step_deg", "expected 0 < step <= 10");
  if (!(firing_interval_s >= 0.0)) fail("firing_interval_s", "expected >= 0");
  if (!(max_range > min_range && min_range >= 0.0))
    fail("max_range", "expected 0 <= min_range < max_range");
  if (!(range_sigma >= 0.0)) fail("range_sigma", "expected >= 0");
  for (double p : {car_dropout_probability, surface_dropout_probability})
    if (!(p >= 0.0 && p <= 1.0))
      fail("car_dropout_probability", "expected probabilities in [0, 1]");
}

struct LidarSimulator::Impl {
  std::shared_ptr<const LotWorld> world;
  LidarSimConfig config;
  Eigen::Isometry3d T_b_l;
  PoseAt T_w_b;
  std::function<double(double)> floor_z_at;
  bool noise_free = false;
  std::vector<CastBox> boxes;
  std::vector<int> firing_order;
  std::vector<Eigen::Vector3d> ring_directions_at_zero_azimuth;  // unit, sensor frame

  // Nearest hit among `candidates` (box indices), floor and ceiling.
  double cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double floor_z,
              const std::vector<int>& candidates, int* box_kind) const {
    double s_best = config.max_range;
    *box_kind = -1;
    bool hit = false;
    if (d.z() < -1e-12) {
      const double s = (floor_z - o.z()) / d.z();
      if (s > 0.0 && s < s_best) s_best = s, hit = true;
    } else if (d.z() > 1e-12) {
      const double s = (floor_z + world->ceiling_height - o.z()) / d.z();
      if (s > 0.0 && s < s_best) s_best = s, hit = true;
    }
    for (int k : candidates) {
      const CastBox& b = boxes[k];
      const Eigen::Vector2d rel = o.head<2>() - b.center;
      const Eigen::Vector3d o_box(b.c * rel.x() - b.s * rel.y(), b.s * rel.x() + b.c * rel.y(),
                                  o.z());
      const Eigen::Vector3d d_box(b.c * d.x() - b.s * d.y(), b.s * d.x() + b.c * d.y(), d.z());
      double s = 0.0, sign = 0.0;
      int axis = -1;
      if (raySlab(o_box, d_box, b.lo, b.hi, s_best, &s, &axis, &sign)) {
        s_best = s;
        *box_kind = static_cast<int>(b.kind);
        hit = true;
      }
    }
    return hit ? s_best : std::numeric_limits<double>::infinity();
  }
};

LidarSimulator::LidarSimulator(std::shared_ptr<const LotWorld> world, const LidarSimConfig& config,
                               const Eigen::Isometry3d& T_b_l, PoseAt T_w_b,
                               std::function<double(double)> floor_z_at, bool noise_free) {
  config.validate("LidarSimulator");
  auto impl = std::make_shared<Impl>();
  impl->world = std::move(world);
  impl->config = config;
  impl->T_b_l = T_b_l;
  impl->T_w_b = std::move(T_w_b);
  impl->floor_z_at = std::move(floor_z_at);
  impl->noise_free = noise_free;
  for (const WorldBox& box : impl->world->boxes) {
    CastBox b;
    b.center = box.center;
    b.c = std::cos(-box.yaw);
    b.s = std::sin(-box.yaw);
    b.lo = Eigen::Vector3d(-box.half_size.x(), -box.half_size.y(), box.z_min);
    b.hi = Eigen::Vector3d(box.half_size.x(), box.half_size.y(), box.z_max);
    b.radius = box.half_size.norm();
    b.kind = box.kind;
    impl->boxes.push_back(b);
  }
  impl->firing_order = config.firingOrder();
  for (int ring = 0; ring < config.rings; ++ring) {
    const double el = config.elevationDeg(ring) * kDeg;
    impl->ring_directions_at_zero_azimuth.emplace_back(std::cos(el), 0.0, std::sin(el));
  }
  impl_ = impl;
}

double LidarSimulator::castRay(const Eigen::Vector3d& o_w, const Eigen::Vector3d& d_w,
                               double floor_z, int* box_kind) const {
  std::vector<int> all(impl_->boxes.size());
  for (std::size_t k = 0; k < all.size(); ++k) all[k] = static_cast<int>(k);
  return impl_->cast(o_w, d_w.normalized(), floor_z, all, box_kind);
}

LidarScan LidarSimulator::scan(double t, std::uint64_t seed) const {
  const Impl& im = *impl_;
  const LidarSimConfig& c = im.config;
  const double period = 1.0 / c.scan_rate_hz;
  const int columns = std::max(1, static_cast<int>(std::lround(360.0 / c.azimuth_step_deg)));
  const double column_dt = period / columns;

  // Boxes a ray of this scan can reach, bucketed by the azimuth under which they appear from
  // the sensor's mean position (widened by the distance it moves during the turn).
  const Eigen::Vector3d o_start = (im.T_w_b(t) * im.T_b_l).translation();
  const Eigen::Vector3d o_end = (im.T_w_b(t + period) * im.T_b_l).translation();
  const Eigen::Vector2d o_mid = 0.5 * (o_start + o_end).head<2>();
  const double motion_margin = 0.5 * (o_end - o_start).head<2>().norm() + 0.05;
  std::vector<std::vector<int>> bins(kAzimuthBins);
  for (std::size_t k = 0; k < im.boxes.size(); ++k) {
    const CastBox& b = im.boxes[k];
    const Eigen::Vector2d rel = b.center - o_mid;
    const double dist = rel.norm();
    const double reach = b.radius + motion_margin;
    if (dist - reach > c.max_range) continue;
    if (dist <= reach) {
      for (auto& bin : bins) bin.push_back(static_cast<int>(k));
      continue;
    }
    const double bearing = std::atan2(rel.y(), rel.x());
    const double half = std::asin(reach / dist) + 2.0 * M_PI / kAzimuthBins;
    const int n = static_cast<int>(std::ceil(2.0 * half / (2.0 * M_PI) * kAzimuthBins)) + 1;
    const int first = azimuthBin(bearing - half);
    for (int i = 0; i <= n; ++i) bins[(first + i) % kAzimuthBins].push_back(static_cast<int>(k));
  }
  for (auto& bin : bins) {
    std::sort(bin.begin(), bin.end());
    bin.erase(std::unique(bin.begin(), bin.end()), bin.end());
  }

  SimRandom rng = SimRandom::stream(seed, "lidar");
  LidarScan out;
  out.t = t;
  out.points.reserve(static_cast<std::size_t>(columns) * c.rings);
  for (int col = 0; col < columns; ++col) {
    // The sensor spins counter-clockwise seen from above (azimuth about +z); the pose is taken
    // once per firing sequence (55 µs: the car moves < 0.2 mm at parking speed).
    const double dt_col = col * column_dt;
    const double azimuth = 2.0 * M_PI * col / columns;
    const Eigen::Isometry3d T_w_l = im.T_w_b(t + dt_col) * im.T_b_l;
    const double floor_z = im.floor_z_at(t + dt_col);
    const Eigen::Matrix3d R_l_beam = Eigen::AngleAxisd(azimuth, Eigen::Vector3d::UnitZ()).matrix();
    const Eigen::Vector3d& o_w = T_w_l.translation();
    const Eigen::Vector3d d_sensor_mid = T_w_l.linear() * (R_l_beam * Eigen::Vector3d::UnitX());
    const std::vector<int>& candidates =
        bins[azimuthBin(std::atan2(d_sensor_mid.y(), d_sensor_mid.x()))];
    for (std::size_t slot = 0; slot < im.firing_order.size(); ++slot) {
      const int ring = im.firing_order[slot];
      const Eigen::Vector3d d_l = R_l_beam * im.ring_directions_at_zero_azimuth[ring];
      int kind = -1;
      double range = im.cast(o_w, T_w_l.linear() * d_l, floor_z, candidates, &kind);
      // Draw noise and drop-out for every ray (hit or not), so that one change of the scene
      // does not reshuffle the noise of every later ray.
      const double noise = rng.normal();
      const double drop = rng.uniform();
      if (!std::isfinite(range)) continue;
      if (!im.noise_free) {
        const double p_drop = kind == static_cast<int>(BoxKind::kCar)
                                  ? c.car_dropout_probability
                                  : c.surface_dropout_probability;
        if (drop < p_drop) continue;
        range += c.range_sigma * noise;
      }
      if (range < c.min_range || range > c.max_range) continue;
      LidarPoint p;
      p.p_l = (range * d_l).cast<float>();
      p.dt = static_cast<float>(dt_col + slot * c.firing_interval_s);
      p.ring = static_cast<std::uint16_t>(ring);
      out.points.push_back(p);
    }
  }
  return out;
}

LidarCalib LidarSimulator::calib() const {
  const LidarSimConfig& c = impl_->config;
  LidarCalib calib;
  calib.rings = c.rings;
  calib.vertical_min_deg = c.vertical_min_deg;
  calib.vertical_max_deg = c.vertical_max_deg;
  calib.scan_rate_hz = c.scan_rate_hz;
  calib.range_sigma = impl_->noise_free ? 0.0 : c.range_sigma;
  calib.max_range = c.max_range;
  calib.T_b_l = impl_->T_b_l;
  return calib;
}

}  // namespace vipsodom::datasets
