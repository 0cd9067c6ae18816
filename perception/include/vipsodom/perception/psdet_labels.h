// Reader of PSDet marking-point labels (as in ../shared/data/psdet/): one LabelMe XML per
// image listing the slot-entrance marking points as <pt><x>..</x><y>..</y></pt> in the
// frame given by <imagesize><nrows>..</nrows><ncols>..</ncols></imagesize> (192x600 also for
// the 96x300 images), so the points are scaled to the image they label. Points only: PSDet
// has no direction, shape or slot pairing, so the returned truth has no slot entrances.
#pragma once

#include <string>

#include "vipsodom/perception/detection_metrics.h"

namespace vipsodom::perception {

// The labelled points of `xml_path` in the pixels of an image of `image_cols` x
// `image_rows` (pixel centres at integers in both frames). Throws std::runtime_error naming
// the file when it cannot be read or has no <imagesize>.
SlotGroundTruth readPsdetLabels(const std::string& xml_path, int image_cols, int image_rows);

}  // namespace vipsodom::perception
