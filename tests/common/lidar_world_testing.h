// Hand-built worlds for the LiDAR tests (ray casting, LOAM features, A-LOAM): boxes of the
// simulator's LotWorld placed by centre and half size.
#pragma once

#include <memory>

#include "vipsodom/datasets/lot_world.h"

namespace vipsodom::testing {

// An axis-aligned box standing on the floor, from z = 0 to `height`.
inline datasets::WorldBox floorBox(datasets::BoxKind kind, double center_x, double center_y,
                                   double half_x, double half_y, double height) {
  datasets::WorldBox box;
  box.kind = kind;
  box.center = {center_x, center_y};
  box.half_size = {half_x, half_y};
  box.z_min = 0.0;
  box.z_max = height;
  return box;
}

// Four 1 m thick walls just outside [0, size_x] × [0, size_y], `height` tall, overlapping at the
// corners so that no ray escapes between them.
inline void addEnclosingWalls(datasets::LotWorld& world, double size_x, double size_y,
                              double height) {
  using datasets::BoxKind;
  world.boxes.push_back(floorBox(BoxKind::kWall, -0.5, size_y / 2, 0.5, size_y / 2 + 1, height));
  world.boxes.push_back(
      floorBox(BoxKind::kWall, size_x + 0.5, size_y / 2, 0.5, size_y / 2 + 1, height));
  world.boxes.push_back(floorBox(BoxKind::kWall, size_x / 2, -0.5, size_x / 2 + 1, 0.5, height));
  world.boxes.push_back(
      floorBox(BoxKind::kWall, size_x / 2, size_y + 0.5, size_x / 2 + 1, 0.5, height));
}

}  // namespace vipsodom::testing
