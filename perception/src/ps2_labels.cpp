#include "vipsodom/perception/ps2_labels.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <stdexcept>

namespace vipsodom::perception {

namespace {

struct Box {
  double x1, y1, x2, y2;
  int cls;
};

Box parseBox(const std::string& text, const std::string& where) {
  Box b{};
  char c1 = 0, c2 = 0, c3 = 0, c4 = 0;
  std::istringstream in(text);
  if (!(in >> b.x1 >> c1 >> b.y1 >> c2 >> b.x2 >> c3 >> b.y2 >> c4 >> b.cls) || c1 != ',' ||
      c2 != ',' || c3 != ',' || c4 != ',' || !(in >> std::ws).eof())
    throw std::runtime_error(where + ": expected a box 'x1,y1,x2,y2,cls', got '" + text + "'");
  if (b.cls < 0 || b.cls > 3)
    throw std::runtime_error(where + ": box class must be 0 (point) or 1/2/3 (slot), got " +
                             std::to_string(b.cls));
  if (b.x2 < b.x1 || b.y2 < b.y1)
    throw std::runtime_error(where + ": box '" + text + "' has x2 < x1 or y2 < y1");
  return b;
}

// The two labelled points that a slot box spans: inside the box, at diagonal corners of a
// rectangle whose four margins to the box are as equal as possible.
bool pairForSlot(const Box& box, const std::vector<Eigen::Vector2d>& points,
                 std::array<Eigen::Vector2d, 2>& pair) {
  double best = std::numeric_limits<double>::infinity();
  const double slack = 2.0;
  for (size_t i = 0; i < points.size(); ++i) {
    for (size_t j = i + 1; j < points.size(); ++j) {
      const Eigen::Vector2d& a = points[i];
      const Eigen::Vector2d& b = points[j];
      const double margins[4] = {std::min(a.x(), b.x()) - box.x1, box.x2 - std::max(a.x(), b.x()),
                                 std::min(a.y(), b.y()) - box.y1, box.y2 - std::max(a.y(), b.y())};
      const auto [lo, hi] = std::minmax_element(margins, margins + 4);
      if (*lo < -slack) continue;
      const double spread = *hi - *lo;
      if (spread < best) {
        best = spread;
        pair = {a, b};
      }
    }
  }
  // A spread beyond a few pixels means the box does not match any labelled pair.
  return best < 12.0;
}

}  // namespace

std::vector<Ps2LabelledImage> readPs2Annotations(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw std::runtime_error(path + ": cannot open annotation file");
  std::vector<Ps2LabelledImage> images;
  std::string line;
  int line_number = 0;
  while (std::getline(file, line)) {
    ++line_number;
    std::istringstream in(line);
    Ps2LabelledImage image;
    if (!(in >> image.file_name)) continue;  // blank line
    const std::string where = path + ":" + std::to_string(line_number);
    std::vector<Box> slots;
    std::string token;
    while (in >> token) {
      const Box b = parseBox(token, where);
      if (b.cls == 0)
        image.truth.marking_points_px.emplace_back(0.5 * (b.x1 + b.x2), 0.5 * (b.y1 + b.y2));
      else
        slots.push_back(b);
    }
    for (const Box& b : slots) {
      std::array<Eigen::Vector2d, 2> pair;
      if (!pairForSlot(b, image.truth.marking_points_px, pair)) {
        std::ostringstream msg;
        msg << where << ": slot box " << b.x1 << "," << b.y1 << "," << b.x2 << "," << b.y2
            << " does not span two labelled marking points of " << image.file_name;
        throw std::runtime_error(msg.str());
      }
      image.truth.slot_entrances_px.push_back(pair);
      image.slot_classes.push_back(b.cls);
    }
    images.push_back(std::move(image));
  }
  return images;
}

DetectionMetrics evaluateOnPs2Folder(const SlotDetector& detector, const std::string& folder,
                                     double image_extent_m) {
  DetectionMetrics metrics;
  for (const Ps2LabelledImage& labelled : readPs2Annotations(folder + "/annotations.txt")) {
    const std::string path = folder + "/" + labelled.file_name;
    const cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
    if (image.empty()) throw std::runtime_error(path + ": cannot read image");
    metrics.add(detector.detect(image, image_extent_m / image.cols), labelled.truth,
                pointTolerancePx(image.cols));
  }
  return metrics;
}

}  // namespace vipsodom::perception
