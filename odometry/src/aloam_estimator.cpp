#include "vipsodom/odometry/aloam_estimator.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <chrono>
#include <cmath>
#include <nanoflann.hpp>
#include <stdexcept>
#include <unordered_map>

#include "vipsodom/factors/lidar_factors.h"
#include "vipsodom/frontend/config_keys.h"
#include "vipsodom/graph/ceres_backend.h"
#include "vipsodom/graph/factor_graph.h"
#include "vipsodom/graph/key.h"

namespace vipsodom::odometry {

namespace {

using Clock = std::chrono::steady_clock;
using frontend::LoamPoint;

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// ---- k-d tree (nanoflann) over a point list -------------------------------------------------

struct PointCloud {
  std::vector<Eigen::Vector3d> points;
  std::size_t kdtree_get_point_count() const { return points.size(); }
  double kdtree_get_pt(std::size_t i, std::size_t dim) const { return points[i][dim]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

class PointIndex {
 public:
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointCloud>,
                                                   PointCloud, 3, std::size_t>;
  explicit PointIndex(std::vector<Eigen::Vector3d> points) {
    cloud_.points = std::move(points);
    if (!cloud_.points.empty())
      tree_ = std::make_unique<Tree>(3, cloud_, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  }
  std::size_t size() const { return cloud_.points.size(); }
  const Eigen::Vector3d& point(std::size_t i) const { return cloud_.points[i]; }
  // The k nearest (fewer when the cloud is smaller): indices and squared distances.
  std::size_t nearest(const Eigen::Vector3d& q, std::size_t k, std::vector<std::size_t>* index,
                      std::vector<double>* distance_sq) const {
    index->assign(k, 0);
    distance_sq->assign(k, 0.0);
    if (!tree_) return 0;
    const std::size_t found = tree_->knnSearch(q.data(), k, index->data(), distance_sq->data());
    index->resize(found);
    distance_sq->resize(found);
    return found;
  }

 private:
  PointCloud cloud_;
  std::unique_ptr<Tree> tree_;
};

// ---- poses ------------------------------------------------------------------------------------

Pose3 toPose3(const Eigen::Isometry3d& T) {
  return Pose3(Eigen::Quaterniond(T.linear()), T.translation());
}
Eigen::Isometry3d toIsometry(const Pose3& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = p.R();
  T.translation() = p.translation;
  return T;
}

// The pose at fraction s of a constant-velocity motion T over one scan (A-LOAM's interpolation:
// slerp of the rotation, linear translation).
Eigen::Isometry3d interpolate(const Eigen::Isometry3d& T, double s) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() =
      Eigen::Quaterniond::Identity().slerp(s, Eigen::Quaterniond(T.linear())).toRotationMatrix();
  out.translation() = s * T.translation();
  return out;
}

// Points of a scan moved into its end frame under the motion T_start_end over the scan.
std::vector<LoamPoint> deskewToEnd(const std::vector<LoamPoint>& points,
                                   const Eigen::Isometry3d& T_start_end, double period,
                                   bool deskew) {
  std::vector<LoamPoint> out = points;
  if (!deskew) return out;
  const Eigen::Isometry3d T_end_start = T_start_end.inverse();
  for (LoamPoint& p : out) {
    const double s = std::clamp(p.dt / period, 0.0, 1.0);
    p.p = T_end_start * (interpolate(T_start_end, s) * p.p);
  }
  return out;
}

std::vector<Eigen::Vector3d> positions(const std::vector<LoamPoint>& points) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(points.size());
  for (const LoamPoint& p : points) out.push_back(p.p);
  return out;
}

// The previous scan's features in its end frame, indexed for matching.
struct ScanFeatures {
  std::vector<LoamPoint> edges, planes;  // less-sharp, less-flat
  std::unique_ptr<PointIndex> edge_index, plane_index;

  void build() {
    edge_index = std::make_unique<PointIndex>(positions(edges));
    plane_index = std::make_unique<PointIndex>(positions(planes));
  }
};

// Nearest point of `points` to q among rings accepted by `ring_ok`, closer than limit_sq; −1 if
// none.
template <class RingOk>
int nearestInRings(const std::vector<LoamPoint>& points, const Eigen::Vector3d& q, double limit_sq,
                   RingOk ring_ok, std::size_t exclude) {
  int best = -1;
  double best_d2 = limit_sq;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (i == exclude || !ring_ok(points[i].ring)) continue;
    const double d2 = (points[i].p - q).squaredNorm();
    if (d2 < best_d2) best_d2 = d2, best = static_cast<int>(i);
  }
  return best;
}

// ---- the local voxel map ----------------------------------------------------------------------

class VoxelMap {
 public:
  explicit VoxelMap(double leaf) : leaf_(leaf) {}
  // Running centroid per voxel: the map stays downsampled at `leaf` as points arrive.
  void insert(const Eigen::Vector3d& p_w) {
    Cell& c = cells_[key(p_w)];
    c.sum += p_w;
    ++c.count;
  }
  // Map points within `radius` of `center`; voxels beyond 2 × radius are forgotten.
  std::vector<Eigen::Vector3d> near(const Eigen::Vector3d& center, double radius) {
    std::vector<Eigen::Vector3d> out;
    for (auto it = cells_.begin(); it != cells_.end();) {
      const Eigen::Vector3d p = it->second.sum / it->second.count;
      const double d = (p - center).norm();
      if (d > 2.0 * radius) {
        it = cells_.erase(it);
        continue;
      }
      if (d <= radius) out.push_back(p);
      ++it;
    }
    return out;
  }
  std::size_t size() const { return cells_.size(); }

 private:
  struct Cell {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int count = 0;
  };
  std::uint64_t key(const Eigen::Vector3d& p) const {
    // 21 bits per axis: ±1 048 576 voxels (±200 km at 0.2 m).
    auto axis = [&](double v) {
      return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(v / leaf_)) +
                                        (1 << 20)) &
             0x1FFFFF;
    };
    return axis(p.x()) << 42 | axis(p.y()) << 21 | axis(p.z());
  }
  double leaf_;
  std::unordered_map<std::uint64_t, Cell> cells_;
};

// ---- solving one pose -------------------------------------------------------------------------

struct PoseProblem {
  FactorGraph graph;
  int edges = 0, planes = 0;
};

bool solvePose(const PoseProblem& problem, int iterations, Eigen::Isometry3d* T) {
  if (problem.graph.empty()) return false;
  Values values;
  values.insert(X(0), toPose3(*T));
  SolverOptions options;
  options.linear_solver = "DENSE_QR";
  options.max_iterations = iterations;
  CeresBackend backend(options);
  const SolveSummary summary = backend.solve(problem.graph, values);
  if (!summary.usable) return false;
  *T = toIsometry(values.at<Pose3>(X(0)));
  return true;
}

// ---- config keys -------------------------------------------------------------------------------

frontend::ConfigKeyTable configKeys(AloamConfig* c) {
  return {{{"match_distance_sq", &c->match_distance_sq},
           {"nearby_rings", &c->nearby_rings},
           {"map_edge_voxel", &c->map_edge_voxel},
           {"map_plane_voxel", &c->map_plane_voxel},
           {"map_radius", &c->map_radius},
           {"map_max_neighbour_distance_sq", &c->map_max_neighbour_distance_sq},
           {"line_eigen_ratio", &c->line_eigen_ratio},
           {"plane_max_distance", &c->plane_max_distance},
           {"huber_scale", &c->huber_scale}},
          {{"odometry_iterations", &c->odometry_iterations},
           {"odometry_solver_iterations", &c->odometry_solver_iterations},
           {"mapping_every_n_scans", &c->mapping_every_n_scans},
           {"mapping_iterations", &c->mapping_iterations},
           {"mapping_solver_iterations", &c->mapping_solver_iterations},
           {"map_neighbours", &c->map_neighbours}},
          {{"deskew", &c->deskew}, {"mapping", &c->mapping}}};
}

}  // namespace

AloamConfig AloamConfig::fromYaml(const YAML::Node& node, const std::string& context) {
  AloamConfig c;
  const frontend::ConfigKeyTable keys = configKeys(&c);
  keys.read(node, context, {"features"});
  if (node && node["features"])
    c.features = frontend::LoamFeatureOptions::fromYaml(node["features"], context + ".features");
  for (const auto& [name, value] : keys.integers)
    if (*value < 1) throw std::invalid_argument(context + "." + name + ": expected >= 1");
  for (const auto& [name, value] : keys.numbers)
    if (!(*value > 0.0)) throw std::invalid_argument(context + "." + name + ": expected > 0");
  return c;
}

YAML::Node AloamConfig::toYaml() const {
  AloamConfig copy = *this;
  YAML::Node node(YAML::NodeType::Map);
  node["features"] = features.toYaml();
  configKeys(&copy).write(&node);
  return node;
}

std::unique_ptr<AloamEstimator> AloamEstimator::fromMethodConfig(const YAML::Node& method_config,
                                                                 const std::string& context) {
  for (const auto& item : method_config) {
    const std::string key = item.first.as<std::string>();
    if (key != "method" && key != "estimator" && key != "description" && key != "aloam")
      throw std::invalid_argument(
          context + "." + key + ": unknown key (accepted: method, estimator, description, aloam)");
  }
  return std::make_unique<AloamEstimator>(
      AloamConfig::fromYaml(method_config["aloam"], context + ".aloam"));
}

YAML::Node AloamEstimator::resolvedConfig(const YAML::Node& method_config,
                                          const std::string& context) {
  const std::unique_ptr<AloamEstimator> estimator = fromMethodConfig(method_config, context);
  YAML::Node node(YAML::NodeType::Map);
  node["method"] = method_config["method"] ? method_config["method"].as<std::string>() : "aloam";
  node["estimator"] = "aloam";
  if (method_config["description"]) node["description"] = YAML::Clone(method_config["description"]);
  node["aloam"] = estimator->config().toYaml();
  return node;
}

RunOutput AloamEstimator::run(const datasets::Dataset& dataset) {
  if (!dataset.lidar_scan || !dataset.lidar_calib || dataset.lidar_scan_times.empty())
    throw std::invalid_argument("aloam: dataset '" + dataset.name +
                                "' has no LiDAR scans (simulate with --lidar, or a dataset "
                                "directory with lidar_frames.csv, lidar.yaml and lidar/)");
  const AloamConfig& c = config_;
  const datasets::LidarCalib& calib = *dataset.lidar_calib;
  const double period = 1.0 / calib.scan_rate_hz;
  const Eigen::Isometry3d T_b_l = calib.T_b_l, T_l_b = calib.T_b_l.inverse();
  const RobustLoss loss = RobustLoss::huber(c.huber_scale);  // unit weights: scale in metres
  const NoiseModel edge_noise = NoiseModel::unit(3), plane_noise = NoiseModel::unit(1);

  RunOutput out;
  out.estimator = "aloam";
  out.stage_names = {"features", "odometry", "mapping"};
  ScanFeatures last;
  bool have_last = false;
  Eigen::Isometry3d T_last_curr = Eigen::Isometry3d::Identity();  // motion over one scan
  Eigen::Isometry3d T_odom_curr = T_b_l;  // odometry frame = world at the first scan
  Eigen::Isometry3d T_w_odom = Eigen::Isometry3d::Identity();  // mapping's correction
  VoxelMap edge_map(c.map_edge_voxel), plane_map(c.map_plane_voxel);
  double edge_factors = 0, plane_factors = 0, map_edge_factors = 0, map_plane_factors = 0;
  int odometry_fallbacks = 0, mapped_scans = 0;
  std::vector<std::size_t> index;
  std::vector<double> distance_sq;

  for (std::size_t scan_i = 0; scan_i < dataset.lidar_scan_times.size(); ++scan_i) {
    FrameTiming timing;
    timing.t = dataset.lidar_scan_times[scan_i] + period;
    timing.stage_s.assign(3, 0.0);
    auto stage_start = Clock::now();
    const datasets::LidarScan scan = dataset.lidar_scan(scan_i);
    const frontend::LoamFeatures features =
        frontend::extractLoamFeatures(scan, calib.rings, c.features);
    timing.stage_s[0] = secondsSince(stage_start);

    // --- scan-to-scan odometry --------------------------------------------------------------
    stage_start = Clock::now();
    if (have_last) {
      Eigen::Isometry3d T = T_last_curr;  // constant-velocity prediction
      bool solved = false;
      for (int iteration = 0; iteration < c.odometry_iterations; ++iteration) {
        const std::vector<LoamPoint> sharp = deskewToEnd(features.sharp, T, period, c.deskew);
        const std::vector<LoamPoint> flat = deskewToEnd(features.flat, T, period, c.deskew);
        PoseProblem problem;
        for (const LoamPoint& p : sharp) {
          const Eigen::Vector3d q = T * p.p;
          if (last.edge_index->nearest(q, 1, &index, &distance_sq) == 0 ||
              distance_sq[0] > c.match_distance_sq)
            continue;
          const LoamPoint& a = last.edges[index[0]];
          const int b = nearestInRings(
              last.edges, q, c.match_distance_sq,
              [&](int ring) { return ring != a.ring && std::abs(ring - a.ring) <= c.nearby_rings; },
              index[0]);
          if (b < 0) continue;
          problem.graph.add(std::make_shared<factors::LidarEdgeFactor>(
              X(0), p.p, a.p, last.edges[b].p, edge_noise, loss));
          ++problem.edges;
        }
        for (const LoamPoint& p : flat) {
          const Eigen::Vector3d q = T * p.p;
          if (last.plane_index->nearest(q, 1, &index, &distance_sq) == 0 ||
              distance_sq[0] > c.match_distance_sq)
            continue;
          const LoamPoint& j = last.planes[index[0]];
          const int l = nearestInRings(
              last.planes, q, c.match_distance_sq,
              [&](int ring) { return ring <= j.ring && j.ring - ring <= c.nearby_rings; },
              index[0]);
          const int m = nearestInRings(
              last.planes, q, c.match_distance_sq,
              [&](int ring) { return ring > j.ring && ring - j.ring <= c.nearby_rings; }, index[0]);
          if (l < 0 || m < 0) continue;
          const Eigen::Vector3d n = (last.planes[l].p - j.p).cross(last.planes[m].p - j.p);
          if (n.norm() < 1e-6) continue;
          const Eigen::Vector3d unit = n.normalized();
          problem.graph.add(std::make_shared<factors::LidarPlaneFactor>(
              X(0), p.p, unit, -unit.dot(j.p), plane_noise, loss));
          ++problem.planes;
        }
        // Six residuals at least, A-LOAM's 10 correspondences: fewer cannot fix 6 DoF safely.
        if (problem.edges + problem.planes < 10) break;
        edge_factors += problem.edges;
        plane_factors += problem.planes;
        solved = solvePose(problem, c.odometry_solver_iterations, &T) || solved;
      }
      if (!solved) {
        ++odometry_fallbacks;
        out.events.push_back(
            {timing.t, "warning", "aloam: too few scan-to-scan matches; constant-velocity motion"});
      }
      T_last_curr = T;
      T_odom_curr = T_odom_curr * T_last_curr;
    }
    // The scan's features in its end frame (with the motion just estimated).
    ScanFeatures current;
    current.edges = deskewToEnd(features.less_sharp, T_last_curr, period, c.deskew);
    current.planes = deskewToEnd(features.less_flat, T_last_curr, period, c.deskew);
    timing.stage_s[1] = secondsSince(stage_start);

    // --- scan-to-map refinement -------------------------------------------------------------
    stage_start = Clock::now();
    Eigen::Isometry3d T_w_l = T_w_odom * T_odom_curr;
    const bool map_this_scan = c.mapping && scan_i % c.mapping_every_n_scans == 0;
    if (map_this_scan) {
      std::vector<LoamPoint> edges = frontend::voxelDownsample(current.edges, c.map_edge_voxel);
      std::vector<LoamPoint> planes = frontend::voxelDownsample(current.planes, c.map_plane_voxel);
      if (edge_map.size() + plane_map.size() > 0) {
        const PointIndex edge_index(edge_map.near(T_w_l.translation(), c.map_radius));
        const PointIndex plane_index(plane_map.near(T_w_l.translation(), c.map_radius));
        const std::size_t k = static_cast<std::size_t>(c.map_neighbours);
        for (int iteration = 0; iteration < c.mapping_iterations; ++iteration) {
          PoseProblem problem;
          for (const LoamPoint& p : edges) {
            if (edge_index.nearest(T_w_l * p.p, k, &index, &distance_sq) < k ||
                distance_sq.back() > c.map_max_neighbour_distance_sq)
              continue;
            Eigen::Vector3d center = Eigen::Vector3d::Zero();
            for (std::size_t i : index) center += edge_index.point(i);
            center /= static_cast<double>(k);
            Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
            for (std::size_t i : index) {
              const Eigen::Vector3d d = edge_index.point(i) - center;
              cov += d * d.transpose();
            }
            const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
            if (!(eig.eigenvalues()[2] > c.line_eigen_ratio * eig.eigenvalues()[1])) continue;
            const Eigen::Vector3d dir = eig.eigenvectors().col(2);
            problem.graph.add(std::make_shared<factors::LidarEdgeFactor>(
                X(0), p.p, center + 0.1 * dir, center - 0.1 * dir, edge_noise, loss));
            ++problem.edges;
          }
          for (const LoamPoint& p : planes) {
            if (plane_index.nearest(T_w_l * p.p, k, &index, &distance_sq) < k ||
                distance_sq.back() > c.map_max_neighbour_distance_sq)
              continue;
            // n·x = −1 through the neighbours (A-LOAM), then every one within the tolerance.
            Eigen::MatrixXd A(k, 3);
            for (std::size_t r = 0; r < k; ++r) A.row(r) = plane_index.point(index[r]).transpose();
            const Eigen::Vector3d n = A.colPivHouseholderQr().solve(-Eigen::VectorXd::Ones(k));
            const double norm = n.norm();
            if (!(norm > 1e-9)) continue;
            const Eigen::Vector3d unit = n / norm;
            const double d = 1.0 / norm;
            bool planar = true;
            for (std::size_t r = 0; r < k && planar; ++r)
              planar = std::abs(unit.dot(A.row(r).transpose()) + d) <= c.plane_max_distance;
            if (!planar) continue;
            problem.graph.add(
                std::make_shared<factors::LidarPlaneFactor>(X(0), p.p, unit, d, plane_noise, loss));
            ++problem.planes;
          }
          if (problem.edges + problem.planes < 10) break;
          map_edge_factors += problem.edges;
          map_plane_factors += problem.planes;
          solvePose(problem, c.mapping_solver_iterations, &T_w_l);
        }
        T_w_odom = T_w_l * T_odom_curr.inverse();
        ++mapped_scans;
      }
      for (const LoamPoint& p : edges) edge_map.insert(T_w_l * p.p);
      for (const LoamPoint& p : planes) plane_map.insert(T_w_l * p.p);
    }
    timing.stage_s[2] = secondsSince(stage_start);

    last = std::move(current);
    last.build();
    have_last = true;
    const Eigen::Isometry3d T_w_b = T_w_l * T_l_b;
    datasets::StampedPose pose;
    pose.t = timing.t;
    pose.p = T_w_b.translation();
    pose.q = Eigen::Quaterniond(T_w_b.linear()).normalized();
    out.trajectory.push_back(pose);
    out.frame_timings.push_back(timing);
  }
  const double scans = static_cast<double>(dataset.lidar_scan_times.size());
  out.stats["scans"] = scans;
  out.stats["mapped_scans"] = mapped_scans;
  out.stats["odometry_fallbacks"] = odometry_fallbacks;
  out.stats["odometry_edge_factors_per_scan"] = edge_factors / scans;
  out.stats["odometry_plane_factors_per_scan"] = plane_factors / scans;
  out.stats["mapping_edge_factors_per_scan"] = map_edge_factors / scans;
  out.stats["mapping_plane_factors_per_scan"] = map_plane_factors / scans;
  return out;
}

}  // namespace vipsodom::odometry
