// Extraction of painted ground markings (bright lines on darker ground) from a BEV image:
// the brightness above a local median of the ground (a top-hat) marks paint, a threshold on
// the contrast relative to the local ground brightness makes it work in shadow and in sun,
// and the centre lines of the remaining strokes become line segments.
#pragma once

#include <yaml-cpp/yaml.h>
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace vipsodom::perception {

struct MarkingLineOptions {
  // Window of the median that estimates the ground brightness around the paint; several
  // line widths (painted lines are 10-20 cm wide).
  double ground_window_m = 0.8;
  // Paint must be this much brighter than the ground, relative to the ground brightness
  // (illumination invariant) and in absolute grey levels (rejects sensor noise in the dark).
  double min_relative_contrast = 0.10;
  double min_absolute_contrast = 12.0;
  // Hysteresis: pixels above this fraction of both thresholds count as paint where they are
  // connected to pixels above the thresholds (faded paint continuing a line); 1 disables.
  double weak_contrast_factor = 1.0;
  // Stroke width limits for a segment to count as a painted line.
  double min_line_width_m = 0.04;
  double max_line_width_m = 0.32;
  // Segment extraction on the stroke centre lines.
  double min_segment_length_m = 0.25;
  // Shorter pieces down to this length are kept as stubs: the short arm of a T or L mark,
  // which thins to a short skeleton. Junction detection pairs a stub only with a long line.
  double min_stub_length_m = 0.15;
  double max_line_gap_m = 0.10;
  // Collinear pieces closer than these are merged into one segment.
  double merge_angle_deg = 6.0;
  double merge_offset_m = 0.10;
  double merge_gap_m = 0.35;
  // Minimum fraction of a segment's centre line that lies on paint.
  double min_coverage = 0.85;
  // Paint is brighter than the ground on both sides: this fraction of a segment's
  // cross-sections must be ridges (both flanks darker, the smaller rise at least a third of
  // the larger); a one-sided edge has none.
  double min_flank_balance = 0.3;
  // Stems found on the paint beside each line (see findStems in marking_lines.cpp): paint
  // that leaves a line's stroke for at least this far becomes a segment too, for the short,
  // thick stems that thinning loses or bends; 0 disables.
  double min_stem_length_m = 0.3;

  // Reads the keys present in `node`; unknown keys throw naming `context`.
  static MarkingLineOptions fromYaml(const YAML::Node& node, const std::string& context);
};

// A painted line's centre line in BEV pixels.
struct MarkingLineSegment {
  Eigen::Vector2d p0 = Eigen::Vector2d::Zero();
  Eigen::Vector2d p1 = Eigen::Vector2d::Zero();
  double width_px = 0.0;           // mean stroke width
  double relative_contrast = 0.0;  // mean (paint - ground) / ground
  double coverage = 0.0;           // fraction of the centre line on paint
  double flank_balance = 0.0;      // fraction of cross-sections darker on both flanks
  bool is_stub = false;            // shorter than min_segment_length_m

  double length() const { return (p1 - p0).norm(); }
  Eigen::Vector2d direction() const { return (p1 - p0).normalized(); }
};

// Intermediate images of the extraction, kept for refinement and debugging.
struct MarkingImages {
  cv::Mat gray;      // CV_8U
  cv::Mat tophat;    // CV_32F, paint brightness above the local ground
  cv::Mat relative;  // CV_32F, tophat / ground brightness
  cv::Mat mask;      // CV_8U 0/255, pixels that belong to painted strokes
  cv::Mat valid;     // CV_8U 0/255, pixels with image content (not the black ego area)
};

MarkingImages extractMarkingImages(const cv::Mat& bev_image, double metres_per_pixel,
                                   const MarkingLineOptions& options);

std::vector<MarkingLineSegment> extractMarkingLines(const MarkingImages& images,
                                                    double metres_per_pixel,
                                                    const MarkingLineOptions& options);

// One-pixel-wide centre lines of a binary mask (Zhang-Suen thinning); exposed for tests.
cv::Mat thinBinaryMask(const cv::Mat& mask);

}  // namespace vipsodom::perception
