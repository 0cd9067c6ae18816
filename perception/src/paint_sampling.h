// Nearest-pixel samples of the marking images along rays, shared by the line and the
// junction stages of the classical slot detector (internal header).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <opencv2/core.hpp>

namespace vipsodom::perception::detail {

inline bool pixelOf(const cv::Mat& image, const Eigen::Vector2d& q, int& x, int& y) {
  x = static_cast<int>(std::lround(q.x()));
  y = static_cast<int>(std::lround(q.y()));
  return x >= 0 && y >= 0 && x < image.cols && y < image.rows;
}

// Whether the CV_8U mask is set at the pixel nearest to q (false outside the image).
inline bool maskAt(const cv::Mat& mask, const Eigen::Vector2d& q) {
  int x, y;
  return pixelOf(mask, q, x, y) && mask.at<uchar>(y, x) != 0;
}

// The grey level at the pixel nearest to q, where it has image content.
inline bool greyAt(const cv::Mat& gray, const cv::Mat& valid, const Eigen::Vector2d& q,
                   double& value) {
  int x, y;
  if (!pixelOf(gray, q, x, y) || !valid.at<uchar>(y, x)) return false;
  value = gray.at<uchar>(y, x);
  return true;
}

// Length of paint along a ray from `origin` in direction `dir` on the mask: where the last
// paint pixel lies before more than `max_gap` pixels without paint (or the image ends).
inline double paintRun(const cv::Mat& mask, const Eigen::Vector2d& origin,
                       const Eigen::Vector2d& dir, double max_gap, double max_length) {
  double last = 0.0;
  for (double t = 0.0; t <= max_length && t - last <= max_gap; t += 1.0) {
    int x, y;
    if (!pixelOf(mask, origin + t * dir, x, y)) break;
    if (mask.at<uchar>(y, x)) last = t;
  }
  return last;
}

// Fraction of the 1 px steps from `start` along `dir` (length `length`) where the grey image
// is a ridge: brighter by more than 2 grey levels than both flanks at `flank` from the
// centre. Faint paint is still a ridge where it has dropped out of the paint mask. Steps
// without image content (at the centre or a flank) count as no ridge; 1 for length <= 0,
// 0 for a stretch shorter than one step.
inline double ridgeFraction(const cv::Mat& gray, const cv::Mat& valid, const Eigen::Vector2d& start,
                            const Eigen::Vector2d& dir, double length, double flank) {
  if (length <= 0.0) return 1.0;
  const Eigen::Vector2d n(-dir.y(), dir.x());
  int ridges = 0, samples = 0;
  for (double t = 0.5; t < length; t += 1.0) {
    const Eigen::Vector2d c = start + t * dir;
    double vc, vl, vr;
    ++samples;
    if (!greyAt(gray, valid, c, vc) || !greyAt(gray, valid, c + flank * n, vl) ||
        !greyAt(gray, valid, c - flank * n, vr))
      continue;
    ridges += vc > vl + 2.0 && vc > vr + 2.0;
  }
  return samples > 0 ? static_cast<double>(ridges) / samples : 0.0;
}

// Middle of the plateau around the (first) maximum of values[0..n): the run of neighbours of
// the maximum that reach at least keep_fraction of it, as a fractional index. A wide target
// (a stem's fan of rays, a separator under a sliding test) scores its maximum at several
// neighbouring samples; the middle is its centre, the first maximum only its edge.
inline double plateauMiddle(const double* values, int n, double keep_fraction) {
  int best = 0;
  for (int k = 1; k < n; ++k)
    if (values[k] > values[best]) best = k;
  const double keep = keep_fraction * values[best] - 1e-9;
  int lo = best, hi = best;
  while (lo > 0 && values[lo - 1] >= keep) --lo;
  while (hi + 1 < n && values[hi + 1] >= keep) ++hi;
  return 0.5 * (lo + hi);
}

}  // namespace vipsodom::perception::detail
