// Slab test of a ray against an axis-aligned box (internal to datasets/src): shared by the
// surround fisheye renderer and the LiDAR simulator, which ray cast the same world boxes.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

namespace vipsodom::datasets {

// Ray o + s·r (box frame) against [lo, hi] for s in (1e-6, s_max]. On a hit nearer than s_max
// returns true with the entry distance *s, the face normal axis (0 x, 1 y, 2 z) and its sign.
// A ray starting inside the box does not hit it.
inline bool raySlab(const Eigen::Vector3d& o, const Eigen::Vector3d& r, const Eigen::Vector3d& lo,
                    const Eigen::Vector3d& hi, double s_max, double* s, int* face_axis,
                    double* face_sign) {
  double t0 = 1e-6, t1 = s_max;
  int axis = -1;
  double sign = 0.0;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(r[i]) < 1e-12) {
      if (o[i] < lo[i] || o[i] > hi[i]) return false;
      continue;
    }
    const double inv = 1.0 / r[i];
    double ta = (lo[i] - o[i]) * inv, tb = (hi[i] - o[i]) * inv;
    double entering_sign = -1.0;  // entering through the lo face
    if (ta > tb) {
      std::swap(ta, tb);
      entering_sign = 1.0;
    }
    if (ta > t0) {
      t0 = ta;
      axis = i;
      sign = entering_sign;
    }
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  if (axis < 0) return false;  // the origin is inside the box
  *s = t0;
  *face_axis = axis;
  *face_sign = sign;
  return true;
}

}  // namespace vipsodom::datasets
