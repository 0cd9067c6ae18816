// Analytic trajectories with exact IMU and wheel signals for the imu_wss tests.
//
// VehicleTrajectory: planar car whose rear-right wheel point follows a smooth sinusoidal
// path and whose wheel frame x axis is the direction of travel (non-holonomic: no lateral or
// vertical wheel velocity); the body (IMU) frame sits at the lever arm -p_b_o from it.
// FlyingTrajectory: full 3-D sinusoidal position and ZYX-Euler attitude; its wheel-frame
// velocity is general (3-vector), for the pseudo-measurement form of the preintegration.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "vipsodom/factors/imu_wss_preintegration.h"
#include "vipsodom/graph/key.h"
#include "vipsodom/graph/values.h"
#include "vipsodom/graph/variable_types.h"

namespace vipsodom::factors::test {

inline Eigen::Matrix3d hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

inline Eigen::Matrix3d rotZ(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// Kinematic state of the body frame and its exact sensor signals.
struct TruthSample {
  Eigen::Matrix3d R_w_b;
  Eigen::Vector3d p_w_b;
  Eigen::Vector3d v_w;
  Eigen::Vector3d gyro;        // ω in b
  Eigen::Vector3d accel;       // specific force in b: R_w_bᵀ (a_w − g)
  Eigen::Vector3d velocity_o;  // wheel point velocity in the wheel frame o
};

inline Pose3 toPose(const TruthSample& s) { return Pose3(Eigen::Quaterniond(s.R_w_b), s.p_w_b); }

// Shared helpers to turn a trajectory into samples.
template <class Trajectory>
std::vector<ImuMeasurement> imuSamples(const Trajectory& traj, double t0, double t1, double rate) {
  std::vector<ImuMeasurement> out;
  const int n = static_cast<int>(std::lround((t1 - t0) * rate));
  for (int k = 0; k <= n; ++k) {
    const double t = t0 + k / rate;
    const TruthSample s = traj.at(t);
    out.push_back({t, s.gyro, s.accel});
  }
  return out;
}
template <class Trajectory>
std::vector<WheelSpeedMeasurement> wheelSpeeds(const Trajectory& traj, double t0, double t1,
                                               double rate) {
  std::vector<WheelSpeedMeasurement> out;
  const int n = static_cast<int>(std::lround((t1 - t0) * rate));
  for (int k = 0; k <= n; ++k) {
    const double t = t0 + k / rate;
    out.push_back({t, traj.at(t).velocity_o.x()});
  }
  return out;
}
template <class Trajectory>
std::vector<WheelVelocityMeasurement> wheelVelocities(const Trajectory& traj, double t0, double t1,
                                                      double rate) {
  std::vector<WheelVelocityMeasurement> out;
  const int n = static_cast<int>(std::lround((t1 - t0) * rate));
  for (int k = 0; k <= n; ++k) {
    const double t = t0 + k / rate;
    out.push_back({t, traj.at(t).velocity_o});
  }
  return out;
}

struct VehicleTrajectory {
  Eigen::Vector3d gravity_w{0.0, 0.0, -9.81};
  WheelExtrinsics wheel;  // rear-right wheel; R_b_o must be a rotation about z
  double speed = 1.5;     // mean forward speed (m/s)
  double surge = 0.3;     // amplitude of the forward speed oscillation (m/s)
  double surge_rate = 0.6;
  double sway = 0.6;  // amplitude of the lateral excursion (m)
  double sway_rate = 0.5;
  double wheel_yaw = 0.0;  // yaw of R_b_o

  VehicleTrajectory() {
    wheel.p_b_o = Eigen::Vector3d(-1.3, -0.8, -0.35);
    setWheelYaw(0.02);
  }
  void setWheelYaw(double yaw) {
    wheel_yaw = yaw;
    wheel.R_b_o = rotZ(yaw);
  }

  TruthSample at(double t) const {
    // Wheel point path and its derivatives up to the third.
    const double w1 = surge_rate, w2 = sway_rate;
    const double x1 = speed + surge * std::cos(w1 * t);
    const double x2 = -surge * w1 * std::sin(w1 * t);
    const double x3 = -surge * w1 * w1 * std::cos(w1 * t);
    const double x0 = speed * t + surge / w1 * std::sin(w1 * t);
    const double y0 = sway * std::sin(w2 * t);
    const double y1 = sway * w2 * std::cos(w2 * t);
    const double y2 = -sway * w2 * w2 * std::sin(w2 * t);
    const double y3 = -sway * w2 * w2 * w2 * std::cos(w2 * t);
    // Heading of travel ψ = atan2(ẏ, ẋ) and its derivatives.
    const double den = x1 * x1 + y1 * y1;
    const double num = x1 * y2 - y1 * x2;
    const double psi = std::atan2(y1, x1);
    const double psi1 = num / den;
    const double num1 = x1 * y3 - y1 * x3;
    const double den1 = 2.0 * (x1 * x2 + y1 * y2);
    const double psi2 = (num1 * den - num * den1) / (den * den);

    const Eigen::Vector3d p_o(x0, y0, 0.0), v_o_w(x1, y1, 0.0), a_o_w(x2, y2, 0.0);
    const Eigen::Vector3d omega(0.0, 0.0, psi1), omega_dot(0.0, 0.0, psi2);
    TruthSample s;
    s.R_w_b = rotZ(psi - wheel_yaw);  // R_w_o = R_w_b R_b_o has x along the travel
    s.p_w_b = p_o - s.R_w_b * wheel.p_b_o;
    s.v_w = v_o_w - s.R_w_b * hat(omega) * wheel.p_b_o;
    const Eigen::Vector3d a_w =
        a_o_w - s.R_w_b * (hat(omega) * hat(omega) + hat(omega_dot)) * wheel.p_b_o;
    s.gyro = omega;
    s.accel = s.R_w_b.transpose() * (a_w - gravity_w);
    s.velocity_o = (s.R_w_b * wheel.R_b_o).transpose() * v_o_w;  // = (|ẋ|, 0, 0)
    return s;
  }
};

struct FlyingTrajectory {
  Eigen::Vector3d gravity_w{0.0, 0.0, -9.81};
  WheelExtrinsics wheel;
  FlyingTrajectory() {
    wheel.p_b_o = Eigen::Vector3d(-1.2, -0.7, -0.3);
    wheel.R_b_o = (Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(-0.03, Eigen::Vector3d::UnitY()))
                      .toRotationMatrix();
  }

  TruthSample at(double t) const {
    // Position: p = A sin(w t + phase) per axis, plus a constant drift.
    const Eigen::Vector3d amp(0.6, 0.4, 0.15), w(0.45, 0.55, 0.65), ph(0.1, 0.4, 0.9);
    const Eigen::Vector3d drift(1.0, 0.3, 0.0);
    Eigen::Vector3d p, v, a;
    for (int k = 0; k < 3; ++k) {
      p(k) = amp(k) * std::sin(w(k) * t + ph(k)) + drift(k) * t;
      v(k) = amp(k) * w(k) * std::cos(w(k) * t + ph(k)) + drift(k);
      a(k) = -amp(k) * w(k) * w(k) * std::sin(w(k) * t + ph(k));
    }
    // Attitude: ZYX Euler angles (yaw ψ, pitch θ, roll φ), each a sinusoid.
    const double psi = 0.3 + 0.5 * std::sin(0.3 * t), psi1 = 0.15 * std::cos(0.3 * t);
    const double th = 0.1 * std::sin(0.5 * t + 0.2), th1 = 0.05 * std::cos(0.5 * t + 0.2);
    const double phi = 0.15 * std::sin(0.45 * t + 1.0), phi1 = 0.0675 * std::cos(0.45 * t + 1.0);
    TruthSample s;
    s.R_w_b = (Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ()) *
               Eigen::AngleAxisd(th, Eigen::Vector3d::UnitY()) *
               Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitX()))
                  .toRotationMatrix();
    // Body rates of R = Rz(ψ) Ry(θ) Rx(φ).
    s.gyro = Eigen::Vector3d(phi1 - psi1 * std::sin(th),
                             th1 * std::cos(phi) + psi1 * std::sin(phi) * std::cos(th),
                             -th1 * std::sin(phi) + psi1 * std::cos(phi) * std::cos(th));
    s.p_w_b = p;
    s.v_w = v;
    s.accel = s.R_w_b.transpose() * (a - gravity_w);
    s.velocity_o = wheel.R_b_o.transpose() * (s.R_w_b.transpose() * v + s.gyro.cross(wheel.p_b_o));
    return s;
  }
};

inline Values truthValues(const TruthSample& si, const TruthSample& sj, const Eigen::Vector3d& ba_i,
                          const Eigen::Vector3d& bg_i, const Eigen::Vector3d& ba_j,
                          const Eigen::Vector3d& bg_j) {
  Values values;
  values.insert(X(0), toPose(si));
  values.insert(V(0), SpeedBias{si.v_w, ba_i, bg_i});
  values.insert(X(1), toPose(sj));
  values.insert(V(1), SpeedBias{sj.v_w, ba_j, bg_j});
  return values;
}

}  // namespace vipsodom::factors::test
