#include "vipsodom/perception/slot_detector_classical.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "paint_sampling.h"
#include "slot_detector_yaml_util.h"

namespace vipsodom::perception {

SlotInferenceOptions SlotInferenceOptions::fromYaml(const YAML::Node& node,
                                                    const std::string& context) {
  SlotInferenceOptions o;
  detail::readNumericOptions(node, context,
                             {{"perpendicular_min_entrance_m", &o.perpendicular_min_entrance_m},
                              {"perpendicular_max_entrance_m", &o.perpendicular_max_entrance_m},
                              {"parallel_min_entrance_m", &o.parallel_min_entrance_m},
                              {"parallel_max_entrance_m", &o.parallel_max_entrance_m},
                              {"perpendicular_depth_m", &o.perpendicular_depth_m},
                              {"parallel_depth_m", &o.parallel_depth_m},
                              {"parallel_max_side_m", &o.parallel_max_side_m},
                              {"entrance_branch_tolerance_deg", &o.entrance_branch_tolerance_deg},
                              {"right_angle_tolerance_deg", &o.right_angle_tolerance_deg},
                              {"min_slot_angle_deg", &o.min_slot_angle_deg},
                              {"max_depth_disagreement_deg", &o.max_depth_disagreement_deg},
                              {"third_point_distance_m", &o.third_point_distance_m},
                              {"occupied_gradient", &o.occupied_gradient},
                              {"min_visible_fraction", &o.min_visible_fraction},
                              {"pairing_min_point_confidence", &o.pairing_min_point_confidence},
                              {"paired_point_bonus", &o.paired_point_bonus},
                              {"unpaired_point_factor", &o.unpaired_point_factor},
                              {"row_separator_m", &o.row_separator_m},
                              {"row_search_m", &o.row_search_m},
                              {"row_flank_m", &o.row_flank_m},
                              {"row_min_ridge_fraction", &o.row_min_ridge_fraction}});
  return o;
}

ClassicalSlotDetectorOptions ClassicalSlotDetectorOptions::fromYaml(const YAML::Node& node,
                                                                    const std::string& context) {
  ClassicalSlotDetectorOptions o;
  if (!node || node.IsNull()) return o;
  if (!node.IsMap()) throw std::invalid_argument(context + ": expected a map");
  for (const auto& entry : node) {
    const std::string key = entry.first.as<std::string>();
    if (key == "type") continue;
    if (key == "confidence_threshold") {
      try {
        o.confidence_threshold = entry.second.as<double>();
      } catch (const YAML::Exception&) {
        throw std::invalid_argument(context + ".confidence_threshold: expected a number");
      }
      if (!(o.confidence_threshold >= 0.0 && o.confidence_threshold <= 1.0))
        throw std::invalid_argument(context + ".confidence_threshold: expected a value in [0, 1]");
    } else if (key == "lines") {
      o.lines = MarkingLineOptions::fromYaml(entry.second, context + ".lines");
    } else if (key == "points") {
      o.points = MarkingPointOptions::fromYaml(entry.second, context + ".points");
    } else if (key == "slots") {
      o.slots = SlotInferenceOptions::fromYaml(entry.second, context + ".slots");
    } else {
      throw std::invalid_argument(context + ": unknown key '" + key +
                                  "'; accepted keys: type, confidence_threshold, lines, points, "
                                  "slots");
    }
  }
  return o;
}

namespace {

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// The painted line that leaves a marking point towards `side` of the entrance direction
// (the separating line between slots); returns false when there is none.
bool depthBranch(const MarkingPoint& p, const Eigen::Vector2d& entrance_dir, double side,
                 double max_cos, Eigen::Vector2d& dir, double& length) {
  bool found = false;
  length = 0.0;
  for (size_t k = 0; k < p.branch_directions.size(); ++k) {
    const Eigen::Vector2d& d = p.branch_directions[k];
    if (std::abs(d.dot(entrance_dir)) > max_cos) continue;
    if (side * cross2(entrance_dir, d) <= 0.0) continue;
    const double len = k < p.branch_lengths_px.size() ? p.branch_lengths_px[k] : 1.0;
    if (!found || len > length) {
      dir = d;
      length = len;
      found = true;
    }
  }
  return found;
}

std::vector<cv::Point2f> polygon(const SlotDetection& s) {
  std::vector<cv::Point2f> out;
  for (const Eigen::Vector2d& c : s.corners_px) out.emplace_back(c.x(), c.y());
  return out;
}

double polygonIoU(const SlotDetection& a, const SlotDetection& b) {
  std::vector<cv::Point2f> pa = polygon(a), pb = polygon(b), inter;
  const double area_a = std::abs(cv::contourArea(pa)), area_b = std::abs(cv::contourArea(pb));
  const double area_i = cv::intersectConvexConvex(pa, pb, inter, true);
  const double uni = area_a + area_b - area_i;
  return uni > 0 ? area_i / uni : 0.0;
}

// Texture inside the slot, away from its painted borders: empty asphalt or concrete is
// smooth, a vehicle (stretched by the IPM) is full of edges.
void estimateOccupancy(const MarkingImages& images, const cv::Mat& gradient,
                       const SlotInferenceOptions& options, SlotDetection& slot) {
  const Eigen::Vector2d centre = slot.centerPx();
  std::vector<cv::Point> inner;
  for (const Eigen::Vector2d& c : slot.corners_px) {
    const Eigen::Vector2d q = centre + 0.7 * (c - centre);
    inner.emplace_back(static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y())));
  }
  const double area = std::abs(cv::contourArea(inner));
  cv::Mat region = cv::Mat::zeros(images.gray.size(), CV_8U);
  cv::fillConvexPoly(region, inner, cv::Scalar(255));
  region &= images.valid;
  region &= ~images.mask;
  const int visible = cv::countNonZero(region);
  if (area <= 0 || visible < options.min_visible_fraction * area) {
    slot.occupancy = SlotOccupancy::kUnknown;
    return;
  }
  const double mean_gradient = cv::mean(gradient, region)[0];
  slot.occupancy =
      mean_gradient > options.occupied_gradient ? SlotOccupancy::kOccupied : SlotOccupancy::kVacant;
}

}  // namespace

std::vector<SlotDetection> inferSlots(const std::vector<MarkingPoint>& points,
                                      const MarkingImages& images, double metres_per_pixel,
                                      const SlotInferenceOptions& options,
                                      std::vector<int>* slots_per_point) {
  const double px = 1.0 / metres_per_pixel;
  const double deg = M_PI / 180.0;
  const double max_branch_cos = std::cos(options.min_slot_angle_deg * deg);
  const double right_sin = std::sin(options.right_angle_tolerance_deg * deg);
  const double min_agreement = std::cos(options.max_depth_disagreement_deg * deg);
  const double min_entrance_cos = std::cos(options.entrance_branch_tolerance_deg * deg);
  std::vector<SlotDetection> candidates;
  std::vector<std::pair<size_t, size_t>> candidate_points;
  for (size_t i = 0; i < points.size(); ++i) {
    for (size_t j = i + 1; j < points.size(); ++j) {
      const Eigen::Vector2d a = points[i].position_px, b = points[j].position_px;
      const double length = (b - a).norm();
      if (length < options.perpendicular_min_entrance_m * px ||
          length > options.parallel_max_entrance_m * px)
        continue;
      const Eigen::Vector2d e = (b - a) / length;
      // Third-point suppression: a marking point between the two means they belong to
      // two different slots.
      bool blocked = false;
      const double r = options.third_point_distance_m * px;
      for (size_t k = 0; k < points.size() && !blocked; ++k) {
        if (k == i || k == j) continue;
        const Eigen::Vector2d d = points[k].position_px - a;
        const double t = d.dot(e);
        if (t > 0.0 && t < length && std::abs(cross2(e, d)) < r) blocked = true;
      }
      if (blocked) continue;
      // Depth direction: the separating lines at both ends must go to the same side.
      double best_score = 0.0, side_used = 0.0;
      Eigen::Vector2d da = Eigen::Vector2d::Zero(), db = Eigen::Vector2d::Zero();
      double longest_side = 0.0;
      for (double side : {1.0, -1.0}) {
        Eigen::Vector2d dir_a, dir_b;
        double len_a, len_b;
        if (!depthBranch(points[i], e, side, max_branch_cos, dir_a, len_a)) continue;
        if (!depthBranch(points[j], e, side, max_branch_cos, dir_b, len_b)) continue;
        if (dir_a.dot(dir_b) < min_agreement) continue;
        if (len_a + len_b > best_score) {
          best_score = len_a + len_b;
          side_used = side;
          da = dir_a;
          db = dir_b;
          longest_side = std::max(len_a, len_b);
        }
      }
      if (side_used == 0.0) continue;
      // The entrance line: T and L marks have a painted branch along the entrance at both
      // points (the bar of a T, the arm of an L). A pair without it is two unrelated
      // junctions (a kerb corner and a slot corner, points of two different rows).
      if (options.entrance_branch_tolerance_deg > 0.0) {
        auto alongEntrance = [&](const MarkingPoint& p) {
          for (const Eigen::Vector2d& d : p.branch_directions)
            if (std::abs(d.dot(e)) >= min_entrance_cos) return true;
          return false;
        };
        if (!alongEntrance(points[i]) || !alongEntrance(points[j])) continue;
      }
      const Eigen::Vector2d depth_dir = (da + db).normalized();
      const double sin_angle = std::abs(cross2(e, depth_dir));
      const double width_m = length * sin_angle / px;
      SlotDetection slot;
      double depth_m = options.perpendicular_depth_m;
      if (std::abs(e.dot(depth_dir)) < right_sin) {
        if (width_m >= options.perpendicular_min_entrance_m &&
            width_m <= options.perpendicular_max_entrance_m) {
          slot.type = SlotType::kPerpendicular;
        } else if (width_m >= options.parallel_min_entrance_m &&
                   width_m <= options.parallel_max_entrance_m) {
          // The side lines of a parallel slot end at its back line; lines that go on far
          // beyond are the entrance lines of two rows facing each other across an aisle.
          if (longest_side > options.parallel_max_side_m * px) continue;
          slot.type = SlotType::kParallel;
          depth_m = options.parallel_depth_m;
        } else {
          continue;
        }
      } else {
        if (width_m < options.perpendicular_min_entrance_m ||
            width_m > options.perpendicular_max_entrance_m)
          continue;
        slot.type = SlotType::kAngled;
      }
      // Entrance pair ordered so that the slot lies to the right of corner 0 -> corner 1 in
      // image coordinates (x right, y down), i.e. a clockwise polygon on screen.
      size_t first = i, second = j;
      if (side_used < 0) std::swap(first, second);
      const Eigen::Vector2d p0 = points[first].position_px, p1 = points[second].position_px;
      slot.corners_px = {p0, p1, p1 + depth_m * px * depth_dir, p0 + depth_m * px * depth_dir};
      for (int c = 0; c < 4; ++c) {
        const int x = static_cast<int>(std::lround(slot.corners_px[c].x()));
        const int y = static_cast<int>(std::lround(slot.corners_px[c].y()));
        slot.corner_visible[c] = x >= 0 && y >= 0 && x < images.valid.cols &&
                                 y < images.valid.rows && images.valid.at<uchar>(y, x) != 0;
      }
      const double agreement =
          std::clamp((da.dot(db) - min_agreement) / (1.0 - min_agreement), 0.0, 1.0);
      slot.confidence =
          std::sqrt(points[i].confidence * points[j].confidence) * (0.75 + 0.25 * agreement);
      candidates.push_back(slot);
      candidate_points.emplace_back(i, j);
    }
  }
  // Overlapping candidates (e.g. across a point pair and its neighbour) keep the best one.
  std::vector<size_t> order(candidates.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](size_t x, size_t y) {
    return candidates[x].confidence > candidates[y].confidence;
  });
  std::vector<SlotDetection> kept;
  if (slots_per_point) slots_per_point->assign(points.size(), 0);
  for (size_t index : order) {
    const SlotDetection& c = candidates[index];
    bool overlaps = false;
    for (const SlotDetection& k : kept)
      if (polygonIoU(c, k) > 0.3) overlaps = true;
    if (overlaps) continue;
    kept.push_back(c);
    if (slots_per_point) {
      ++(*slots_per_point)[candidate_points[index].first];
      ++(*slots_per_point)[candidate_points[index].second];
    }
  }
  if (!kept.empty()) {
    cv::Mat gx, gy, magnitude, smooth;
    cv::GaussianBlur(images.gray, smooth, cv::Size(0, 0), 1.0);
    cv::Sobel(smooth, gx, CV_32F, 1, 0);
    cv::Sobel(smooth, gy, CV_32F, 0, 1);
    cv::magnitude(gx, gy, magnitude);
    magnitude *= 0.25;  // Sobel gain -> grey levels per pixel
    for (SlotDetection& s : kept) estimateOccupancy(images, magnitude, options, s);
  }
  return kept;
}

std::vector<MarkingPoint> completeSlotRows(const std::vector<SlotDetection>& slots,
                                           const std::vector<MarkingPoint>& points,
                                           const MarkingImages& images, double metres_per_pixel,
                                           const SlotInferenceOptions& options) {
  std::vector<MarkingPoint> added;
  if (options.row_separator_m <= 0.0) return added;
  const double px = 1.0 / metres_per_pixel;
  const double flank = options.row_flank_m * px;
  const double separator = options.row_separator_m * px;
  const double search = options.row_search_m * px;
  // The ridge tests start beyond the paint of the line they leave.
  const double clearance = flank;
  for (const SlotDetection& slot : slots) {
    if (slot.type == SlotType::kParallel) continue;
    const Eigen::Vector2d p0 = slot.corners_px[0], p1 = slot.corners_px[1];
    const double width = (p1 - p0).norm();
    if (width <= 2.0 * (search + clearance)) continue;
    const Eigen::Vector2d e = (p1 - p0) / width;
    const Eigen::Vector2d depth = (slot.corners_px[3] - p0).normalized();
    for (const auto& [from, dir] : {std::pair<Eigen::Vector2d, Eigen::Vector2d>{p1, e},
                                    std::pair<Eigen::Vector2d, Eigen::Vector2d>{p0, -e}}) {
      const Eigen::Vector2d predicted = from + width * dir;
      auto taken = [&](const std::vector<MarkingPoint>& list) {
        return std::any_of(list.begin(), list.end(), [&](const MarkingPoint& p) {
          return (p.position_px - predicted).norm() < 0.5 * width;
        });
      };
      if (taken(points) || taken(added)) continue;
      // The separating line: its ridge fraction at 1 px steps over the search window along
      // the entrance; the junction is the middle of the best plateau.
      const int steps = static_cast<int>(std::floor(search));
      std::vector<double> ridge(2 * steps + 1);
      for (int k = -steps; k <= steps; ++k)
        ridge[k + steps] =
            detail::ridgeFraction(images.gray, images.valid,
                                  predicted + k * dir + clearance * depth, depth, separator, flank);
      const double best = *std::max_element(ridge.begin(), ridge.end());
      if (best < options.row_min_ridge_fraction) continue;
      const Eigen::Vector2d junction =
          predicted +
          (detail::plateauMiddle(ridge.data(), static_cast<int>(ridge.size()), 1.0) - steps) * dir;
      // The entrance line towards the slot: its bar of the T or arm of the L (entrance
      // lines are often painted only near the junctions, with numbers in between).
      const double bar = detail::ridgeFraction(images.gray, images.valid,
                                               junction - clearance * dir, -dir, separator, flank);
      if (bar < options.row_min_ridge_fraction) continue;
      MarkingPoint mp;
      mp.position_px = junction;
      mp.shape = MarkingPointShape::kL;
      mp.branch_directions = {depth, Eigen::Vector2d(-dir)};
      mp.branch_lengths_px = {separator, (junction - from).norm()};
      // A T when the entrance line goes on (the row continues, or ends in a bar).
      if (detail::ridgeFraction(images.gray, images.valid, junction + clearance * dir, dir,
                                separator, flank) >= options.row_min_ridge_fraction) {
        mp.shape = MarkingPointShape::kT;
        mp.branch_directions.push_back(dir);
        mp.branch_lengths_px.push_back(separator);
      }
      mp.confidence = best;
      added.push_back(mp);
    }
  }
  return added;
}

ClassicalSlotDetector::ClassicalSlotDetector(ClassicalSlotDetectorOptions options)
    : SlotDetector(options.confidence_threshold), options_(std::move(options)) {}

MarkingStages ClassicalSlotDetector::markingStages(const cv::Mat& bev_image,
                                                   double metres_per_pixel) const {
  // detect() checks these before detectCandidates(); this entry point is public too.
  if (bev_image.empty()) throw std::invalid_argument("slot detector: empty image");
  if (!(metres_per_pixel > 0.0))
    throw std::invalid_argument("slot detector: metres_per_pixel must be positive");
  MarkingStages stages;
  stages.images = extractMarkingImages(bev_image, metres_per_pixel, options_.lines);
  stages.lines = extractMarkingLines(stages.images, metres_per_pixel, options_.lines);
  return stages;
}

SlotDetectionResult ClassicalSlotDetector::detectCandidates(const cv::Mat& bev_image,
                                                            double metres_per_pixel) const {
  const MarkingStages stages = markingStages(bev_image, metres_per_pixel);
  const MarkingImages& images = stages.images;
  const std::vector<MarkingLineSegment>& lines = stages.lines;
  const SlotInferenceOptions& so = options_.slots;
  std::vector<MarkingPoint> points;
  for (const MarkingPoint& p : findMarkingPoints(lines, images, metres_per_pixel, options_.points))
    if (p.confidence >= so.pairing_min_point_confidence) points.push_back(p);
  // Slot context re-scores the points, then the slots are inferred from the confident ones.
  std::vector<int> slots_per_point;
  inferSlots(points, images, metres_per_pixel, so, &slots_per_point);
  for (size_t k = 0; k < points.size(); ++k) {
    double& c = points[k].confidence;
    c = slots_per_point[k] > 0 ? std::min(1.0, c + so.paired_point_bonus)
                               : c * so.unpaired_point_factor;
  }
  SlotDetectionResult result;
  result.marking_points = points;
  std::vector<MarkingPoint> confident;
  for (const MarkingPoint& p : points)
    if (p.confidence >= confidenceThreshold()) confident.push_back(p);
  result.slots = inferSlots(confident, images, metres_per_pixel, so);
  const std::vector<MarkingPoint> completed =
      completeSlotRows(result.slots, result.marking_points, images, metres_per_pixel, so);
  if (!completed.empty()) {
    for (const MarkingPoint& p : completed) {
      result.marking_points.push_back(p);
      if (p.confidence >= confidenceThreshold()) confident.push_back(p);
    }
    result.slots = inferSlots(confident, images, metres_per_pixel, so);
  }
  return result;
}

}  // namespace vipsodom::perception
