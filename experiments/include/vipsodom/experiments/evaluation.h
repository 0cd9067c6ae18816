// Trajectory evaluation against ground truth, compatible with evo (github.com/MichaelGrupp/evo):
// timestamp association as evo's sync.associate_trajectories, alignment (none, origin, SE(3)
// and Sim(3) Umeyama, 4-DoF position+yaw), absolute translation error statistics (APE/ATE) and
// the relative pose error (RPE) over a travelled-distance delta as evo_rpe --delta_unit m.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "vipsodom/datasets/trajectory_io.h"

namespace vipsodom::experiments {

using datasets::StampedPose;
using datasets::Trajectory;

// --- Association ----------------------------------------------------------------------------

// Index pairs into (ground truth, estimate), in increasing time.
struct Association {
  std::vector<std::size_t> gt_index;
  std::vector<std::size_t> est_index;
  std::size_t size() const { return gt_index.size(); }
};

// As evo: the trajectory with fewer poses is the reference; for each of its stamps the nearest
// stamp of the other (first one on an exact tie) is taken when |Δt| ≤ max_dt. `est_time_offset`
// is added to the estimate's stamps first (evo's --t_offset). evo can pair one pose of the
// longer trajectory with two of the shorter when that one is sparse; here pairs are one-to-one:
// of such duplicates only the pair with the smallest |Δt| is kept (identical to evo whenever
// evo's result is already one-to-one, the normal case). Inputs must be sorted by time.
Association associateByTimestamp(const Trajectory& gt, const Trajectory& est, double max_dt,
                                 double est_time_offset = 0.0);

// --- Alignment ------------------------------------------------------------------------------

enum class AlignmentMode {
  kNone,  // compare as they are
  kOrigin,  // T_gt_est = T_w_gt0 · T_w_est0⁻¹ (first associated poses coincide, evo --align_origin)
  kSe3,     // Umeyama without scale (evo --align)
  kSim3,    // Umeyama with scale (evo --align --correct_scale)
  kPosYaw,  // rotation about the gravity axis z + translation, least squares (VIO's 4 DoF)
};

// "none" | "origin" | "se3" | "sim3" | "posyaw"; throws std::invalid_argument listing them.
AlignmentMode parseAlignmentMode(const std::string& name);
std::string toString(AlignmentMode mode);

// A similarity transform p_gt = scale · R · p_est + t (scale = 1 except for Sim(3)).
struct Similarity3 {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double scale = 1.0;

  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return scale * (R * p) + t; }
  StampedPose apply(const StampedPose& pose) const;
  Trajectory apply(const Trajectory& trajectory) const;
};

// Transform taking the estimate onto the ground truth, computed from associated poses
// (gt[i] ↔ est[i], same length). Throws std::invalid_argument if there are too few poses
// (origin: 1, posyaw: 1, se3/sim3: 3; sim3 also needs the estimate not to be a single point).
Similarity3 computeAlignment(const Trajectory& gt, const Trajectory& est, AlignmentMode mode);

// --- Statistics -----------------------------------------------------------------------------

struct ErrorStatistics {
  std::size_t count = 0;
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;
  double std = 0.0;  // population standard deviation (numpy's default, as evo reports)
  double min = 0.0;
  double max = 0.0;
  double sse = 0.0;  // sum of squared errors
};
// Throws std::invalid_argument on an empty input.
ErrorStatistics computeStatistics(const std::vector<double>& errors);

// --- Metrics --------------------------------------------------------------------------------

struct EvaluationOptions {
  AlignmentMode alignment = AlignmentMode::kPosYaw;
  double max_dt = 0.01;          // seconds, association window
  double est_time_offset = 0.0;  // seconds, added to estimate stamps
  double rpe_delta = 0.0;        // metres of ground-truth path; ≤ 0 disables RPE
  // RPE pairs as evo: false = consecutive segments of ≥ delta path (evo_rpe default);
  // true = from every pose, the pose whose path distance is nearest delta, within
  // rpe_relative_tolerance·delta (evo_rpe --all_pairs with tolerance).
  bool rpe_all_pairs = false;
  double rpe_relative_tolerance = 0.1;
};

struct RelativePoseError {
  double delta = 0.0;                                      // metres
  std::vector<std::pair<std::size_t, std::size_t>> pairs;  // indices into the associated poses
  std::vector<double> translation_errors;                  // metres, ‖trans(ΔQ⁻¹ ΔP)‖
  std::vector<double> rotation_errors_deg;                 // angle of ΔQ⁻¹ ΔP
  ErrorStatistics translation;
  ErrorStatistics rotation_deg;
};

struct EvaluationResult {
  std::size_t gt_poses = 0;
  std::size_t est_poses = 0;
  EvaluationOptions options;
  Association association;
  Trajectory gt_associated;          // ground-truth poses of the pairs
  Trajectory est_aligned;            // estimate poses of the pairs, aligned
  Similarity3 alignment;             // T_gt_est applied to the estimate
  std::vector<double> ate_errors;    // metres, per pair
  ErrorStatistics ate;               // translation APE
  ErrorStatistics ate_rotation_deg;  // rotation APE (angle of q_gt⁻¹ q_est_aligned)
  std::optional<RelativePoseError> rpe;
  double path_length = 0.0;  // metres, of the associated ground truth
};

// Associates, aligns, and computes the ATE (and RPE if options.rpe_delta > 0). Throws
// std::invalid_argument with a clear message when nothing associates or too few pairs remain.
EvaluationResult evaluateTrajectory(const Trajectory& gt, const Trajectory& est,
                                    const EvaluationOptions& options = {});

// RPE of two associated, equally long trajectories (gt[i] ↔ est[i]).
RelativePoseError computeRelativePoseError(const Trajectory& gt, const Trajectory& est,
                                           double delta, bool all_pairs = false,
                                           double relative_tolerance = 0.1);

// Human-readable report, statistics printed together as evo does.
std::string formatReport(const EvaluationResult& result);
// JSON object with the options, counts, alignment and all statistics. `labels` are extra
// string fields written first (e.g. {"gt_file", path}), JSON-escaped.
std::string toJson(const EvaluationResult& result,
                   const std::vector<std::pair<std::string, std::string>>& labels = {});

}  // namespace vipsodom::experiments
