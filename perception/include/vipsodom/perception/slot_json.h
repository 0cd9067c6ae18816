// Reader for slot.json: real parking-slot detections of a surround-view vehicle (the
// public cshang412/BEV_parkingSlot recording kept in ../shared/data/surround-rig/).
//
// Layout: {"frame": [{"timestamp_us": int, "slots": [[slot, ...]]}, ...]}, each slot
// {"parkability": 0|1, "points": [4 × {"x", "y", "z", "visibility": 0|1, "scores"}]} in the
// vehicle frame (x forward, y left, origin on the ground below the rear axle), metres.
// The file's point order is p0, p1, p2, p3 around the polygon with the entrance pair at
// p0 and p3 (these are the visible ones in ~80 % of the slots; p1, p2 are the far end).
// There is no ego pose in the file.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vipsodom/perception/parking_slot.h"

namespace vipsodom::perception {

struct SlotJsonFrame {
  std::int64_t timestamp_us = 0;
  double t_s = 0.0;                 // timestamp_us · 1e-6
  std::vector<MetricSlot> slots_b;  // vehicle frame
};

// Converts to the MetricSlot convention: corners = (p0, p3, p2, p1), i.e. entrance pair
// first and a simple polygon; corner_visible from "visibility"; confidence = mean score
// of the two entrance points; occupancy vacant if parkability = 1, else occupied; type
// perpendicular (the file has no type); z (a constant 0.393 m in the recording) dropped.
// Throws std::runtime_error if the file cannot be read or parsed, std::invalid_argument
// naming the frame/slot index and the missing or malformed field.
std::vector<SlotJsonFrame> readSlotJson(const std::string& path);

}  // namespace vipsodom::perception
