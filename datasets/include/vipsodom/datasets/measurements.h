// Raw sensor samples shared by the dataset readers, the simulator and the estimators.
// Kept deliberately small: a sample is a timestamp plus the quantities the sensor reports,
// in SI units and in the frame the sensor measures in (body = IMU frame for the IMU).
#pragma once

#include <Eigen/Core>

namespace vipsodom::datasets {

// One IMU reading: angular rate (rad/s) and specific force (m/s^2) in the body (IMU) frame.
struct ImuSample {
  double t = 0.0;  // seconds
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();
};

// One wheel-speed-sensor reading: signed speed of the measured wheel along its rolling
// direction (m/s).
struct WheelSample {
  double t = 0.0;  // seconds
  double speed = 0.0;
};

}  // namespace vipsodom::datasets
