// EuRoC ASL sequence → Dataset (euroc.h).
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "vipsodom/datasets/dataset_io.h"
#include "vipsodom/datasets/euroc.h"

namespace vipsodom::datasets {
namespace {

namespace fs = std::filesystem;

// EuRoC's sensor.yaml starts with OpenCV's `%YAML:1.0` directive, which yaml-cpp rejects.
YAML::Node loadSensorYaml(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw DatasetFormatError(path.string(), 0, "cannot open file");
  std::stringstream text;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("%YAML", 0) == 0) line = "";
    text << line << '\n';
  }
  try {
    return YAML::Load(text.str());
  } catch (const YAML::Exception& error) {
    throw DatasetFormatError(path.string(), error.mark.line + 1, error.msg);
  }
}

std::vector<double> numbers(const YAML::Node& root, const fs::path& path, const std::string& key,
                            std::size_t expected) {
  const YAML::Node node = root[key];
  if (!node || !node.IsSequence() || node.size() != expected)
    throw DatasetFormatError(
        path.string(), 0,
        "key '" + key + "': expected a list of " + std::to_string(expected) + " numbers");
  std::vector<double> values;
  try {
    for (const auto& item : node) values.push_back(item.as<double>());
  } catch (const YAML::Exception&) {
    throw DatasetFormatError(path.string(), 0, "key '" + key + "': expected numbers");
  }
  return values;
}

double number(const YAML::Node& root, const fs::path& path, const std::string& key) {
  try {
    if (root[key]) return root[key].as<double>();
  } catch (const YAML::Exception&) {
  }
  throw DatasetFormatError(path.string(), 0, "key '" + key + "': expected a number");
}

std::string text(const YAML::Node& root, const fs::path& path, const std::string& key) {
  try {
    if (root[key]) return root[key].as<std::string>();
  } catch (const YAML::Exception&) {
  }
  throw DatasetFormatError(path.string(), 0, "key '" + key + "': expected a string");
}

// `T_BS: {cols: 4, rows: 4, data: [16 numbers]}`: the sensor in the EuRoC body frame.
Eigen::Isometry3d sensorPose(const YAML::Node& root, const fs::path& path) {
  const YAML::Node node = root["T_BS"];
  if (!node || !node.IsMap()) throw DatasetFormatError(path.string(), 0, "key 'T_BS' missing");
  const std::vector<double> data = numbers(node, path, "data", 16);
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = data[static_cast<std::size_t>(4 * r + c)];
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  // Re-orthonormalize: the file's 12-digit rotation is orthonormal only to ~1e-9.
  pose.linear() =
      Eigen::Quaterniond(Eigen::Matrix3d(T.topLeftCorner<3, 3>())).normalized().toRotationMatrix();
  pose.translation() = T.topRightCorner<3, 1>();
  return pose;
}

std::shared_ptr<const perception::CameraModel> cameraModel(const YAML::Node& root,
                                                           const fs::path& path) {
  const std::string model = text(root, path, "camera_model");
  const std::string distortion = text(root, path, "distortion_model");
  if (model != "pinhole" || distortion != "radial-tangential")
    throw DatasetFormatError(path.string(), 0,
                             "camera_model '" + model + "' / distortion_model '" + distortion +
                                 "': only pinhole + radial-tangential is supported");
  const std::vector<double> resolution = numbers(root, path, "resolution", 2);
  try {
    return perception::makeCameraModel(
        "pinhole_radtan", static_cast<int>(resolution[0]), static_cast<int>(resolution[1]),
        numbers(root, path, "intrinsics", 4), numbers(root, path, "distortion_coefficients", 4),
        path.string());
  } catch (const std::invalid_argument& error) {
    throw DatasetFormatError(path.string(), 0, error.what());
  }
}

std::int64_t parseInteger(const std::string& file, int line, const std::string& field) {
  std::int64_t value = 0;
  const auto result = std::from_chars(field.data(), field.data() + field.size(), value);
  if (field.empty() || result.ec != std::errc() || result.ptr != field.data() + field.size())
    throw DatasetFormatError(file, line, "expected an integer, got '" + field + "'");
  return value;
}

double parseNumber(const std::string& file, int line, const std::string& field) {
  double value = 0.0;
  const auto result = std::from_chars(field.data(), field.data() + field.size(), value);
  if (field.empty() || result.ec != std::errc() || result.ptr != field.data() + field.size() ||
      !std::isfinite(value))
    throw DatasetFormatError(file, line, "expected a finite number, got '" + field + "'");
  return value;
}

// One camN/features/<t_ns>.csv (see euroc.h). Returns the features of the frame.
std::vector<FeatureObservation> readFeatureFile(const fs::path& path, int camera, double t) {
  std::ifstream in(path);
  if (!in) throw DatasetFormatError(path.string(), 0, "cannot open file");
  std::vector<FeatureObservation> features;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> fields;
    std::stringstream ss(line);
    std::string field;
    while (std::getline(ss, field, ',')) fields.push_back(field);
    if (fields.size() != 12)
      throw DatasetFormatError(path.string(), number,
                               "expected 12 fields (ts, tag_rows, tag_cols, tag_size, "
                               "tag_spacing, kp_x, kp_y, p_x, p_y, p_z, tag_id, corner_idx), got " +
                                   std::to_string(fields.size()));
    const std::int64_t tag = parseInteger(path.string(), number, fields[10]);
    const std::int64_t corner = parseInteger(path.string(), number, fields[11]);
    if (tag < 0 || corner < 0 || corner > 3)
      throw DatasetFormatError(path.string(), number, "tag_id must be ≥ 0 and corner_idx in 0..3");
    FeatureObservation feature;
    feature.t = t;
    feature.camera = camera;
    feature.feature_id = tag * 4 + corner;
    feature.uv = {parseNumber(path.string(), number, fields[5]),
                  parseNumber(path.string(), number, fields[6])};
    features.push_back(feature);
  }
  std::sort(features.begin(), features.end(),
            [](const auto& a, const auto& b) { return a.feature_id < b.feature_id; });
  return features;
}

// Stamped feature files of camN/features/, in time order.
std::vector<std::pair<std::int64_t, fs::path>> featureFiles(const fs::path& folder) {
  std::vector<std::pair<std::int64_t, fs::path>> files;
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (!entry.is_regular_file() || entry.path().extension() != ".csv") continue;
    const std::string stem = entry.path().stem().string();
    files.emplace_back(parseInteger(entry.path().string(), 0, stem), entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

fs::path eurocRoot(const std::string& path) {
  const fs::path input(path);
  for (const fs::path& candidate : {input / "mav0", input})
    if (fs::is_regular_file(candidate / "imu0" / "data.csv")) return candidate;
  return {};
}

}  // namespace

bool isEurocSequence(const std::string& path) { return !eurocRoot(path).empty(); }

Dataset datasetFromEuroc(const std::string& path) {
  const fs::path root = eurocRoot(path);
  if (root.empty())
    throw DatasetFormatError(path, 0, "not a EuRoC sequence: no imu0/data.csv here or under mav0/");
  const EurocSequence sequence = readEurocSequence(path);
  Dataset d;
  d.name = fs::absolute(path).lexically_normal().filename().string();
  if (d.name.empty())
    d.name = fs::absolute(path).lexically_normal().parent_path().filename().string();
  d.imu = sequence.imu;

  // IMU calibration; the body frame of the dataset is the IMU frame.
  const fs::path imu_yaml = root / "imu0" / "sensor.yaml";
  Eigen::Isometry3d T_B_imu = Eigen::Isometry3d::Identity();
  if (fs::is_regular_file(imu_yaml)) {
    const YAML::Node imu = loadSensorYaml(imu_yaml);
    T_B_imu = sensorPose(imu, imu_yaml);
    d.calib.imu.gyro_noise_density = number(imu, imu_yaml, "gyroscope_noise_density");
    d.calib.imu.gyro_random_walk = number(imu, imu_yaml, "gyroscope_random_walk");
    d.calib.imu.accel_noise_density = number(imu, imu_yaml, "accelerometer_noise_density");
    d.calib.imu.accel_random_walk = number(imu, imu_yaml, "accelerometer_random_walk");
    d.calib.imu_rate_hz = number(imu, imu_yaml, "rate_hz");
    d.calib.notes["imu"] = "noise and rate from " + imu_yaml.string();
  } else {
    throw DatasetFormatError(imu_yaml.string(), 0,
                             "missing: the IMU noise and T_BS are needed to run on EuRoC data");
  }
  d.calib.gravity = 9.81;
  d.calib.notes["gravity"] = "9.81 m/s^2 (EuRoC states no local gravity)";

  // Cameras: every camN with a sensor.yaml.
  for (int index = 0;; ++index) {
    const std::string name = "cam" + std::to_string(index);
    const fs::path camera_yaml = root / name / "sensor.yaml";
    if (!fs::is_regular_file(camera_yaml)) break;
    const YAML::Node camera = loadSensorYaml(camera_yaml);
    d.calib.rig.addCamera(name, cameraModel(camera, camera_yaml),
                          T_B_imu.inverse() * sensorPose(camera, camera_yaml));
    if (index == 0) d.calib.camera_rate_hz = number(camera, camera_yaml, "rate_hz");
  }
  if (d.calib.rig.empty())
    throw DatasetFormatError((root / "cam0" / "sensor.yaml").string(), 0,
                             "missing: a run needs the cam0 calibration");

  // Ground truth.
  if (!sequence.ground_truth.empty()) {
    d.groundtruth = toTrajectory(sequence.ground_truth);
  } else {
    std::vector<fs::path> candidates;
    for (const auto& entry : fs::directory_iterator(root.parent_path()))
      if (entry.is_regular_file() && entry.path().extension() == ".tum" &&
          entry.path().filename().string().rfind("groundtruth", 0) == 0)
        candidates.push_back(entry.path());
    std::sort(candidates.begin(), candidates.end());
    if (!candidates.empty()) {
      d.groundtruth = readTumTrajectory(candidates.front().string());
      d.calib.notes["groundtruth"] = candidates.front().filename().string();
    }
  }

  // Camera frames and images (cam0 defines the frames; other cameras' images are matched by
  // their row, which EuRoC's synchronized stereo pair allows).
  std::vector<std::vector<std::string>> image_files(d.calib.rig.size());
  for (const EurocCamera& camera : sequence.cameras) {
    const auto index = d.calib.rig.indexOf(camera.name);
    if (!index) continue;
    for (const EurocImageEntry& entry : camera.images)
      image_files[*index].push_back((fs::path(camera.image_dir) / entry.filename).string());
    if (*index == 0)
      for (const EurocImageEntry& entry : camera.images) d.camera_frame_times.push_back(entry.t);
  }
  const fs::path features_dir = root / "cam0" / "features";
  if (fs::is_directory(features_dir)) {
    const auto files = featureFiles(features_dir);
    const bool frames_from_features = d.camera_frame_times.empty();
    for (const auto& [t_ns, file] : files) {
      const double t = static_cast<double>(t_ns) * 1e-9;
      if (frames_from_features) d.camera_frame_times.push_back(t);
      for (const FeatureObservation& f : readFeatureFile(file, 0, t)) d.features.push_back(f);
    }
  }
  if (std::any_of(image_files.begin(), image_files.end(),
                  [](const auto& files) { return !files.empty(); })) {
    d.camera_image = [image_files](std::size_t camera, std::size_t frame) {
      if (camera >= image_files.size())
        throw std::out_of_range("camera " + std::to_string(camera) + ": no such camera");
      if (image_files[camera].empty()) return cv::Mat();
      if (frame >= image_files[camera].size())
        throw std::out_of_range("camera image " + std::to_string(frame) + " of cam" +
                                std::to_string(camera) + ": no such frame");
      return readGreyImage(image_files[camera][frame]);
    };
  }
  return d;
}

}  // namespace vipsodom::datasets
