#include "vipsodom/perception/slot_tracker_egomotion.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "vipsodom/perception/hungarian.h"
#include "vipsodom/perception/slot_tracker.h"

namespace vipsodom::perception {
namespace {

// Planar exponential of a body twist (vx, vy, ω)·dt: the constant-velocity arc.
Eigen::Isometry2d expTwist(const Eigen::Vector3d& xi) {
  const double w = xi.z();
  Eigen::Matrix2d V = Eigen::Matrix2d::Identity();
  if (std::abs(w) > 1e-9) {
    const double s = std::sin(w) / w;
    const double c = (1.0 - std::cos(w)) / w;
    V << s, -c, c, s;
  }
  Eigen::Isometry2d T = Eigen::Isometry2d::Identity();
  T.linear() = Eigen::Rotation2Dd(w).toRotationMatrix();
  T.translation() = V * xi.head<2>();
  return T;
}

Eigen::Vector3d logTwist(const Eigen::Isometry2d& T) {
  const double w = Eigen::Rotation2Dd(T.linear()).smallestAngle();
  Eigen::Matrix2d V = Eigen::Matrix2d::Identity();
  if (std::abs(w) > 1e-9) {
    const double s = std::sin(w) / w;
    const double c = (1.0 - std::cos(w)) / w;
    V << s, -c, c, s;
  }
  Eigen::Vector3d xi;
  xi.head<2>() = V.inverse() * T.translation();
  xi.z() = w;
  return xi;
}

double entranceDistance(const MetricSlot& a, const MetricSlot& b) {
  return 0.5 * ((a.corners[0] - b.corners[0]).norm() + (a.corners[1] - b.corners[1]).norm());
}

}  // namespace

bool fitRigid2d(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b,
                const std::vector<double>& weights, Eigen::Isometry2d& T_b_a) {
  double total = 0.0;
  Eigen::Vector2d mean_a = Eigen::Vector2d::Zero(), mean_b = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < a.size(); ++i) {
    total += weights[i];
    mean_a += weights[i] * a[i];
    mean_b += weights[i] * b[i];
  }
  if (total <= 0.0) return false;
  mean_a /= total;
  mean_b /= total;
  double dot = 0.0, cross = 0.0, spread = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    const Eigen::Vector2d pa = a[i] - mean_a;
    const Eigen::Vector2d pb = b[i] - mean_b;
    dot += weights[i] * pa.dot(pb);
    cross += weights[i] * (pa.x() * pb.y() - pa.y() * pb.x());
    spread += weights[i] * pa.squaredNorm();
  }
  if (spread < 1e-6 * total) return false;  // all weight on one point: rotation unknown
  const Eigen::Rotation2Dd R(std::atan2(cross, dot));
  T_b_a = Eigen::Isometry2d::Identity();
  T_b_a.linear() = R.toRotationMatrix();
  T_b_a.translation() = mean_b - R * mean_a;
  return true;
}

SlotEgoMotion::SlotEgoMotion(const SlotEgoMotionOptions& options) : options_(options) {}

SlotEgoMotionStep SlotEgoMotion::update(const std::vector<MetricSlot>& slots_b, double t_s) {
  SlotEgoMotionStep step;
  if (!started_) {
    started_ = true;
    last_t_s_ = t_s;
    previous_b_ = slots_b;
    step.T_w_b = T_w_b_;
    return step;
  }
  const double dt = t_s - last_t_s_;
  if (dt < 0.0) {
    throw std::invalid_argument(
        "SlotEgoMotion::update: time went backwards at t = " + std::to_string(t_s) + " s");
  }
  const bool gap = dt > options_.max_gap_s;
  // Over a long gap the vehicle may have done anything: no prediction, no matching.
  Eigen::Isometry2d T_prev_cur = gap ? Eigen::Isometry2d::Identity() : expTwist(twist_ * dt);
  step.predicted_only = true;
  for (int iteration = 0; iteration < options_.iterations && !gap; ++iteration) {
    if (slots_b.empty() || previous_b_.empty()) break;
    Eigen::MatrixXd cost(slots_b.size(), previous_b_.size());
    std::vector<MetricSlot> current_in_prev;
    for (const MetricSlot& s : slots_b) current_in_prev.push_back(transformSlot(T_prev_cur, s));
    for (size_t i = 0; i < slots_b.size(); ++i) {
      for (size_t j = 0; j < previous_b_.size(); ++j) {
        const MetricSlot aligned = alignCornerOrder(current_in_prev[i], previous_b_[j]);
        const double d = entranceDistance(aligned, previous_b_[j]);
        cost(i, j) = d < options_.match_gate_m ? d : kForbiddenCost;
      }
    }
    const AssignmentResult assignment = solveAssignment(cost);
    std::vector<Eigen::Vector2d> a, b;
    std::vector<double> w;
    for (size_t i = 0; i < slots_b.size(); ++i) {
      const int j = assignment.row_to_col[i];
      if (j < 0) continue;
      // Corner order decided in the predicted frame; points taken back to the current.
      const MetricSlot current =
          transformSlot(T_prev_cur.inverse(), alignCornerOrder(current_in_prev[i], previous_b_[j]));
      for (int k = 0; k < 4; ++k) {
        a.push_back(current.corners[k]);
        b.push_back(previous_b_[j].corners[k]);
        const bool both_visible = current.corner_visible[k] && previous_b_[j].corner_visible[k];
        w.push_back(both_visible ? 1.0 : options_.hidden_corner_weight);
      }
    }
    Eigen::Isometry2d fitted;
    if (!fitRigid2d(a, b, w, fitted)) break;
    T_prev_cur = fitted;
    step.matched_slots = assignment.num_assigned;
    step.predicted_only = false;
  }

  if (gap) {
    twist_.setZero();
  } else if (!step.predicted_only && dt > 1e-6) {
    twist_ = (1.0 - options_.velocity_smoothing) * twist_ +
             options_.velocity_smoothing * logTwist(T_prev_cur) / dt;
  }
  T_w_b_ = T_w_b_ * T_prev_cur;
  last_t_s_ = t_s;
  previous_b_ = slots_b;
  step.T_w_b = T_w_b_;
  return step;
}

}  // namespace vipsodom::perception
