// Simulated BEV frames with exact marking-point and slot labels (lot1, the car 3.2 m in front
// of every fifth slot's entrance), shared by the classical and the learned detector's tests.
#pragma once

#include "vipsodom/perception/detection_metrics.h"
#include "vipsodom/perception/slot_detector.h"

namespace vipsodom::perception {

// Scores `detector` on the frames (defined in test_slot_detector.cpp); `frames` receives
// the number of frames scored.
DetectionMetrics simulatedBevFrameMetrics(const SlotDetector& detector, int* frames);

}  // namespace vipsodom::perception
