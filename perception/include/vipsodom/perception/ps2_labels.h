// Reader of PS2.0-style annotation files (as in ../shared/data/ps2-sample/annotations.txt):
// one line per image, `NAME box box ...`, each box `x1,y1,x2,y2,cls` in pixels. cls 0 is a
// marking point drawn as a box around it (the point is the box centre); cls 1/2/3 is a slot
// entrance (right/acute/obtuse angle) whose box spans its two entrance marking points.
//
// The slot boxes in the sample are the bounding box of the two points grown by a constant
// margin (40 px), so the reader pairs each slot box with the two labelled marking points
// inside it whose bounding box has the most uniform margin to the slot box.
#pragma once

#include <string>
#include <vector>

#include "vipsodom/perception/detection_metrics.h"

namespace vipsodom::perception {

struct Ps2LabelledImage {
  std::string file_name;
  SlotGroundTruth truth;
  std::vector<int> slot_classes;  // 1 right angle, 2 acute, 3 obtuse; per slot entrance
};

// Throws std::runtime_error naming the file and line on unreadable or malformed input.
std::vector<Ps2LabelledImage> readPs2Annotations(const std::string& path);

// Runs `detector` on every labelled image of a PS2.0-style folder (`folder`/annotations.txt
// and the images it names; PS2.0 images cover 10 m) and scores it with the PS2.0 rule (10 px
// at 600 px). Throws std::runtime_error naming a missing or unreadable file.
DetectionMetrics evaluateOnPs2Folder(const SlotDetector& detector, const std::string& folder,
                                     double image_extent_m = 10.0);

}  // namespace vipsodom::perception
