// The default, classical parking-slot detector (no learned weights):
//   1. marking lines: top-hat + relative-contrast threshold, thinning, Hough segments;
//   2. marking points: T/L/cross junctions of those lines, refined to sub-pixel;
//   3. slots: pairs of marking points whose distance fits an entrance-width prior
//      (perpendicular/angled ~2.5 m, parallel ~6 m), with no third marking point between
//      them, whose separating lines leave both points towards the same side (the depth
//      direction; its angle to the entrance gives the type);
//   4. slot rows: one slot width beyond each detected slot, a junction the first stages
//      missed is accepted where the paint confirms it (faint separator, entrance bar);
//   5. occupancy from the texture inside the slot, visibility per corner.
// All sizes are in metres and converted with the image scale, so any BEV resolution works.
//
// YAML (every key optional):
//   detector:
//     type: classical
//     confidence_threshold: 0.5
//     lines:  {ground_window_m: 0.8, ...}       # MarkingLineOptions
//     points: {min_junction_angle_deg: 30, ...} # MarkingPointOptions
//     slots:  {perpendicular_min_entrance_m: 1.9, ...}  # SlotInferenceOptions
#pragma once

#include <yaml-cpp/yaml.h>
#include <string>

#include "vipsodom/perception/marking_lines.h"
#include "vipsodom/perception/marking_points.h"
#include "vipsodom/perception/slot_detector.h"

namespace vipsodom::perception {

struct MarkingStages {
  MarkingImages images;
  std::vector<MarkingLineSegment> lines;
};

struct SlotInferenceOptions {
  // Entrance widths accepted for perpendicular/angled slots (measured perpendicular to the
  // depth direction) and for parallel slots.
  double perpendicular_min_entrance_m = 1.9;
  double perpendicular_max_entrance_m = 3.6;
  double parallel_min_entrance_m = 4.5;
  double parallel_max_entrance_m = 7.5;
  // Depth of the far corners (they are rarely visible in a BEV).
  double perpendicular_depth_m = 5.0;
  double parallel_depth_m = 2.5;
  // A parallel slot's side lines (painted, from the entrance points) are at most this long.
  double parallel_max_side_m = 4.0;
  // Both entrance points need a branch within this of the entrance direction (the painted
  // entrance line of T and L marks); 0 disables the check.
  double entrance_branch_tolerance_deg = 15.0;
  // Depth directions within this of 90 deg to the entrance make a right-angle slot.
  double right_angle_tolerance_deg = 12.0;
  // Slots whose depth direction is closer to the entrance than this are rejected.
  double min_slot_angle_deg = 30.0;
  // The two separating lines must agree in direction to within this.
  double max_depth_disagreement_deg = 20.0;
  // A third marking point closer than this to the entrance segment suppresses the pair.
  double third_point_distance_m = 0.4;
  // Occupancy: mean gradient magnitude inside the slot (grey levels per pixel, paint
  // excluded) above which it is occupied; below occupied_fraction of the slot visible
  // it is unknown.
  double occupied_gradient = 9.0;
  double min_visible_fraction = 0.3;
  // Slot context: points down to this confidence are paired into slots; a point that is an
  // entrance corner of a slot gains paired_point_bonus, one that is not is scaled by
  // unpaired_point_factor (texture junctions rarely form slot-shaped pairs).
  double pairing_min_point_confidence = 0.3;
  double paired_point_bonus = 0.3;
  double unpaired_point_factor = 0.7;
  // Slot rows: perpendicular and angled slots come in rows of equal width along one entrance
  // line. One slot width beyond each end of a detected slot's entrance, a marking point the
  // junction stage missed (a separating line faded, in shadow or half hidden) is looked for
  // within +-row_search_m along the entrance: it is accepted when a separating line parallel
  // to the slot's leaves it and the entrance line's bar runs from it towards the slot, each
  // faint paint (grey ridges, flanks at row_flank_m from the centre) along at least
  // row_min_ridge_fraction of row_separator_m (entrance lines are often painted only near
  // the junctions). One step only, from confident slots; the new point's confidence is the
  // separator's ridge fraction. 0 for row_separator_m disables. Defaults chosen on the
  // simulated frames only; on the real sample no value tried (0.2-0.5 m, fractions
  // 0.6-0.8, flanks 0.1-0.2 m) lowers recall or precision, most raise recall.
  double row_separator_m = 0.3;
  double row_search_m = 0.25;
  double row_flank_m = 0.15;
  double row_min_ridge_fraction = 0.6;

  static SlotInferenceOptions fromYaml(const YAML::Node& node, const std::string& context);
};

struct ClassicalSlotDetectorOptions {
  double confidence_threshold = 0.5;
  MarkingLineOptions lines;
  MarkingPointOptions points;
  SlotInferenceOptions slots;

  static ClassicalSlotDetectorOptions fromYaml(const YAML::Node& node, const std::string& context);
};

class ClassicalSlotDetector : public SlotDetector {
 public:
  explicit ClassicalSlotDetector(ClassicalSlotDetectorOptions options = {});
  std::string type() const override { return "classical"; }
  const ClassicalSlotDetectorOptions& options() const { return options_; }

  // Stages 1 (paint images) and 2's input (marking-line segments) as detect() computes
  // them, for inspection, drawing and tests.
  MarkingStages markingStages(const cv::Mat& bev_image, double metres_per_pixel) const;

 protected:
  SlotDetectionResult detectCandidates(const cv::Mat& bev_image,
                                       double metres_per_pixel) const override;

 private:
  ClassicalSlotDetectorOptions options_;
};

// Marking points predicted from slot rows (see SlotInferenceOptions::row_separator_m): one
// slot width beyond either end of each perpendicular or angled slot in `slots`, where no
// point of `points` is, and where the paint confirms it.
std::vector<MarkingPoint> completeSlotRows(const std::vector<SlotDetection>& slots,
                                           const std::vector<MarkingPoint>& points,
                                           const MarkingImages& images, double metres_per_pixel,
                                           const SlotInferenceOptions& options);

// Slot inference from marking points (stage 3-4), exposed for tests. `points` should be the
// confident ones; `images` supplies the appearance for occupancy and visibility.
// If `slots_per_point` is given it receives, per input point, the number of returned slots
// that use it as an entrance corner.
std::vector<SlotDetection> inferSlots(const std::vector<MarkingPoint>& points,
                                      const MarkingImages& images, double metres_per_pixel,
                                      const SlotInferenceOptions& options,
                                      std::vector<int>* slots_per_point = nullptr);

}  // namespace vipsodom::perception
