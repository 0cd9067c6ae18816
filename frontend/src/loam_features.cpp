#include "vipsodom/frontend/loam_features.h"

#include "vipsodom/frontend/config_keys.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <set>
#include <stdexcept>
#include <tuple>

namespace vipsodom::frontend {

namespace {

enum Label : int { kNone = 0, kSharp = 2, kLessSharp = 1, kFlat = -1 };

// One ring's points in firing order with their curvature and selection state.
struct Ring {
  std::vector<LoamPoint> points;
  std::vector<bool> picked;
  std::vector<int> label;
};

void blockNeighbours(Ring* ring, int i, int k, double limit_sq) {
  const int n = static_cast<int>(ring->points.size());
  for (int dir : {1, -1}) {
    for (int l = 1; l <= k; ++l) {
      const int j = i + dir * l, prev = j - dir;
      if (j < 0 || j >= n) break;
      if ((ring->points[j].p - ring->points[prev].p).squaredNorm() > limit_sq) break;
      ring->picked[j] = true;
    }
  }
}

void rejectUnreliable(Ring* ring, const LoamFeatureOptions& o) {
  const int n = static_cast<int>(ring->points.size());
  const int k = o.curvature_neighbours;
  for (int i = k; i < n - k - 1; ++i) {
    const Eigen::Vector3d& p = ring->points[i].p;
    const Eigen::Vector3d& next = ring->points[i + 1].p;
    const double gap_sq = (next - p).squaredNorm();
    if (o.reject_occluded && gap_sq > o.occlusion_gap_sq) {
      const double depth = p.norm(), depth_next = next.norm();
      if (depth > depth_next) {
        // The far point i and its k predecessors lie on the occluded surface.
        if ((next - p * depth_next / depth).norm() / depth_next < o.occlusion_angle)
          for (int j = i - k; j <= i; ++j) ring->picked[j] = true;
      } else if ((next * depth / depth_next - p).norm() / depth < o.occlusion_angle) {
        for (int j = i + 1; j <= i + k + 1; ++j) ring->picked[j] = true;
      }
    }
    if (o.reject_parallel_beams) {
      const double range_sq = p.squaredNorm();
      const double gap_prev_sq = (ring->points[i - 1].p - p).squaredNorm();
      if (gap_sq > o.parallel_beam_ratio_sq * range_sq &&
          gap_prev_sq > o.parallel_beam_ratio_sq * range_sq)
        ring->picked[i] = true;
    }
  }
}

void selectInSector(Ring* ring, int begin, int end, const LoamFeatureOptions& o,
                    LoamFeatures* out) {
  std::vector<int> order(end - begin);
  std::iota(order.begin(), order.end(), begin);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return ring->points[a].curvature < ring->points[b].curvature;
  });
  int edges = 0;
  for (auto it = order.rbegin(); it != order.rend(); ++it) {
    const int i = *it;
    if (ring->picked[i] || !(ring->points[i].curvature > o.edge_threshold)) continue;
    if (++edges > o.max_less_sharp) break;
    ring->label[i] = edges <= o.max_sharp ? kSharp : kLessSharp;
    if (edges <= o.max_sharp) out->sharp.push_back(ring->points[i]);
    out->less_sharp.push_back(ring->points[i]);
    ring->picked[i] = true;
    blockNeighbours(ring, i, o.curvature_neighbours, o.neighbour_block_distance_sq);
  }
  int flats = 0;
  for (int i : order) {
    if (ring->picked[i] || !(ring->points[i].curvature < o.plane_threshold)) continue;
    ring->label[i] = kFlat;
    out->flat.push_back(ring->points[i]);
    ring->picked[i] = true;
    blockNeighbours(ring, i, o.curvature_neighbours, o.neighbour_block_distance_sq);
    if (++flats >= o.max_flat) break;
  }
}

}  // namespace

namespace {

ConfigKeyTable optionKeys(LoamFeatureOptions* o) {
  return {{{"edge_threshold", &o->edge_threshold},
           {"plane_threshold", &o->plane_threshold},
           {"neighbour_block_distance_sq", &o->neighbour_block_distance_sq},
           {"less_flat_voxel", &o->less_flat_voxel},
           {"minimum_range", &o->minimum_range},
           {"occlusion_gap_sq", &o->occlusion_gap_sq},
           {"occlusion_angle", &o->occlusion_angle},
           {"parallel_beam_ratio_sq", &o->parallel_beam_ratio_sq}},
          {{"curvature_neighbours", &o->curvature_neighbours},
           {"sectors", &o->sectors},
           {"max_sharp", &o->max_sharp},
           {"max_less_sharp", &o->max_less_sharp},
           {"max_flat", &o->max_flat}},
          {{"reject_occluded", &o->reject_occluded},
           {"reject_parallel_beams", &o->reject_parallel_beams}}};
}

}  // namespace

LoamFeatureOptions LoamFeatureOptions::fromYaml(const YAML::Node& node,
                                                const std::string& context) {
  LoamFeatureOptions o;
  optionKeys(&o).read(node, context);
  if (o.curvature_neighbours < 1)
    throw std::invalid_argument(context + ".curvature_neighbours: expected >= 1");
  if (o.sectors < 1) throw std::invalid_argument(context + ".sectors: expected >= 1");
  if (o.max_sharp < 0 || o.max_less_sharp < o.max_sharp || o.max_flat < 0)
    throw std::invalid_argument(context +
                                ".max_less_sharp: expected 0 <= max_sharp <= max_less_sharp, "
                                "max_flat >= 0");
  if (!(o.less_flat_voxel > 0.0))
    throw std::invalid_argument(context + ".less_flat_voxel: expected > 0");
  return o;
}

YAML::Node LoamFeatureOptions::toYaml() const {
  LoamFeatureOptions copy = *this;
  YAML::Node node(YAML::NodeType::Map);
  optionKeys(&copy).write(&node);
  return node;
}

LoamFeatures extractLoamFeatures(const datasets::LidarScan& scan, int rings,
                                 const LoamFeatureOptions& o) {
  std::vector<Ring> by_ring(static_cast<std::size_t>(std::max(rings, 0)));
  for (const datasets::LidarPoint& q : scan.points) {
    if (q.ring >= by_ring.size()) continue;
    LoamPoint p;
    p.p = q.p_l.cast<double>();
    if (p.p.norm() < o.minimum_range) continue;
    p.dt = q.dt;
    p.ring = q.ring;
    by_ring[q.ring].points.push_back(p);
  }
  LoamFeatures out;
  std::vector<LoamPoint> less_flat;
  const int k = o.curvature_neighbours;
  for (Ring& ring : by_ring) {
    // Firing order = azimuth order; a stable sort by time keeps it for read-back data too.
    std::stable_sort(ring.points.begin(), ring.points.end(),
                     [](const LoamPoint& a, const LoamPoint& b) { return a.dt < b.dt; });
    const int n = static_cast<int>(ring.points.size());
    ring.picked.assign(n, false);
    ring.label.assign(n, kNone);
    if (n < 2 * k + 2) continue;
    for (int i = k; i < n - k; ++i) {
      Eigen::Vector3d diff = Eigen::Vector3d::Zero();
      for (int j = -k; j <= k; ++j) diff += ring.points[i + j].p;
      diff -= (2 * k + 1) * ring.points[i].p;
      ring.points[i].curvature = diff.squaredNorm();
    }
    // The first and last k points have no full neighbourhood.
    for (int i = 0; i < k; ++i) ring.picked[i] = ring.picked[n - 1 - i] = true;
    rejectUnreliable(&ring, o);
    const int usable = n - 2 * k;
    for (int s = 0; s < o.sectors; ++s) {
      const int begin = k + usable * s / o.sectors, end = k + usable * (s + 1) / o.sectors;
      if (end > begin) selectInSector(&ring, begin, end, o, &out);
    }
    for (int i = k; i < n - k; ++i)
      if (ring.label[i] <= 0) less_flat.push_back(ring.points[i]);
  }
  out.less_flat = voxelDownsample(less_flat, o.less_flat_voxel);
  return out;
}

std::vector<LoamPoint> voxelDownsample(const std::vector<LoamPoint>& points, double leaf) {
  if (!(leaf > 0.0)) throw std::invalid_argument("voxelDownsample: leaf must be > 0");
  struct Cell {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int count = 0;
    std::vector<std::size_t> members;
  };
  std::map<std::tuple<long long, long long, long long>, Cell> cells;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d& p = points[i].p;
    const auto key = std::make_tuple(static_cast<long long>(std::floor(p.x() / leaf)),
                                     static_cast<long long>(std::floor(p.y() / leaf)),
                                     static_cast<long long>(std::floor(p.z() / leaf)));
    Cell& c = cells[key];
    c.sum += p;
    ++c.count;
    c.members.push_back(i);
  }
  std::vector<LoamPoint> out;
  out.reserve(cells.size());
  for (const auto& [key, c] : cells) {
    const Eigen::Vector3d centroid = c.sum / c.count;
    std::size_t nearest = c.members.front();
    for (std::size_t m : c.members)
      if ((points[m].p - centroid).squaredNorm() < (points[nearest].p - centroid).squaredNorm())
        nearest = m;
    LoamPoint p = points[nearest];
    p.p = centroid;
    out.push_back(p);
  }
  return out;
}

}  // namespace vipsodom::frontend
