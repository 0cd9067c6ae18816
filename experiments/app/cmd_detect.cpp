// `vipsodom detect IMAGE... [--extent METRES] [--config FILE] [--labels FILE] --out DIR`:
// runs the parking-slot detector on BEV images, writes an annotated PNG per image and one
// detections.csv (one row per marking point and per slot), and with --labels (PS2.0-style
// annotations.txt, or a folder of PSDet LabelMe XML files named like the images) prints the
// marking-point and slot precision/recall. --detector NAME picks a detector type with its
// defaults (e.g. `learned`, the committed ONNX model) without a config file.
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "cli_command.h"
#include "vipsodom/experiments/atomic_file.h"
#include "vipsodom/perception/detection_metrics.h"
#include "vipsodom/perception/ps2_labels.h"
#include "vipsodom/perception/psdet_labels.h"
#include "vipsodom/perception/slot_detector.h"
#include "vipsodom/perception/slot_detector_classical.h"

namespace po = boost::program_options;
namespace fs = std::filesystem;

namespace vipsodom::cli {
namespace {

using perception::MarkingPoint;
using perception::SlotDetection;

// Image names may contain commas in principle; quote them as RFC 4180 asks.
std::string csvField(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

void writeImage(const std::string& path, const cv::Mat& image) {
  if (!cv::imwrite(path, image)) throw std::runtime_error("detect: cannot write '" + path + "'");
}

constexpr const char* kCsvHeader =
    "image,kind,x,y,x1,y1,x2,y2,x3,y3,x4,y4,type,confidence,occupancy,visible\n";

void writePointRow(std::ostream& out, const std::string& image, const MarkingPoint& p) {
  out << csvField(image) << ",point," << p.position_px.x() << "," << p.position_px.y()
      << ",,,,,,,,," << perception::toString(p.shape) << "," << p.confidence << ",,\n";
}

void writeSlotRow(std::ostream& out, const std::string& image, const SlotDetection& s) {
  out << csvField(image) << ",slot,,";
  std::string visible;
  for (int c = 0; c < 4; ++c) {
    out << "," << s.corners_px[c].x() << "," << s.corners_px[c].y();
    visible += s.corner_visible[c] ? '1' : '0';
  }
  out << "," << perception::toString(s.type) << "," << s.confidence << ","
      << perception::toString(s.occupancy) << "," << visible << "\n";
}

// Labelled marking points as blue circles of the matching tolerance, so misses and false
// detections are visible at a glance.
void drawTruth(cv::Mat& canvas, const perception::SlotGroundTruth& truth, double tolerance_px) {
  for (const Eigen::Vector2d& p : truth.marking_points_px)
    cv::circle(
        canvas,
        cv::Point(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y()))),
        static_cast<int>(std::lround(tolerance_px)), cv::Scalar(255, 128, 0), 2, cv::LINE_AA);
}

// The classical detector's intermediate stages: paint mask (grey) and the marking-line
// segments (yellow), for tuning its options on new imagery. Recomputed (detect() does not
// return them); only with --debug.
cv::Mat drawMarkingStages(const perception::ClassicalSlotDetector& detector, const cv::Mat& image,
                          double metres_per_pixel) {
  const perception::MarkingStages stages = detector.markingStages(image, metres_per_pixel);
  cv::Mat canvas;
  cv::cvtColor(stages.images.mask / 2, canvas, cv::COLOR_GRAY2BGR);
  for (const auto& segment : stages.lines) {
    cv::line(canvas, cv::Point2d(segment.p0.x(), segment.p0.y()),
             cv::Point2d(segment.p1.x(), segment.p1.y()), cv::Scalar(0, 255, 255), 1, cv::LINE_AA);
  }
  return canvas;
}

constexpr int kMaxImageSidePx = 4096;
constexpr double kMinMetresPerPixel = 0.004;
constexpr double kMaxMetresPerPixel = 0.2;

int runDetect(const std::vector<std::string>& args) {
  po::options_description options("detect options");
  std::vector<std::string> images;
  double extent_m = 11.32;
  std::string out_dir, labels_path, config_path, detector_type;
  bool debug = false;
  options.add_options()("image", po::value<std::vector<std::string>>(&images), "BEV image(s)")(
      "extent", po::value<double>(&extent_m)->default_value(11.32),
      "metres covered by the image width (default: the simulator's 576 px BEV over 11.32 m; "
      "PS2.0 images cover 10 m: give --extent 10)")(
      "out", po::value<std::string>(&out_dir)->required(), "output directory")(
      "labels", po::value<std::string>(&labels_path),
      "PS2.0-style annotations.txt, or a folder of PSDet LabelMe XML files (<image stem>.xml): "
      "print precision/recall")(
      "config", po::value<std::string>(&config_path),
      "YAML file with a `detector:` section (default: classical detector)")(
      "detector", po::value<std::string>(&detector_type),
      "detector type with its default options, instead of --config (classical, learned)")(
      "debug", po::bool_switch(&debug),
      "also write <image>_marking.png: paint mask and line segments (classical detector)");
  po::positional_options_description positional;
  positional.add("image", -1);
  po::variables_map vm;
  if (!parseArguments(
          "detect",
          "IMAGE... [--extent METRES] [--labels FILE|DIR] [--config FILE | --detector TYPE] "
          "[--debug] --out DIR",
          options, positional, args, vm))
    return 0;
  if (images.empty()) throw std::invalid_argument("detect: give at least one IMAGE");
  if (!(extent_m > 0.0)) throw std::invalid_argument("detect: --extent must be positive");

  if (!config_path.empty() && !detector_type.empty())
    throw std::invalid_argument("detect: give --config or --detector, not both");
  YAML::Node detector_config;
  if (!detector_type.empty()) detector_config["type"] = detector_type;
  if (!config_path.empty()) {
    YAML::Node root;
    try {
      root = YAML::LoadFile(config_path);
    } catch (const YAML::Exception& e) {
      throw std::invalid_argument(config_path + ": " + e.what());
    }
    detector_config = root["detector"];
    if (!detector_config)
      throw std::invalid_argument(config_path +
                                  ": missing key 'detector' (e.g. {type: classical})");
  }
  const auto detector = perception::makeSlotDetector(
      detector_config, config_path.empty() ? "detector" : config_path + ": detector");

  std::map<std::string, perception::SlotGroundTruth> truth_by_name;
  const bool psdet_labels = !labels_path.empty() && fs::is_directory(labels_path);
  if (!labels_path.empty() && !psdet_labels)
    for (const auto& labelled : perception::readPs2Annotations(labels_path))
      truth_by_name[labelled.file_name] = labelled.truth;

  fs::create_directories(out_dir);
  std::ostringstream csv;
  csv << std::setprecision(10) << kCsvHeader;
  perception::DetectionMetrics metrics;
  int unlabelled = 0;
  double total_ms = 0.0;
  for (const std::string& path : images) {
    const cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
    if (image.empty()) throw std::invalid_argument("detect: cannot read image '" + path + "'");
    // Bounds: the detectors size their kernels in metres, so a pixel far from the BEV scale
    // (the simulator's 11.32 m / 576 px = 0.020 m, PS2.0's 10 m / 600 px = 0.017 m) gives
    // kernels below one pixel or beyond the image (OpenCV assertions, huge allocations).
    if (image.cols > kMaxImageSidePx || image.rows > kMaxImageSidePx)
      throw std::invalid_argument("detect: " + path + " is " + std::to_string(image.cols) + "x" +
                                  std::to_string(image.rows) + " px; at most " +
                                  std::to_string(kMaxImageSidePx) + " px a side (a BEV image)");
    const double metres_per_pixel = extent_m / image.cols;
    if (!(metres_per_pixel >= kMinMetresPerPixel && metres_per_pixel <= kMaxMetresPerPixel)) {
      char text[256];
      std::snprintf(text, sizeof(text),
                    "detect: --extent %g m over %d px is %g m per pixel; expected %g .. %g "
                    "(a bird's-eye view of a parking lot)",
                    extent_m, image.cols, metres_per_pixel, kMinMetresPerPixel, kMaxMetresPerPixel);
      throw std::invalid_argument(text);
    }
    const auto start = std::chrono::steady_clock::now();
    perception::SlotDetectionResult result;
    try {
      result = detector->detect(image, metres_per_pixel);
    } catch (const cv::Exception& error) {
      throw std::invalid_argument("detect: " + path + ": the image could not be processed (" +
                                  error.err + ")");
    }
    total_ms +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    const std::string name = fs::path(path).filename().string();
    if (psdet_labels) {
      const fs::path xml = fs::path(labels_path) / (fs::path(path).stem().string() + ".xml");
      if (fs::is_regular_file(xml))
        truth_by_name[name] = perception::readPsdetLabels(xml.string(), image.cols, image.rows);
    }
    // 10 px at 600 px: PSDet strips are 600 px long (192x600 label frame), PS2.0 600x600.
    const double tolerance_px = perception::pointTolerancePx(std::max(image.cols, image.rows));
    for (const MarkingPoint& p : result.marking_points) writePointRow(csv, name, p);
    for (const SlotDetection& s : result.slots) writeSlotRow(csv, name, s);
    const auto truth = truth_by_name.find(name);
    cv::Mat annotated = perception::drawSlotDetections(image, result);
    if (truth != truth_by_name.end()) drawTruth(annotated, truth->second, tolerance_px);
    const std::string stem = (fs::path(out_dir) / fs::path(path).stem()).string();
    writeImage(stem + "_detections.png", annotated);
    const auto* classical = dynamic_cast<const perception::ClassicalSlotDetector*>(detector.get());
    if (debug && classical)
      writeImage(stem + "_marking.png", drawMarkingStages(*classical, image, metres_per_pixel));
    std::cout << name << ": " << result.marking_points.size() << " marking points, "
              << result.slots.size() << " slots\n";
    if (!labels_path.empty()) {
      if (truth == truth_by_name.end())
        ++unlabelled;
      else
        metrics.add(result, truth->second, tolerance_px);
    }
  }
  experiments::writeFileAtomically(fs::path(out_dir) / "detections.csv", csv.str());
  std::cout << "detector '" << detector->type() << "', confidence threshold "
            << detector->confidenceThreshold() << ", mean " << std::fixed << std::setprecision(1)
            << total_ms / images.size() << " ms per image\n";
  std::cout << "wrote " << (fs::path(out_dir) / "detections.csv").string() << "\n";
  if (!labels_path.empty()) {
    std::cout << "metrics against " << labels_path << " (point tolerance 10 px at 600 px):\n"
              << metrics.report();
    if (unlabelled > 0) std::cout << unlabelled << " image(s) had no labels and were not scored\n";
  }
  return 0;
}

}  // namespace

CliCommand makeDetectCommand() {
  return {"detect", "detect parking slots in BEV images (annotated PNGs, detections.csv, metrics)",
          runDetect};
}

}  // namespace vipsodom::cli
