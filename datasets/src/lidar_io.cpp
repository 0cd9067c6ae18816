// LiDAR scan files (lidar_scan.h) and the lidar.yaml sensor description (lidar_io.h).
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "lidar_io.h"
#include "vipsodom/datasets/atomic_file.h"
#include "vipsodom/datasets/lidar_scan.h"
#include "vipsodom/datasets/trajectory_io.h"

namespace vipsodom::datasets {

namespace {

constexpr char kMagic[8] = {'V', 'P', 'L', 'I', 'D', 'A', 'R', '1'};
constexpr std::size_t kPointBytes = 20;

template <typename T>
void putLittleEndian(std::string* out, T value) {
  // Every platform this builds on is little-endian (x86-64, arm64); the format says so.
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out->append(bytes, sizeof(T));
}

template <typename T>
T getLittleEndian(const char* in) {
  T value;
  std::memcpy(&value, in, sizeof(T));
  return value;
}

}  // namespace

void writeLidarScanBin(const std::string& path, const LidarScan& scan) {
  std::string out(kMagic, sizeof(kMagic));
  out.reserve(sizeof(kMagic) + 4 + kPointBytes * scan.points.size());
  putLittleEndian<std::uint32_t>(&out, static_cast<std::uint32_t>(scan.points.size()));
  for (const LidarPoint& p : scan.points) {
    for (int i = 0; i < 3; ++i) putLittleEndian<float>(&out, p.p_l[i]);
    putLittleEndian<float>(&out, p.dt);
    putLittleEndian<std::uint16_t>(&out, p.ring);
    putLittleEndian<std::uint16_t>(&out, 0);
  }
  writeFileAtomically(path, out);
}

LidarScan readLidarScanBin(const std::string& path, double t, int rings) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DatasetFormatError(path, 0, "cannot open LiDAR scan");
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  if (bytes.size() < sizeof(kMagic) + 4 || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
    throw DatasetFormatError(path, 0, "not a LiDAR scan (expected the magic VPLIDAR1)");
  const auto count = getLittleEndian<std::uint32_t>(bytes.data() + sizeof(kMagic));
  const std::size_t expected = sizeof(kMagic) + 4 + kPointBytes * std::size_t{count};
  if (bytes.size() != expected)
    throw DatasetFormatError(path, 0,
                             "size " + std::to_string(bytes.size()) + " bytes, expected " +
                                 std::to_string(expected) + " for " + std::to_string(count) +
                                 " points");
  LidarScan scan;
  scan.t = t;
  scan.points.resize(count);
  const char* p = bytes.data() + sizeof(kMagic) + 4;
  for (std::uint32_t i = 0; i < count; ++i, p += kPointBytes) {
    LidarPoint& q = scan.points[i];
    for (int k = 0; k < 3; ++k) q.p_l[k] = getLittleEndian<float>(p + 4 * k);
    q.dt = getLittleEndian<float>(p + 12);
    q.ring = getLittleEndian<std::uint16_t>(p + 16);
    if (!q.p_l.allFinite() || !std::isfinite(q.dt))
      throw DatasetFormatError(path, 0, "point " + std::to_string(i) + " is not finite");
    if (q.ring >= rings)
      throw DatasetFormatError(path, 0,
                               "point " + std::to_string(i) + ": ring " + std::to_string(q.ring) +
                                   " >= rings " + std::to_string(rings) + " of lidar.yaml");
  }
  return scan;
}

void writeLidarYaml(const std::string& path, const LidarCalib& calib) {
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  const Eigen::Quaterniond q(calib.T_b_l.linear());
  const Eigen::Vector3d p = calib.T_b_l.translation();
  out << YAML::BeginMap;
  out << YAML::Key << "rings" << YAML::Value << calib.rings;
  out << YAML::Key << "vertical_min_deg" << YAML::Value << calib.vertical_min_deg;
  out << YAML::Key << "vertical_max_deg" << YAML::Value << calib.vertical_max_deg;
  out << YAML::Key << "scan_rate_hz" << YAML::Value << calib.scan_rate_hz;
  out << YAML::Key << "range_sigma" << YAML::Value << calib.range_sigma;
  out << YAML::Key << "max_range" << YAML::Value << calib.max_range;
  out << YAML::Key << "p_b_l" << YAML::Value << YAML::Flow << YAML::BeginSeq << p.x() << p.y()
      << p.z() << YAML::EndSeq;
  out << YAML::Key << "q_b_l_xyzw" << YAML::Value << YAML::Flow << YAML::BeginSeq << q.x() << q.y()
      << q.z() << q.w() << YAML::EndSeq;
  out << YAML::EndMap;
  writeFileAtomically(path, std::string(out.c_str()) + "\n");
}

LidarCalib readLidarYaml(const std::string& path) {
  YAML::Node node;
  try {
    node = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw DatasetFormatError(path, 0, e.what());
  }
  if (!node.IsMap()) throw DatasetFormatError(path, 0, "expected a map");
  static const char* kKeys[] = {"rings",        "vertical_min_deg", "vertical_max_deg",
                                "scan_rate_hz", "range_sigma",      "max_range",
                                "p_b_l",        "q_b_l_xyzw"};
  for (const auto& item : node) {
    const std::string key = item.first.as<std::string>();
    if (std::find(std::begin(kKeys), std::end(kKeys), key) == std::end(kKeys))
      throw DatasetFormatError(path, item.first.Mark().line + 1,
                               "unknown key '" + key +
                                   "' (accepted: rings, vertical_min_deg, vertical_max_deg, "
                                   "scan_rate_hz, range_sigma, max_range, p_b_l, q_b_l_xyzw)");
  }
  LidarCalib c;
  auto number = [&](const char* key, double* value) {
    if (!node[key]) throw DatasetFormatError(path, 0, std::string("missing key '") + key + "'");
    try {
      *value = node[key].as<double>();
    } catch (const YAML::Exception&) {
      throw DatasetFormatError(path, node[key].Mark().line + 1,
                               std::string(key) + ": expected a number");
    }
  };
  auto list = [&](const char* key, std::size_t n) {
    std::vector<double> v;
    try {
      if (node[key]) v = node[key].as<std::vector<double>>();
    } catch (const YAML::Exception&) {
    }
    if (v.size() != n)
      throw DatasetFormatError(
          path, 0, std::string(key) + ": expected a list of " + std::to_string(n) + " numbers");
    return v;
  };
  double rings = 0.0;
  number("rings", &rings);
  c.rings = static_cast<int>(rings);
  if (c.rings < 1 || c.rings != rings) throw DatasetFormatError(path, 0, "rings: expected >= 1");
  number("vertical_min_deg", &c.vertical_min_deg);
  number("vertical_max_deg", &c.vertical_max_deg);
  number("scan_rate_hz", &c.scan_rate_hz);
  if (!(c.scan_rate_hz > 0.0)) throw DatasetFormatError(path, 0, "scan_rate_hz: expected > 0");
  number("range_sigma", &c.range_sigma);
  number("max_range", &c.max_range);
  const std::vector<double> p = list("p_b_l", 3), q = list("q_b_l_xyzw", 4);
  Eigen::Quaterniond rotation(q[3], q[0], q[1], q[2]);
  if (std::abs(rotation.norm() - 1.0) > 1e-6)
    throw DatasetFormatError(path, 0, "q_b_l_xyzw: expected a unit quaternion");
  c.T_b_l = Eigen::Isometry3d::Identity();
  c.T_b_l.linear() = rotation.normalized().toRotationMatrix();
  c.T_b_l.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  return c;
}

}  // namespace vipsodom::datasets
