#include "vipsodom/experiments/evaluation.h"

#include <Eigen/SVD>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace vipsodom::experiments {

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

// Angle of a rotation in radians, robust near 0 and π (atan2 of the quaternion parts).
double rotationAngle(const Eigen::Quaterniond& q) {
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
}

Eigen::Matrix3Xd positionsOf(const Trajectory& trajectory) {
  Eigen::Matrix3Xd positions(3, trajectory.size());
  for (std::size_t i = 0; i < trajectory.size(); ++i) positions.col(i) = trajectory[i].p;
  return positions;
}

Similarity3 fromHomogeneous(const Eigen::Matrix4d& T) {
  Similarity3 S;
  const Eigen::Matrix3d sR = T.topLeftCorner<3, 3>();
  // Umeyama's result is scale·R with det(R) = +1: the scale is the cube root of det(sR).
  S.scale = std::cbrt(sR.determinant());
  S.R = sR / S.scale;
  S.t = T.topRightCorner<3, 1>();
  return S;
}

// Least-squares rotation about z plus translation (4 DoF): with centred positions the optimal
// yaw maximises Σ g·Rz(θ)e, i.e. θ = atan2(Σ(e_x g_y − e_y g_x), Σ(e_x g_x + e_y g_y)).
Similarity3 alignPositionYaw(const Eigen::Matrix3Xd& est, const Eigen::Matrix3Xd& gt) {
  const Eigen::Vector3d mean_est = est.rowwise().mean();
  const Eigen::Vector3d mean_gt = gt.rowwise().mean();
  double cos_sum = 0.0;
  double sin_sum = 0.0;
  for (Eigen::Index i = 0; i < est.cols(); ++i) {
    const Eigen::Vector3d e = est.col(i) - mean_est;
    const Eigen::Vector3d g = gt.col(i) - mean_gt;
    cos_sum += e.x() * g.x() + e.y() * g.y();
    sin_sum += e.x() * g.y() - e.y() * g.x();
  }
  Similarity3 S;
  const double yaw = std::atan2(sin_sum, cos_sum);  // atan2(0, 0) = 0 for a single point
  S.R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  S.t = mean_gt - S.R * mean_est;
  return S;
}

void requirePoses(std::size_t available, std::size_t needed, AlignmentMode mode) {
  if (available < needed) {
    throw std::invalid_argument("alignment '" + toString(mode) + "' needs at least " +
                                std::to_string(needed) + " associated poses, got " +
                                std::to_string(available));
  }
}

std::string number(double value) {
  if (!std::isfinite(value)) return "null";
  char buffer[32];
  const auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return ec == std::errc() ? std::string(buffer, ptr) : "null";
}

std::string jsonString(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof(buffer), "\\u%04x", static_cast<unsigned>(c));
      out += buffer;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string statisticsJson(const ErrorStatistics& s) {
  std::ostringstream out;
  out << "{\"count\": " << s.count << ", \"rmse\": " << number(s.rmse)
      << ", \"mean\": " << number(s.mean) << ", \"median\": " << number(s.median)
      << ", \"std\": " << number(s.std) << ", \"min\": " << number(s.min)
      << ", \"max\": " << number(s.max) << ", \"sse\": " << number(s.sse) << "}";
  return out.str();
}

void printStatistics(std::ostream& out, const std::string& title, const ErrorStatistics& s) {
  out << title << "\n";
  const std::pair<const char*, double> rows[] = {
      {"max", s.max},   {"mean", s.mean}, {"median", s.median}, {"min", s.min},
      {"rmse", s.rmse}, {"sse", s.sse},   {"std", s.std}};
  for (const auto& [name, value] : rows) {
    out << std::setw(12) << name << "  " << std::fixed << std::setprecision(6) << value << "\n";
  }
}

}  // namespace

// --- Association ----------------------------------------------------------------------------

Association associateByTimestamp(const Trajectory& gt, const Trajectory& est, double max_dt,
                                 double est_time_offset) {
  if (!(max_dt >= 0.0)) throw std::invalid_argument("max_dt must be >= 0");
  Association association;
  if (gt.empty() || est.empty()) return association;

  // evo: the trajectory with more poses is searched, the offset is applied to its stamps.
  const bool est_longer = est.size() > gt.size();
  const Trajectory& shorter = est_longer ? gt : est;
  const Trajectory& longer = est_longer ? est : gt;
  const double longer_offset = est_longer ? est_time_offset : -est_time_offset;
  std::vector<double> longer_stamps(longer.size());
  for (std::size_t i = 0; i < longer.size(); ++i) longer_stamps[i] = longer[i].t + longer_offset;

  // (short index, long index, |Δt|) in time order of the short trajectory.
  struct Match {
    std::size_t short_index, long_index;
    double dt;
  };
  std::vector<Match> matches;
  matches.reserve(shorter.size());
  for (std::size_t i = 0; i < shorter.size(); ++i) {
    const double t = shorter[i].t;
    const auto upper = std::lower_bound(longer_stamps.begin(), longer_stamps.end(), t);
    std::size_t best = static_cast<std::size_t>(upper - longer_stamps.begin());
    if (best == longer_stamps.size()) --best;
    // The earlier neighbour wins an exact tie (numpy argmin returns the first minimum).
    if (best > 0 && std::abs(longer_stamps[best - 1] - t) <= std::abs(longer_stamps[best] - t)) {
      --best;
    }
    const double dt = std::abs(longer_stamps[best] - t);
    if (dt <= max_dt) matches.push_back({i, best, dt});
  }

  // One-to-one: long indices are non-decreasing along `matches`, so duplicates are adjacent.
  std::vector<Match> unique;
  unique.reserve(matches.size());
  for (const auto& match : matches) {
    if (!unique.empty() && unique.back().long_index == match.long_index) {
      if (match.dt < unique.back().dt) unique.back() = match;
      continue;
    }
    unique.push_back(match);
  }
  for (const auto& match : unique) {
    association.gt_index.push_back(est_longer ? match.short_index : match.long_index);
    association.est_index.push_back(est_longer ? match.long_index : match.short_index);
  }
  return association;
}

// --- Alignment ------------------------------------------------------------------------------

AlignmentMode parseAlignmentMode(const std::string& name) {
  if (name == "none") return AlignmentMode::kNone;
  if (name == "origin") return AlignmentMode::kOrigin;
  if (name == "se3") return AlignmentMode::kSe3;
  if (name == "sim3") return AlignmentMode::kSim3;
  if (name == "posyaw") return AlignmentMode::kPosYaw;
  throw std::invalid_argument("unknown alignment '" + name +
                              "'; expected one of: none, origin, se3, sim3, posyaw");
}

std::string toString(AlignmentMode mode) {
  switch (mode) {
    case AlignmentMode::kNone:
      return "none";
    case AlignmentMode::kOrigin:
      return "origin";
    case AlignmentMode::kSe3:
      return "se3";
    case AlignmentMode::kSim3:
      return "sim3";
    case AlignmentMode::kPosYaw:
      return "posyaw";
  }
  return "unknown";
}

StampedPose Similarity3::apply(const StampedPose& pose) const {
  StampedPose out;
  out.t = pose.t;
  out.p = apply(pose.p);
  out.q = Eigen::Quaterniond(R) * pose.q;
  out.q.normalize();
  return out;
}

Trajectory Similarity3::apply(const Trajectory& trajectory) const {
  const Eigen::Quaterniond q_R(R);  // converted once, not per pose
  Trajectory out;
  out.reserve(trajectory.size());
  for (const auto& pose : trajectory) {
    StampedPose moved;
    moved.t = pose.t;
    moved.p = apply(pose.p);
    moved.q = (q_R * pose.q).normalized();
    out.push_back(moved);
  }
  return out;
}

Similarity3 computeAlignment(const Trajectory& gt, const Trajectory& est, AlignmentMode mode) {
  if (gt.size() != est.size()) {
    throw std::invalid_argument("computeAlignment: ground truth and estimate differ in length (" +
                                std::to_string(gt.size()) + " vs " + std::to_string(est.size()) +
                                "); associate them first");
  }
  switch (mode) {
    case AlignmentMode::kNone:
      return {};
    case AlignmentMode::kOrigin: {
      requirePoses(est.size(), 1, mode);
      Similarity3 S;
      S.R = (gt.front().q * est.front().q.conjugate()).toRotationMatrix();
      S.t = gt.front().p - S.R * est.front().p;
      return S;
    }
    case AlignmentMode::kPosYaw:
      requirePoses(est.size(), 1, mode);
      return alignPositionYaw(positionsOf(est), positionsOf(gt));
    case AlignmentMode::kSe3:
    case AlignmentMode::kSim3: {
      requirePoses(est.size(), 3, mode);
      const Eigen::Matrix3Xd est_positions = positionsOf(est);
      const Eigen::Matrix3Xd gt_positions = positionsOf(gt);
      const bool with_scale = mode == AlignmentMode::kSim3;
      if (with_scale) {
        const double spread =
            (est_positions.colwise() - est_positions.rowwise().mean()).squaredNorm();
        if (!(spread > 0.0)) {
          throw std::invalid_argument(
              "alignment 'sim3': the estimate's positions are all equal, scale is undefined");
        }
      }
      return fromHomogeneous(Eigen::umeyama(est_positions, gt_positions, with_scale));
    }
  }
  throw std::invalid_argument("computeAlignment: unknown alignment mode");
}

// --- Statistics -----------------------------------------------------------------------------

ErrorStatistics computeStatistics(const std::vector<double>& errors) {
  if (errors.empty()) throw std::invalid_argument("computeStatistics: no errors given");
  ErrorStatistics s;
  s.count = errors.size();
  const double n = static_cast<double>(errors.size());
  s.sse = std::inner_product(errors.begin(), errors.end(), errors.begin(), 0.0);
  s.mean = std::accumulate(errors.begin(), errors.end(), 0.0) / n;
  s.rmse = std::sqrt(s.sse / n);
  double squared_deviation = 0.0;
  for (const double e : errors) squared_deviation += (e - s.mean) * (e - s.mean);
  s.std = std::sqrt(squared_deviation / n);
  std::vector<double> sorted = errors;
  std::sort(sorted.begin(), sorted.end());
  s.min = sorted.front();
  s.max = sorted.back();
  const std::size_t mid = sorted.size() / 2;
  s.median = sorted.size() % 2 == 1 ? sorted[mid] : 0.5 * (sorted[mid - 1] + sorted[mid]);
  return s;
}

// --- Metrics --------------------------------------------------------------------------------

RelativePoseError computeRelativePoseError(const Trajectory& gt, const Trajectory& est,
                                           double delta, bool all_pairs,
                                           double relative_tolerance) {
  if (gt.size() != est.size()) {
    throw std::invalid_argument("RPE: ground truth and estimate differ in length");
  }
  if (!(delta > 0.0)) throw std::invalid_argument("RPE: delta must be > 0 metres");
  RelativePoseError rpe;
  rpe.delta = delta;
  // Pairs from the ground-truth path, as evo's filter_pairs_by_path.
  std::vector<double> travelled(gt.size(), 0.0);
  for (std::size_t i = 1; i < gt.size(); ++i) {
    travelled[i] = travelled[i - 1] + (gt[i].p - gt[i - 1].p).norm();
  }
  if (all_pairs) {
    const double tolerance = relative_tolerance * delta;
    for (std::size_t i = 0; i + 1 < gt.size(); ++i) {
      // travelled is non-decreasing: the candidate nearest delta is next to the lower bound.
      const double target = travelled[i] + delta;
      auto it = std::lower_bound(travelled.begin() + i + 1, travelled.end(), target);
      std::size_t j = static_cast<std::size_t>(it - travelled.begin());
      if (j == travelled.size()) --j;
      if (j > i + 1 && std::abs(travelled[j - 1] - target) <= std::abs(travelled[j] - target)) {
        --j;
      }
      if (std::abs(travelled[j] - target) <= tolerance) rpe.pairs.emplace_back(i, j);
    }
  } else {
    std::vector<std::size_t> ids;
    double path = 0.0;
    for (std::size_t i = 0; i < gt.size(); ++i) {
      if (i > 0) path += (gt[i].p - gt[i - 1].p).norm();
      if (path >= delta) {
        ids.push_back(i);
        path = 0.0;
      }
    }
    for (std::size_t k = 0; k + 1 < ids.size(); ++k) rpe.pairs.emplace_back(ids[k], ids[k + 1]);
  }
  if (rpe.pairs.empty()) {
    std::ostringstream msg;
    msg << "RPE: no pose pairs " << delta << " m apart along the ground truth (path length "
        << travelled.back() << " m); choose a smaller --rpe-delta";
    throw std::invalid_argument(msg.str());
  }
  for (const auto& [i, j] : rpe.pairs) {
    // ΔQ = Q_i⁻¹ Q_j (ground truth), ΔP = P_i⁻¹ P_j (estimate), E = ΔQ⁻¹ ΔP.
    const Eigen::Quaterniond dq_gt = gt[i].q.conjugate() * gt[j].q;
    const Eigen::Vector3d dp_gt = gt[i].q.conjugate() * (gt[j].p - gt[i].p);
    const Eigen::Quaterniond dq_est = est[i].q.conjugate() * est[j].q;
    const Eigen::Vector3d dp_est = est[i].q.conjugate() * (est[j].p - est[i].p);
    rpe.translation_errors.push_back((dq_gt.conjugate() * (dp_est - dp_gt)).norm());
    rpe.rotation_errors_deg.push_back(rotationAngle(dq_gt.conjugate() * dq_est) * kRadToDeg);
  }
  rpe.translation = computeStatistics(rpe.translation_errors);
  rpe.rotation_deg = computeStatistics(rpe.rotation_errors_deg);
  return rpe;
}

EvaluationResult evaluateTrajectory(const Trajectory& gt, const Trajectory& est,
                                    const EvaluationOptions& options) {
  EvaluationResult result;
  result.gt_poses = gt.size();
  result.est_poses = est.size();
  result.options = options;
  if (gt.empty()) throw std::invalid_argument("evaluation: the ground truth has no poses");
  if (est.empty()) throw std::invalid_argument("evaluation: the estimate has no poses");
  result.association = associateByTimestamp(gt, est, options.max_dt, options.est_time_offset);
  if (result.association.size() == 0) {
    std::ostringstream msg;
    msg.precision(17);
    msg << "evaluation: no timestamps associate within max_dt " << options.max_dt
        << " s (ground truth " << gt.front().t << " .. " << gt.back().t << ", estimate "
        << est.front().t << " .. " << est.back().t << ", offset " << options.est_time_offset
        << " s)";
    throw std::invalid_argument(msg.str());
  }
  const std::size_t pairs = result.association.size();
  Trajectory est_associated;
  est_associated.reserve(pairs);
  result.gt_associated.reserve(pairs);
  result.ate_errors.reserve(pairs);
  for (std::size_t k = 0; k < pairs; ++k) {
    result.gt_associated.push_back(gt[result.association.gt_index[k]]);
    est_associated.push_back(est[result.association.est_index[k]]);
  }
  result.alignment = computeAlignment(result.gt_associated, est_associated, options.alignment);
  result.est_aligned = result.alignment.apply(est_associated);

  std::vector<double> rotation_errors_deg;
  rotation_errors_deg.reserve(pairs);
  for (std::size_t k = 0; k < result.gt_associated.size(); ++k) {
    const auto& g = result.gt_associated[k];
    const auto& e = result.est_aligned[k];
    result.ate_errors.push_back((g.p - e.p).norm());
    rotation_errors_deg.push_back(rotationAngle(g.q.conjugate() * e.q) * kRadToDeg);
    if (k > 0) result.path_length += (g.p - result.gt_associated[k - 1].p).norm();
  }
  result.ate = computeStatistics(result.ate_errors);
  result.ate_rotation_deg = computeStatistics(rotation_errors_deg);
  if (options.rpe_delta > 0.0) {
    result.rpe =
        computeRelativePoseError(result.gt_associated, result.est_aligned, options.rpe_delta,
                                 options.rpe_all_pairs, options.rpe_relative_tolerance);
  }
  return result;
}

std::string formatReport(const EvaluationResult& result) {
  std::ostringstream out;
  out << "associated " << result.association.size() << " of max. "
      << std::min(result.gt_poses, result.est_poses) << " poses (ground truth " << result.gt_poses
      << ", estimate " << result.est_poses << ") with max. time diff " << result.options.max_dt
      << " s";
  if (result.options.est_time_offset != 0.0)
    out << ", offset " << result.options.est_time_offset << " s";
  out << "\n";
  out << "alignment: " << toString(result.options.alignment);
  const Eigen::AngleAxisd rotation(result.alignment.R);
  out << std::fixed << std::setprecision(6) << "  (rotation " << rotation.angle() * kRadToDeg
      << " deg about [" << rotation.axis().transpose() << "], translation ["
      << result.alignment.t.transpose() << "] m, scale " << result.alignment.scale << ")\n";
  out << "ground-truth path length: " << result.path_length << " m\n\n";
  printStatistics(out, "APE w.r.t. translation part (m)", result.ate);
  out << "\n";
  printStatistics(out, "APE w.r.t. rotation angle (deg)", result.ate_rotation_deg);
  if (result.rpe) {
    out << "\n";
    std::ostringstream title;
    title << "RPE w.r.t. translation part (m) for delta = " << result.rpe->delta << " m ("
          << result.rpe->pairs.size() << " pairs)";
    printStatistics(out, title.str(), result.rpe->translation);
    out << "\n";
    title.str("");
    title << "RPE w.r.t. rotation angle (deg) for delta = " << result.rpe->delta << " m";
    printStatistics(out, title.str(), result.rpe->rotation_deg);
  }
  return out.str();
}

std::string toJson(const EvaluationResult& result,
                   const std::vector<std::pair<std::string, std::string>>& labels) {
  std::ostringstream out;
  const auto& o = result.options;
  out << "{\n";
  for (const auto& [key, value] : labels) {
    out << "  " << jsonString(key) << ": " << jsonString(value) << ",\n";
  }
  out << "  \"alignment\": \"" << toString(o.alignment) << "\",\n"
      << "  \"max_dt\": " << number(o.max_dt) << ",\n"
      << "  \"est_time_offset\": " << number(o.est_time_offset) << ",\n"
      << "  \"gt_poses\": " << result.gt_poses << ",\n"
      << "  \"est_poses\": " << result.est_poses << ",\n"
      << "  \"associated_poses\": " << result.association.size() << ",\n"
      << "  \"gt_path_length\": " << number(result.path_length) << ",\n";
  const auto& S = result.alignment;
  out << "  \"T_gt_est\": {\"rotation\": [";
  for (int r = 0; r < 3; ++r) {
    out << (r ? ", " : "") << "[" << number(S.R(r, 0)) << ", " << number(S.R(r, 1)) << ", "
        << number(S.R(r, 2)) << "]";
  }
  out << "], \"translation\": [" << number(S.t.x()) << ", " << number(S.t.y()) << ", "
      << number(S.t.z()) << "], \"scale\": " << number(S.scale) << "},\n";
  out << "  \"ate_translation\": " << statisticsJson(result.ate) << ",\n";
  out << "  \"ate_rotation_deg\": " << statisticsJson(result.ate_rotation_deg);
  if (result.rpe) {
    out << ",\n  \"rpe\": {\"delta\": " << number(result.rpe->delta)
        << ", \"all_pairs\": " << (o.rpe_all_pairs ? "true" : "false")
        << ", \"pairs\": " << result.rpe->pairs.size()
        << ",\n          \"translation\": " << statisticsJson(result.rpe->translation)
        << ",\n          \"rotation_deg\": " << statisticsJson(result.rpe->rotation_deg) << "}";
  }
  out << "\n}\n";
  return out.str();
}

}  // namespace vipsodom::experiments
