#include "vipsodom/datasets/trajectory_io.h"

#include "vipsodom/datasets/atomic_file.h"

#include <unistd.h>

#include <array>
#include <atomic>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string_view>
#include <system_error>

namespace vipsodom::datasets {

namespace fs = std::filesystem;

DatasetFormatError::DatasetFormatError(std::string file, int line, const std::string& problem)
    : std::runtime_error(file + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " +
                         problem),
      file_(std::move(file)),
      line_(line) {}

namespace {

// Quaternions in text files carry a few digits only (TUM ground truth has 4 decimals), so
// they are normalised on reading; a norm this far from 1 means a wrong column layout.
constexpr double kQuaternionNormTolerance = 1e-2;

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r\n");
  return s.substr(first, last - first + 1);
}

// Reads a file line by line, skipping blank and '#' lines, and keeps the position for errors.
class LineReader {
 public:
  explicit LineReader(const std::string& path) : path_(path), in_(path) {
    if (fs::is_directory(path)) throw DatasetFormatError(path, 0, "is a directory, not a file");
    if (!in_) throw DatasetFormatError(path, 0, "cannot open file for reading");
  }
  // Next data line (trimmed); false at end of file.
  bool next(std::string_view& line) {
    while (std::getline(in_, buffer_)) {
      ++line_number_;
      // A UTF-8 byte-order mark (files saved by some editors) is not part of the first field.
      if (line_number_ == 1 && buffer_.rfind("\xEF\xBB\xBF", 0) == 0) buffer_.erase(0, 3);
      line = trim(buffer_);
      if (line.empty() || line.front() == '#') continue;
      return true;
    }
    if (in_.bad()) fail("read error");
    return false;
  }
  [[noreturn]] void fail(const std::string& problem) const {
    throw DatasetFormatError(path_, line_number_, problem);
  }
  int lineNumber() const { return line_number_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::ifstream in_;
  std::string buffer_;
  int line_number_ = 0;
};

std::vector<std::string_view> splitWhitespace(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t pos = 0;
  while (pos < line.size()) {
    const auto start = line.find_first_not_of(" \t", pos);
    if (start == std::string_view::npos) break;
    auto end = line.find_first_of(" \t", start);
    if (end == std::string_view::npos) end = line.size();
    fields.push_back(line.substr(start, end - start));
    pos = end;
  }
  return fields;
}

std::vector<std::string_view> splitCommas(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t pos = 0;
  while (true) {
    const auto end = line.find(',', pos);
    fields.push_back(trim(line.substr(pos, end == std::string_view::npos ? end : end - pos)));
    if (end == std::string_view::npos) break;
    pos = end + 1;
  }
  return fields;
}

double parseDouble(const LineReader& reader, std::string_view field, int column) {
  if (!field.empty() && field.front() == '+') field.remove_prefix(1);
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
  if (ec != std::errc() || ptr != field.data() + field.size() || field.empty()) {
    reader.fail("column " + std::to_string(column) + ": '" + std::string(field) +
                "' is not a number");
  }
  if (!std::isfinite(value)) {
    reader.fail("column " + std::to_string(column) + ": value '" + std::string(field) +
                "' is not finite");
  }
  return value;
}

std::int64_t parseNanoseconds(const LineReader& reader, std::string_view field) {
  std::int64_t value = 0;
  const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
  if (ec != std::errc() || ptr != field.data() + field.size() || field.empty()) {
    reader.fail("column 1: '" + std::string(field) +
                "' is not an integer timestamp in nanoseconds");
  }
  return value;
}

// Integer nanoseconds, or a floating-point number of nanoseconds as some estimators write.
std::int64_t parseStampNanoseconds(const LineReader& reader, std::string_view field) {
  std::int64_t value = 0;
  const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
  if (ec == std::errc() && ptr == field.data() + field.size() && !field.empty()) return value;
  const double as_double = parseDouble(reader, field, 1);
  if (std::abs(as_double) > 9.2e18) reader.fail("column 1: timestamp out of range");
  return static_cast<std::int64_t>(std::llround(as_double));
}

Eigen::Vector3d parseVector3(const LineReader& reader, const std::vector<std::string_view>& fields,
                             std::size_t first) {
  return {parseDouble(reader, fields[first], static_cast<int>(first) + 1),
          parseDouble(reader, fields[first + 1], static_cast<int>(first) + 2),
          parseDouble(reader, fields[first + 2], static_cast<int>(first) + 3)};
}

Eigen::Quaterniond checkedUnitQuaternion(const LineReader& reader, double w, double x, double y,
                                         double z) {
  Eigen::Quaterniond q(w, x, y, z);
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > kQuaternionNormTolerance) {
    std::ostringstream msg;
    msg << "quaternion has norm " << norm << ", expected 1 (wrong column order?)";
    reader.fail(msg.str());
  }
  // Leave (numerically) unit input untouched so that write → read round trips are exact.
  if (std::abs(norm - 1.0) > 1e-12) q.coeffs() /= norm;
  return q;
}

void requireFieldCount(const LineReader& reader, std::size_t actual, std::size_t expected,
                       const std::string& layout) {
  if (actual != expected) {
    reader.fail("expected " + std::to_string(expected) + " fields (" + layout + "), found " +
                std::to_string(actual));
  }
}

// Enforces strictly increasing stamps; remembers the line of the previous one for the message.
// T is double (seconds, TUM) or std::int64_t (nanoseconds, EuRoC) so messages show the file's
// own numbers.
template <typename T>
class MonotonicityCheck {
 public:
  explicit MonotonicityCheck(StampOrder order = StampOrder::kStrictlyIncreasing) : order_(order) {}
  void check(const LineReader& reader, T t) {
    const bool ordered =
        order_ == StampOrder::kNonDecreasing ? !(t < previous_t_) : t > previous_t_;
    if (has_previous_ && !ordered) {
      std::ostringstream msg;
      msg.precision(std::numeric_limits<double>::max_digits10);
      msg << "timestamp " << t
          << (order_ == StampOrder::kNonDecreasing ? " goes backwards" : " does not increase")
          << " (previous row, line " << previous_line_ << ", has " << previous_t_
          << "); timestamps must be "
          << (order_ == StampOrder::kNonDecreasing ? "non-decreasing" : "strictly increasing");
      reader.fail(msg.str());
    }
    has_previous_ = true;
    previous_t_ = t;
    previous_line_ = reader.lineNumber();
  }

 private:
  StampOrder order_;
  bool has_previous_ = false;
  T previous_t_{};
  int previous_line_ = 0;
};

void appendShortest(std::string& out, double value) {
  std::array<char, 32> buffer{};
  const auto [ptr, ec] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  if (ec != std::errc()) throw std::runtime_error("cannot format number");
  out.append(buffer.data(), ptr);
}

constexpr const char* kTumLayout = "timestamp tx ty tz qx qy qz qw";
constexpr const char* kEurocGtLayout =
    "t_ns, px, py, pz, qw, qx, qy, qz[, vx, vy, vz, bgx, bgy, bgz, bax, bay, baz]";
constexpr const char* kEurocImuLayout = "t_ns, wx, wy, wz, ax, ay, az";

}  // namespace

double nanosecondsToSeconds(std::int64_t t_ns) {
  const std::int64_t whole = t_ns / 1000000000;
  const std::int64_t rest = t_ns % 1000000000;
  return static_cast<double>(whole) + static_cast<double>(rest) * 1e-9;
}

std::size_t countRepeatedStamps(const Trajectory& trajectory) {
  std::size_t repeated = 0;
  for (std::size_t i = 1; i < trajectory.size(); ++i) {
    if (trajectory[i].t == trajectory[i - 1].t) ++repeated;
  }
  return repeated;
}

Trajectory readTumTrajectory(const std::string& path, StampOrder order) {
  LineReader reader(path);
  MonotonicityCheck<double> monotonic(order);
  Trajectory trajectory;
  std::string_view line;
  while (reader.next(line)) {
    const auto fields = splitWhitespace(line);
    if (fields.size() != 8 && line.find(',') != std::string_view::npos) {
      reader.fail(std::string("expected whitespace-separated TUM fields (") + kTumLayout +
                  "), found commas (EuRoC csv?)");
    }
    requireFieldCount(reader, fields.size(), 8, kTumLayout);
    StampedPose pose;
    pose.t = parseDouble(reader, fields[0], 1);
    pose.p = parseVector3(reader, fields, 1);
    const double qx = parseDouble(reader, fields[4], 5);
    const double qy = parseDouble(reader, fields[5], 6);
    const double qz = parseDouble(reader, fields[6], 7);
    const double qw = parseDouble(reader, fields[7], 8);
    pose.q = checkedUnitQuaternion(reader, qw, qx, qy, qz);
    monotonic.check(reader, pose.t);
    trajectory.push_back(pose);
  }
  return trajectory;
}

void writeTumTrajectory(const std::string& path, const Trajectory& trajectory,
                        const std::string& header) {
  std::string out;
  out.reserve(trajectory.size() * 120 + header.size() + 64);
  if (!header.empty()) {
    std::istringstream lines(header);
    std::string header_line;
    while (std::getline(lines, header_line)) out += "# " + header_line + "\n";
  }
  out += "# ";
  out += kTumLayout;
  out += "\n";
  for (const auto& pose : trajectory) {
    const double values[8] = {pose.t,     pose.p.x(), pose.p.y(), pose.p.z(),
                              pose.q.x(), pose.q.y(), pose.q.z(), pose.q.w()};
    for (int i = 0; i < 8; ++i) {
      if (i > 0) out += ' ';
      appendShortest(out, values[i]);
    }
    out += '\n';
  }
  writeFileAtomically(path, out);
}

Trajectory readKittiPoses(const std::string& path) {
  LineReader reader(path);
  Trajectory trajectory;
  std::string_view line;
  while (reader.next(line)) {
    const auto fields = splitWhitespace(line);
    requireFieldCount(reader, fields.size(), 12,
                      "r11 r12 r13 tx r21 r22 r23 ty r31 r32 r33 tz, a 3x4 pose row by row");
    Eigen::Matrix<double, 3, 4> T;
    for (int k = 0; k < 12; ++k) T(k / 4, k % 4) = parseDouble(reader, fields[k], k + 1);
    const Eigen::Matrix3d R = T.leftCols<3>();
    const double orthogonality = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
    if (orthogonality > kQuaternionNormTolerance || R.determinant() < 0.0) {
      std::ostringstream msg;
      msg << "rotation part is not a rotation (|RᵀR − I| = " << orthogonality
          << ", det = " << R.determinant() << "); expected a KITTI 3x4 pose row by row";
      reader.fail(msg.str());
    }
    StampedPose pose;
    pose.t = static_cast<double>(trajectory.size());
    pose.p = T.col(3);
    pose.q = Eigen::Quaterniond(R).normalized();
    trajectory.push_back(pose);
  }
  return trajectory;
}

std::vector<EurocGroundTruthSample> readEurocGroundTruth(const std::string& path,
                                                         StampOrder order) {
  LineReader reader(path);
  MonotonicityCheck<std::int64_t> monotonic(order);
  std::vector<EurocGroundTruthSample> samples;
  std::string_view line;
  while (reader.next(line)) {
    const auto fields = splitCommas(line);
    if (fields.size() < 8) {
      reader.fail(std::string("expected at least 8 comma-separated fields (") + kEurocGtLayout +
                  "), found " + std::to_string(fields.size()));
    }
    EurocGroundTruthSample sample;
    sample.t_ns = parseStampNanoseconds(reader, fields[0]);
    sample.t = nanosecondsToSeconds(sample.t_ns);
    for (std::size_t k = 8; k < fields.size(); ++k) {
      parseDouble(reader, fields[k], static_cast<int>(k) + 1);  // evo reads every column
    }
    sample.p = parseVector3(reader, fields, 1);
    const double qw = parseDouble(reader, fields[4], 5);
    const double qx = parseDouble(reader, fields[5], 6);
    const double qy = parseDouble(reader, fields[6], 7);
    const double qz = parseDouble(reader, fields[7], 8);
    sample.q = checkedUnitQuaternion(reader, qw, qx, qy, qz);
    if (fields.size() == 17) {
      sample.v = parseVector3(reader, fields, 8);
      sample.gyro_bias = parseVector3(reader, fields, 11);
      sample.accel_bias = parseVector3(reader, fields, 14);
    }
    monotonic.check(reader, sample.t_ns);
    samples.push_back(sample);
  }
  return samples;
}

std::vector<ImuSample> readEurocImu(const std::string& path) {
  LineReader reader(path);
  MonotonicityCheck<std::int64_t> monotonic;
  std::vector<ImuSample> samples;
  std::string_view line;
  while (reader.next(line)) {
    const auto fields = splitCommas(line);
    requireFieldCount(reader, fields.size(), 7, kEurocImuLayout);
    const std::int64_t t_ns = parseNanoseconds(reader, fields[0]);
    ImuSample sample;
    sample.t = nanosecondsToSeconds(t_ns);
    sample.gyro = parseVector3(reader, fields, 1);
    sample.accel = parseVector3(reader, fields, 4);
    monotonic.check(reader, t_ns);
    samples.push_back(sample);
  }
  return samples;
}

std::vector<EurocImageEntry> readEurocImageIndex(const std::string& path) {
  LineReader reader(path);
  MonotonicityCheck<std::int64_t> monotonic;
  std::vector<EurocImageEntry> entries;
  std::string_view line;
  while (reader.next(line)) {
    const auto fields = splitCommas(line);
    requireFieldCount(reader, fields.size(), 2, "t_ns, filename");
    EurocImageEntry entry;
    entry.t_ns = parseNanoseconds(reader, fields[0]);
    entry.t = nanosecondsToSeconds(entry.t_ns);
    if (fields[1].empty()) reader.fail("column 2: empty image filename");
    entry.filename = std::string(fields[1]);
    monotonic.check(reader, entry.t_ns);
    entries.push_back(std::move(entry));
  }
  return entries;
}

Trajectory toTrajectory(const std::vector<EurocGroundTruthSample>& ground_truth) {
  Trajectory trajectory;
  trajectory.reserve(ground_truth.size());
  for (const auto& sample : ground_truth) trajectory.push_back({sample.t, sample.p, sample.q});
  return trajectory;
}

std::string findEurocGroundTruthFile(const std::string& path) {
  if (!fs::is_directory(path)) return path;
  const fs::path root(path);
  for (const fs::path& candidate :
       {root / "state_groundtruth_estimate0" / "data.csv", root / "gt0" / "data.csv",
        root / "mav0" / "state_groundtruth_estimate0" / "data.csv",
        root / "mav0" / "gt0" / "data.csv"}) {
    if (fs::is_regular_file(candidate)) return candidate.string();
  }
  throw DatasetFormatError(path, 0,
                           "directory holds no EuRoC ground truth "
                           "(state_groundtruth_estimate0/data.csv or gt0/data.csv, also "
                           "under mav0/)");
}

TrajectoryFileFormat detectTrajectoryFormat(const std::string& path) {
  if (fs::is_directory(path)) return TrajectoryFileFormat::kEurocCsv;
  const std::string extension = fs::path(path).extension().string();
  if (extension == ".csv") return TrajectoryFileFormat::kEurocCsv;
  LineReader reader(path);
  std::string_view line;
  if (!reader.next(line)) return TrajectoryFileFormat::kTum;  // empty: either works
  const bool text_extension = extension == ".txt" || extension == ".tum" || extension == ".kitti";
  if (!text_extension && line.find(',') != std::string_view::npos) {
    return TrajectoryFileFormat::kEurocCsv;
  }
  return splitWhitespace(line).size() == 12 ? TrajectoryFileFormat::kKitti
                                            : TrajectoryFileFormat::kTum;
}

TrajectoryFileFormat parseTrajectoryFormat(const std::string& name) {
  if (name == "tum") return TrajectoryFileFormat::kTum;
  if (name == "euroc") return TrajectoryFileFormat::kEurocCsv;
  if (name == "kitti") return TrajectoryFileFormat::kKitti;
  throw std::invalid_argument("unknown trajectory format '" + name +
                              "'; expected one of: tum, euroc, kitti");
}

std::string toString(TrajectoryFileFormat format) {
  switch (format) {
    case TrajectoryFileFormat::kTum:
      return "tum";
    case TrajectoryFileFormat::kEurocCsv:
      return "euroc";
    case TrajectoryFileFormat::kKitti:
      return "kitti";
  }
  return "unknown";
}

Trajectory readTrajectory(const std::string& path, TrajectoryFileFormat format) {
  switch (format) {
    case TrajectoryFileFormat::kEurocCsv:
      return toTrajectory(readEurocGroundTruth(findEurocGroundTruthFile(path)));
    case TrajectoryFileFormat::kKitti:
      return readKittiPoses(path);
    case TrajectoryFileFormat::kTum:
      break;
  }
  return readTumTrajectory(path);
}

Trajectory readTrajectory(const std::string& path) {
  return readTrajectory(path, detectTrajectoryFormat(path));
}

}  // namespace vipsodom::datasets
