#include "vipsodom/perception/slot_detector.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "slot_detector_yaml_util.h"
#include "vipsodom/perception/slot_detector_classical.h"
#include "vipsodom/perception/slot_detector_learned.h"

namespace vipsodom::perception {

std::string toString(MarkingPointShape shape) {
  switch (shape) {
    case MarkingPointShape::kL:
      return "L";
    case MarkingPointShape::kCross:
      return "X";
    default:
      return "T";
  }
}

SlotDetector::SlotDetector(double confidence_threshold) {
  setConfidenceThreshold(confidence_threshold);
}

void SlotDetector::setConfidenceThreshold(double threshold) {
  if (!(threshold >= 0.0 && threshold <= 1.0))
    throw std::invalid_argument("slot detector: confidence_threshold must be in [0, 1], got " +
                                std::to_string(threshold));
  confidence_threshold_ = threshold;
}

SlotDetectionResult SlotDetector::detect(const cv::Mat& bev_image, double metres_per_pixel) const {
  if (bev_image.empty()) throw std::invalid_argument("slot detector: empty image");
  if (!(metres_per_pixel > 0.0))
    throw std::invalid_argument("slot detector: metres_per_pixel must be positive, got " +
                                std::to_string(metres_per_pixel));
  SlotDetectionResult all = detectCandidates(bev_image, metres_per_pixel);
  SlotDetectionResult kept;
  for (const MarkingPoint& p : all.marking_points)
    if (p.confidence >= confidence_threshold_) kept.marking_points.push_back(p);
  for (const SlotDetection& s : all.slots)
    if (s.confidence >= confidence_threshold_) kept.slots.push_back(s);
  return kept;
}

cv::Mat drawSlotDetections(const cv::Mat& bev_image, const SlotDetectionResult& result) {
  cv::Mat out;
  if (bev_image.channels() == 1)
    cv::cvtColor(bev_image, out, cv::COLOR_GRAY2BGR);
  else
    out = bev_image.clone();
  const double scale = std::max(1.0, out.cols / 600.0);
  const int thin = std::max(1, static_cast<int>(std::lround(scale)));
  auto pt = [](const Eigen::Vector2d& p) {
    return cv::Point(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
  };
  for (const SlotDetection& s : result.slots) {
    const cv::Scalar side(0, 220, 255), entrance(0, 255, 0);
    cv::line(out, pt(s.corners_px[1]), pt(s.corners_px[2]), side, thin, cv::LINE_AA);
    cv::line(out, pt(s.corners_px[2]), pt(s.corners_px[3]), side, thin, cv::LINE_AA);
    cv::line(out, pt(s.corners_px[3]), pt(s.corners_px[0]), side, thin, cv::LINE_AA);
    cv::line(out, pt(s.corners_px[0]), pt(s.corners_px[1]), entrance, 3 * thin, cv::LINE_AA);
    char text[64];
    std::snprintf(text, sizeof(text), "%s %.2f %s", toString(s.type).substr(0, 4).c_str(),
                  s.confidence, toString(s.occupancy).c_str());
    const Eigen::Vector2d c =
        0.5 * (s.corners_px[0] + s.corners_px[1]) + 0.15 * (s.corners_px[3] - s.corners_px[0]);
    cv::putText(out, text, pt(c), cv::FONT_HERSHEY_SIMPLEX, 0.45 * scale, cv::Scalar(0, 255, 0),
                thin, cv::LINE_AA);
  }
  for (const MarkingPoint& p : result.marking_points) {
    for (const Eigen::Vector2d& d : p.branch_directions)
      cv::line(out, pt(p.position_px), pt(p.position_px + 25.0 * scale * d),
               cv::Scalar(255, 0, 255), thin, cv::LINE_AA);
    cv::circle(out, pt(p.position_px), static_cast<int>(6 * scale), cv::Scalar(0, 0, 255), 2 * thin,
               cv::LINE_AA);
    char text[32];
    std::snprintf(text, sizeof(text), "%s %.2f", toString(p.shape).c_str(), p.confidence);
    cv::putText(out, text, pt(p.position_px + Eigen::Vector2d(8, -8) * scale),
                cv::FONT_HERSHEY_SIMPLEX, 0.4 * scale, cv::Scalar(0, 0, 255), thin, cv::LINE_AA);
  }
  return out;
}

namespace {

struct Registry {
  std::mutex mutex;
  std::map<std::string, SlotDetectorFactory> factories;
};

Registry& registry() {
  static Registry r;
  static std::once_flag builtins;
  std::call_once(builtins, [] {
    r.factories["classical"] = [](const YAML::Node& config, const std::string& context) {
      return std::make_unique<ClassicalSlotDetector>(
          ClassicalSlotDetectorOptions::fromYaml(config, context));
    };
    r.factories["learned"] = [](const YAML::Node& config, const std::string& context) {
      return std::make_unique<LearnedSlotDetector>(
          LearnedSlotDetectorOptions::fromYaml(config, context));
    };
  });
  return r;
}

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

}  // namespace

std::vector<std::string> knownSlotDetectorTypes() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<std::string> names;
  for (const auto& [name, factory] : r.factories) names.push_back(name);
  return names;
}

void registerSlotDetectorType(const std::string& type, SlotDetectorFactory factory) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  if (type.empty() || !factory)
    throw std::invalid_argument("registerSlotDetectorType: empty name or factory");
  if (r.factories.count(type))
    throw std::invalid_argument("registerSlotDetectorType: type '" + type + "' already registered");
  r.factories[type] = std::move(factory);
}

std::unique_ptr<SlotDetector> makeSlotDetector(const YAML::Node& config,
                                               const std::string& context) {
  std::string type = "classical";
  if (config && !config.IsNull()) {
    if (!config.IsMap()) throw std::invalid_argument(context + ": expected a map with key 'type'");
    if (config["type"]) type = config["type"].as<std::string>();
  }
  SlotDetectorFactory factory;
  {
    Registry& r = registry();
    std::lock_guard<std::mutex> lock(r.mutex);
    const auto it = r.factories.find(type);
    if (it != r.factories.end()) factory = it->second;
  }
  if (!factory)
    throw std::invalid_argument(context + ".type: unknown slot detector '" + type +
                                "'; known types: " + joined(knownSlotDetectorTypes()));
  return factory(config, context);
}

namespace detail {

void readNumericOptions(const YAML::Node& node, const std::string& context,
                        const std::vector<NumericOption>& options,
                        const std::vector<std::string>& ignored) {
  if (!node || node.IsNull()) return;
  if (!node.IsMap()) throw std::invalid_argument(context + ": expected a map of options");
  for (const auto& entry : node) {
    const std::string key = entry.first.as<std::string>();
    if (std::find(ignored.begin(), ignored.end(), key) != ignored.end()) continue;
    double* target = nullptr;
    for (const NumericOption& o : options)
      if (o.key == key) target = o.value;
    if (!target) {
      std::vector<std::string> names(ignored);
      for (const NumericOption& o : options) names.push_back(o.key);
      throw std::invalid_argument(context + ": unknown key '" + key +
                                  "'; accepted keys: " + joined(names));
    }
    try {
      *target = entry.second.as<double>();
    } catch (const YAML::Exception&) {
      throw std::invalid_argument(context + "." + key + ": expected a number (line " +
                                  std::to_string(entry.second.Mark().line + 1) + ")");
    }
  }
}

}  // namespace detail

}  // namespace vipsodom::perception
