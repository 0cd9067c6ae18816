// Preview pictures of a simulation, for people to check that it looks like a garage:
// a top view of the lot and a contact sheet of BEV frames and front-camera feature frames.
#pragma once

#include <opencv2/core.hpp>

#include "vipsodom/datasets/simulator.h"

namespace vipsodom::datasets {

// Top view: floor, paint, slots (green vacant, red occupied, the target slot outlined in
// yellow), walls/pillars/cars, landmarks (dots coloured by kind), the driven path (blue
// forward, orange reverse) with start (circle) and end (square). `px_per_m` sets the scale.
cv::Mat renderLotTopView(const Simulation& sim, double px_per_m = 20.0);

// Contact sheet: `count` BEV frames evenly spread over the run (with the ground-truth slot
// corners drawn: entrance corners cyan, far corners magenta, hidden corners hollow), and the
// front-camera feature positions of the same instants on a dark canvas of the image size.
cv::Mat renderContactSheet(const Simulation& sim, int count = 6);

}  // namespace vipsodom::datasets
