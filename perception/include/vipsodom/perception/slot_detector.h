// Parking-slot detection on bird's-eye-view (BEV) images: the interface every detector
// implements, and a factory that builds one by name from a YAML config so that a learned
// model can replace the classical default without touching the callers:
//
//   detector:
//     type: classical            # see knownSlotDetectorTypes()
//     confidence_threshold: 0.5  # as in the paper
//     ...                        # implementation-specific keys
#pragma once

#include <yaml-cpp/yaml.h>
#include <Eigen/Core>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "vipsodom/perception/parking_slot.h"

namespace vipsodom::perception {

// Shape of the painted junction at a marking point.
enum class MarkingPointShape { kL, kT, kCross };
std::string toString(MarkingPointShape shape);

// A marking point (slot-entrance corner) in BEV pixels.
struct MarkingPoint {
  Eigen::Vector2d position_px = Eigen::Vector2d::Zero();
  MarkingPointShape shape = MarkingPointShape::kT;
  // Unit vectors (BEV pixels) of the painted lines leaving the point: one per branch
  // (2 for an L, 3 for a T, 4 for a cross). Slot inference reads the depth direction here.
  std::vector<Eigen::Vector2d> branch_directions;
  std::vector<double> branch_lengths_px;  // painted length of each branch, same order
  double confidence = 1.0;
};

struct SlotDetectionResult {
  std::vector<MarkingPoint> marking_points;
  std::vector<SlotDetection> slots;
};

class SlotDetector {
 public:
  explicit SlotDetector(double confidence_threshold = 0.5);
  virtual ~SlotDetector() = default;

  virtual std::string type() const = 0;

  // Detects marking points and slots in a BEV image (8-bit grey or BGR, any size) whose
  // pixels are `metres_per_pixel` wide. Only results with confidence >= the threshold are
  // returned. Throws std::invalid_argument on an empty image or a non-positive scale.
  SlotDetectionResult detect(const cv::Mat& bev_image, double metres_per_pixel) const;

  double confidenceThreshold() const { return confidence_threshold_; }
  void setConfidenceThreshold(double threshold);

 protected:
  // All candidates with their confidences; the base class applies the threshold.
  virtual SlotDetectionResult detectCandidates(const cv::Mat& bev_image,
                                               double metres_per_pixel) const = 0;

 private:
  double confidence_threshold_;
};

// A BGR copy of `bev_image` with the detections drawn: marking points (red; T/L/X), slot
// entrances (green, thick) and depth sides (yellow), confidence and occupancy as text.
cv::Mat drawSlotDetections(const cv::Mat& bev_image, const SlotDetectionResult& result);

// Builds a detector from the node that holds `type` (e.g. config["detector"]). `context`
// names the file/key in error messages. Unknown types throw std::invalid_argument listing
// the known ones.
using SlotDetectorFactory = std::function<std::unique_ptr<SlotDetector>(
    const YAML::Node& config, const std::string& context)>;

std::unique_ptr<SlotDetector> makeSlotDetector(const YAML::Node& config,
                                               const std::string& context = "detector");
// Registers another implementation (e.g. a learned model); throws if the name is taken.
void registerSlotDetectorType(const std::string& type, SlotDetectorFactory factory);
std::vector<std::string> knownSlotDetectorTypes();

}  // namespace vipsodom::perception
