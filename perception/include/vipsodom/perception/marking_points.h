// Marking points (the T/L/cross junctions of painted lines that mark slot entrances) from
// the marking-line segments: pairs of non-parallel segments whose centre lines meet inside
// or at the end of both, with the junction refined to sub-pixel accuracy on the paint.
#pragma once

#include <yaml-cpp/yaml.h>
#include <string>
#include <vector>

#include "vipsodom/perception/marking_lines.h"
#include "vipsodom/perception/slot_detector.h"

namespace vipsodom::perception {

struct MarkingPointOptions {
  double min_junction_angle_deg = 30.0;
  // The junction counts as at a segment's end when it is this close to the end point, and
  // may lie beyond the end by at most max_gap_m (paint junctions are often broken).
  double end_tolerance_m = 0.20;
  double max_gap_m = 0.35;
  // Longer gaps, up to max_bridged_gap_m, count when the gap is faint paint: at least
  // min_bridge_ridge_fraction of it brighter than the ground on both flanks (paint that
  // fades at a corner drops out of the paint mask first). 0 disables.
  double max_bridged_gap_m = 0.6;
  double min_bridge_ridge_fraction = 0.7;
  // Lengths (from the junction) that give full confidence to the longest and the shortest
  // branch; shorter branches lower it.
  double full_long_branch_m = 1.5;
  double full_short_branch_m = 0.45;
  // Relative contrast that gives full confidence.
  double full_contrast = 0.35;
  // Ridge fraction (MarkingLineSegment::flank_balance) of the weaker line that gives full
  // confidence; 0 disables the factor.
  double full_ridge_fraction = 1.0;
  // A stub segment (MarkingLineSegment::is_stub) joins only a line at least this long.
  double min_stub_partner_length_m = 1.0;
  // Compact T marks: a three-branch junction whose every branch is paint for at least
  // compact_min_branch_m (on the mask from the junction, gaps up to compact_max_gap_m) gets
  // full length confidence at full_short_branch_m, also when one line is a stub or shorter
  // than min_stub_partner_length_m; 0 disables.
  double compact_min_branch_m = 0.3;
  double compact_max_gap_m = 0.06;
  // Junctions closer than this to the image border are not reported (their branches
  // towards the border are cut, so the mark's shape is unknown).
  double border_margin_m = 0.4;
  // Junctions closer than this are one marking point (the most confident is kept).
  double nms_radius_m = 0.30;
  // Half size of the window used for the sub-pixel refit of the two lines.
  double refine_window_m = 0.6;

  static MarkingPointOptions fromYaml(const YAML::Node& node, const std::string& context);
};

std::vector<MarkingPoint> findMarkingPoints(const std::vector<MarkingLineSegment>& segments,
                                            const MarkingImages& images, double metres_per_pixel,
                                            const MarkingPointOptions& options);

}  // namespace vipsodom::perception
