#include "vipsodom/experiments/results_tree.h"

// PropertyTree's JSON parser includes the deprecated boost/bind.hpp; keep its placeholders
// global (as it expects) without the deprecation message.
#ifndef BOOST_BIND_GLOBAL_PLACEHOLDERS
#define BOOST_BIND_GLOBAL_PLACEHOLDERS
#endif

#include <algorithm>
#include <boost/property_tree/json_parser.hpp>
#include <boost/property_tree/ptree.hpp>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "vipsodom/experiments/atomic_file.h"
#include "vipsodom/experiments/evaluation.h"

namespace vipsodom::experiments {
namespace fs = std::filesystem;
namespace pt = boost::property_tree;

namespace {

bool allCharsIn(const std::string& text, const std::string& extra) {
  return std::all_of(text.begin(), text.end(), [&](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || extra.find(c) != std::string::npos;
  });
}

void checkPathPart(const std::string& part, const char* what) {
  if (part.empty() || part == "." || part == ".." || part.find('/') != std::string::npos ||
      part.find('\0') != std::string::npos) {
    throw std::invalid_argument(std::string("results tree: invalid ") + what + " '" + part +
                                "' (must be a non-empty folder name without '/')");
  }
}

constexpr const char* kKeyChars = "_.";
constexpr const char* kValueChars = "_.+-";

// Shortest text that reads back as the same double; "null" for NaN/inf (not JSON numbers).
std::string jsonNumber(double value) {
  if (!std::isfinite(value)) return "null";
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

std::string jsonString(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char escaped[8];
          std::snprintf(escaped, sizeof(escaped), "\\u%04x", c);
          out += escaped;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

// Reads the JSON values (PropertyTree keeps everything as text) with messages naming the key.
class JsonFields {
 public:
  JsonFields(const pt::ptree& tree, std::string source) : tree_(tree), source_(std::move(source)) {}

  std::string text(const std::string& key) const {
    const auto child = tree_.get_child_optional(key);
    if (!child) fail("missing key '" + key + "'");
    if (!child->empty()) fail("key '" + key + "': expected a value, got an object or array");
    return child->data();
  }
  std::string textOr(const std::string& key, const std::string& fallback) const {
    return tree_.get_child_optional(key) ? text(key) : fallback;
  }
  // null (as PropertyTree reports it) reads as NaN.
  double number(const std::string& key, const pt::ptree* node = nullptr) const {
    const std::string value = node ? node->get<std::string>(key, "") : text(key);
    if (node && !node->get_child_optional(key)) fail("missing key '" + key + "'");
    if (value == "null") return std::numeric_limits<double>::quiet_NaN();
    double parsed = 0.0;
    const auto result = std::from_chars(value.data(), value.data() + value.size(), parsed);
    if (result.ec != std::errc() || result.ptr != value.data() + value.size()) {
      fail("key '" + key + "': expected a number, got '" + value + "'");
    }
    return parsed;
  }
  long integer(const std::string& key, const pt::ptree* node = nullptr) const {
    const double value = number(key, node);
    if (!std::isfinite(value) || value != std::floor(value)) {
      fail("key '" + key + "': expected an integer");
    }
    return static_cast<long>(value);
  }
  [[noreturn]] void fail(const std::string& problem) const {
    throw std::runtime_error(source_ + ": " + problem);
  }

 private:
  const pt::ptree& tree_;
  std::string source_;
};

}  // namespace

fs::path runDirectory(const fs::path& root, const RunId& id) {
  checkPathPart(id.sweep, "sweep");
  checkPathPart(id.method, "method");
  checkPathPart(id.lot, "lot");
  checkPathPart(id.trajectory, "trajectory");
  if (id.seed < 0) {
    throw std::invalid_argument("results tree: seed must be >= 0, got " + std::to_string(id.seed));
  }
  return root / id.sweep / id.method / id.lot / id.trajectory / ("seed" + std::to_string(id.seed));
}

std::optional<int> parseSeedFolder(const std::string& folder) {
  if (folder.size() < 5 || folder.compare(0, 4, "seed") != 0) return std::nullopt;
  int seed = 0;
  const char* begin = folder.data() + 4;
  const char* end = folder.data() + folder.size();
  const auto result = std::from_chars(begin, end, seed);
  if (result.ec != std::errc() || result.ptr != end || seed < 0) return std::nullopt;
  if (std::to_string(seed) != std::string(begin, end)) return std::nullopt;  // "seed01"
  return seed;
}

std::string methodFolderName(const std::string& method, const ConfigOverrides& overrides) {
  if (method.empty() || !allCharsIn(method, "_-")) {
    throw std::invalid_argument("method name '" + method +
                                "': expected letters, digits, '_' or '-' only");
  }
  std::string name = method;
  char separator = '@';
  for (const auto& [key, value] : overrides) {
    if (key.empty() || !allCharsIn(key, kKeyChars)) {
      throw std::invalid_argument("override key '" + key + "' of method '" + method +
                                  "': expected a dotted config key ([A-Za-z0-9_.])");
    }
    if (value.empty() || !allCharsIn(value, kValueChars)) {
      throw std::invalid_argument("override " + key + "='" + value + "' of method '" + method +
                                  "': a swept value in a folder name must be a plain scalar "
                                  "([A-Za-z0-9_.+-])");
    }
    name += separator + key + "=" + value;
    separator = ',';
  }
  return name;
}

MethodFolder parseMethodFolderName(const std::string& folder) {
  MethodFolder parsed;
  const auto at = folder.find('@');
  parsed.method = folder.substr(0, at);
  if (at != std::string::npos) {
    std::stringstream list(folder.substr(at + 1));
    std::string item;
    while (std::getline(list, item, ',')) {
      const auto equals = item.find('=');
      if (equals == std::string::npos) {
        throw std::invalid_argument("method folder '" + folder + "': override '" + item +
                                    "' is not key=value");
      }
      parsed.overrides[item.substr(0, equals)] = item.substr(equals + 1);
    }
  }
  // Round trip through the builder: validates every part and rejects unsorted duplicates.
  if (methodFolderName(parsed.method, parsed.overrides) != folder) {
    throw std::invalid_argument("method folder '" + folder +
                                "' is not in canonical form (overrides sorted by key, each "
                                "once): expected '" +
                                methodFolderName(parsed.method, parsed.overrides) + "'");
  }
  return parsed;
}

std::string toString(RunStatus status) { return status == RunStatus::kOk ? "ok" : "fail"; }

void setEvaluation(RunMetrics& metrics, const EvaluationResult& evaluation) {
  metrics.alignment = toString(evaluation.options.alignment);
  metrics.ate_rmse = evaluation.ate.rmse;
  metrics.ate_mean = evaluation.ate.mean;
  metrics.ate_median = evaluation.ate.median;
  metrics.ate_std = evaluation.ate.std;
  metrics.ate_min = evaluation.ate.min;
  metrics.ate_max = evaluation.ate.max;
  metrics.associated_poses = static_cast<long>(evaluation.association.size());
  metrics.trajectory_length_m = evaluation.path_length;
  if (!evaluation.est_aligned.empty()) {
    metrics.duration_s = evaluation.est_aligned.back().t - evaluation.est_aligned.front().t;
  }
}

RunMetrics failedRun(const RunId& id, const std::string& reason) {
  RunMetrics metrics;
  metrics.id = id;
  metrics.status = RunStatus::kFail;
  metrics.failure_reason = reason.empty() ? "unspecified failure" : reason;
  return metrics;
}

std::string toJson(const RunMetrics& m) {
  std::ostringstream out;
  out << "{\n"
      << "  \"schema\": \"vipsodom.run_metrics/1\",\n"
      << "  \"sweep\": " << jsonString(m.id.sweep) << ",\n"
      << "  \"method\": " << jsonString(m.id.method) << ",\n"
      << "  \"lot\": " << jsonString(m.id.lot) << ",\n"
      << "  \"trajectory\": " << jsonString(m.id.trajectory) << ",\n"
      << "  \"seed\": " << m.id.seed << ",\n"
      << "  \"status\": " << jsonString(toString(m.status)) << ",\n"
      << "  \"failure_reason\": " << jsonString(m.failure_reason) << ",\n"
      << "  \"alignment\": " << jsonString(m.alignment) << ",\n"
      << "  \"ate_rmse\": " << jsonNumber(m.ate_rmse) << ",\n"
      << "  \"ate_mean\": " << jsonNumber(m.ate_mean) << ",\n"
      << "  \"ate_median\": " << jsonNumber(m.ate_median) << ",\n"
      << "  \"ate_std\": " << jsonNumber(m.ate_std) << ",\n"
      << "  \"ate_min\": " << jsonNumber(m.ate_min) << ",\n"
      << "  \"ate_max\": " << jsonNumber(m.ate_max) << ",\n"
      << "  \"associated_poses\": " << m.associated_poses << ",\n"
      << "  \"trajectory_length_m\": " << jsonNumber(m.trajectory_length_m) << ",\n"
      << "  \"duration_s\": " << jsonNumber(m.duration_s) << ",\n"
      << "  \"wall_time_s\": " << jsonNumber(m.wall_time_s) << ",\n"
      << "  \"estimator\": " << jsonString(m.estimator) << ",\n"
      << "  \"data_source\": " << jsonString(m.data_source) << ",\n"
      << "  \"estimated_poses\": " << m.estimated_poses << ",\n"
      << "  \"resets\": " << m.resets << ",\n"
      << "  \"evaluated\": " << (m.evaluated ? "true" : "false") << ",\n"
      << "  \"warnings\": [";
  for (std::size_t i = 0; i < m.warnings.size(); ++i)
    out << (i ? ", " : "") << jsonString(m.warnings[i]);
  out << "],\n"
      << "  \"stats\": {";
  std::size_t stat_index = 0;
  for (const auto& [name, value] : m.stats) {
    out << (stat_index++ ? ",\n" : "\n") << "    " << jsonString(name) << ": " << jsonNumber(value);
  }
  out << (m.stats.empty() ? "},\n" : "\n  },\n") << "  \"timings\": [";
  for (std::size_t i = 0; i < m.timings.size(); ++i) {
    const StageTiming& t = m.timings[i];
    out << (i ? ",\n" : "\n") << "    {\"stage\": " << jsonString(t.stage)
        << ", \"calls\": " << t.calls << ", \"total_s\": " << jsonNumber(t.total_s)
        << ", \"max_s\": " << jsonNumber(t.max_s) << "}";
  }
  out << (m.timings.empty() ? "]\n" : "\n  ]\n") << "}\n";
  return out.str();
}

RunMetrics parseRunMetricsJson(const std::string& text, const std::string& source) {
  pt::ptree tree;
  try {
    std::istringstream in(text);
    pt::read_json(in, tree);
  } catch (const pt::json_parser_error& error) {
    throw std::runtime_error(source + ":" + std::to_string(error.line()) +
                             ": invalid JSON: " + error.message());
  }
  const JsonFields fields(tree, source);
  RunMetrics m;
  m.id.sweep = fields.textOr("sweep", "");
  m.id.method = fields.textOr("method", "");
  m.id.lot = fields.textOr("lot", "");
  m.id.trajectory = fields.textOr("trajectory", "");
  m.id.seed = static_cast<int>(fields.integer("seed"));
  const std::string status = fields.text("status");
  if (status == "ok") {
    m.status = RunStatus::kOk;
  } else if (status == "fail") {
    m.status = RunStatus::kFail;
  } else {
    fields.fail("key 'status': expected \"ok\" or \"fail\", got \"" + status + "\"");
  }
  m.failure_reason = fields.textOr("failure_reason", "");
  m.alignment = fields.text("alignment");
  m.ate_rmse = fields.number("ate_rmse");
  m.ate_mean = fields.number("ate_mean");
  m.ate_median = fields.number("ate_median");
  m.ate_std = fields.number("ate_std");
  m.ate_min = fields.number("ate_min");
  m.ate_max = fields.number("ate_max");
  m.associated_poses = fields.integer("associated_poses");
  m.trajectory_length_m = fields.number("trajectory_length_m");
  m.duration_s = fields.number("duration_s");
  m.wall_time_s = fields.number("wall_time_s");
  const std::string evaluated = fields.textOr("evaluated", "true");
  if (evaluated != "true" && evaluated != "false") {
    fields.fail("key 'evaluated': expected true or false, got '" + evaluated + "'");
  }
  m.evaluated = evaluated == "true";
  if (m.status == RunStatus::kOk && m.evaluated &&
      !(std::isfinite(m.ate_rmse) && m.ate_rmse >= 0.0)) {
    fields.fail("status ok but 'ate_rmse' is not a finite non-negative number");
  }
  m.estimator = fields.textOr("estimator", "");
  m.data_source = fields.textOr("data_source", "");
  if (tree.get_child_optional("estimated_poses"))
    m.estimated_poses = fields.integer("estimated_poses");
  if (tree.get_child_optional("resets")) m.resets = static_cast<int>(fields.integer("resets"));
  if (const auto warnings = tree.get_child_optional("warnings")) {
    for (const auto& [unused, node] : *warnings) m.warnings.push_back(node.data());
  }
  if (const auto stats = tree.get_child_optional("stats")) {
    for (const auto& [name, node] : *stats) {
      // Read the value directly: stat names may contain '.', PropertyTree's path separator.
      const std::string value = node.data();
      double parsed = std::numeric_limits<double>::quiet_NaN();
      const auto result = std::from_chars(value.data(), value.data() + value.size(), parsed);
      if (!node.empty() || (value != "null" && (result.ec != std::errc() ||
                                                result.ptr != value.data() + value.size()))) {
        fields.fail("stats: '" + name + "' is not a number");
      }
      m.stats[name] = value == "null" ? std::numeric_limits<double>::quiet_NaN() : parsed;
    }
  }
  if (const auto timings = tree.get_child_optional("timings")) {
    for (const auto& [unused, node] : *timings) {
      StageTiming timing;
      timing.stage = node.get<std::string>("stage", "");
      if (timing.stage.empty()) fields.fail("timings: an entry without 'stage'");
      timing.calls = fields.integer("calls", &node);
      timing.total_s = fields.number("total_s", &node);
      timing.max_s = fields.number("max_s", &node);
      m.timings.push_back(timing);
    }
  }
  return m;
}

RunMetrics readRunMetrics(const fs::path& metrics_file) {
  std::ifstream in(metrics_file, std::ios::binary);
  if (!in) throw std::runtime_error(metrics_file.string() + ": cannot open");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parseRunMetricsJson(buffer.str(), metrics_file.string());
}

std::string timingsCsv(const std::vector<StageTiming>& timings) {
  std::string text = "stage,calls,total_s,max_s\n";
  for (const StageTiming& t : timings) {
    text += t.stage + "," + std::to_string(t.calls) + "," + jsonNumber(t.total_s) + "," +
            jsonNumber(t.max_s) + "\n";
  }
  return text;
}

std::string tumText(const datasets::Trajectory& trajectory) {
  std::string text = "# timestamp tx ty tz qx qy qz qw\n";
  for (const datasets::StampedPose& pose : trajectory) {
    const double values[8] = {pose.t,     pose.p.x(), pose.p.y(), pose.p.z(),
                              pose.q.x(), pose.q.y(), pose.q.z(), pose.q.w()};
    for (int i = 0; i < 8; ++i) text += (i ? " " : "") + jsonNumber(values[i]);
    text += "\n";
  }
  return text;
}

fs::path writeRunResults(const fs::path& root, const RunId& id,
                         const datasets::Trajectory& trajectory,
                         const std::string& resolved_config_yaml, const RunMetrics& metrics) {
  RunMetrics stored = metrics;
  stored.id = id;
  return writeRunFiles(runDirectory(root, id), trajectory, resolved_config_yaml, stored);
}

fs::path writeRunFiles(const fs::path& directory, const datasets::Trajectory& trajectory,
                       const std::string& resolved_config_yaml, const RunMetrics& metrics,
                       const std::vector<std::pair<std::string, std::string>>& extra_files) {
  // The whole folder is replaced at once, only after every file of the new run is written: a
  // full disk or a crash mid-way leaves the previous complete run (or nothing), never a mix.
  // console.txt is the sweep's log of the `vipsodom run` process writing this folder.
  writeDirectoryAtomically(
      directory,
      [&](const fs::path& staging) {
        if (!trajectory.empty())
          writeFileAtomically(staging / kTrajectoryFile, tumText(trajectory));
        writeFileAtomically(staging / kConfigFile, resolved_config_yaml);
        writeFileAtomically(staging / kTimingsFile, timingsCsv(metrics.timings));
        for (const auto& [name, content] : extra_files)
          writeFileAtomically(staging / name, content);
        writeFileAtomically(staging / kMetricsFile, toJson(metrics));  // marks completion
      },
      {"console.txt"});
  return directory;
}

bool isRunComplete(const fs::path& run_directory) {
  try {
    readRunMetrics(run_directory / kMetricsFile);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

namespace {

std::vector<fs::path> subdirectories(const fs::path& directory) {
  std::vector<fs::path> result;
  for (const auto& entry : fs::directory_iterator(directory)) {
    if (entry.is_directory() && entry.path().filename().string()[0] != '.') {
      result.push_back(entry.path());
    }
  }
  std::sort(result.begin(), result.end());
  return result;
}

}  // namespace

ResultsScan scanResults(const fs::path& root) {
  if (!fs::is_directory(root)) {
    throw std::runtime_error(root.string() + ": not a results directory");
  }
  ResultsScan scan;
  for (const fs::path& sweep : subdirectories(root)) {
    for (const fs::path& method : subdirectories(sweep)) {
      for (const fs::path& lot : subdirectories(method)) {
        for (const fs::path& trajectory : subdirectories(lot)) {
          for (const fs::path& run : subdirectories(trajectory)) {
            const auto seed = parseSeedFolder(run.filename().string());
            if (!seed) {
              scan.incomplete.push_back({run, "not a seed<k> folder"});
              continue;
            }
            const fs::path metrics_file = run / kMetricsFile;
            if (!fs::exists(metrics_file)) {
              scan.incomplete.push_back(
                  {run, std::string(kMetricsFile) + " missing (run interrupted or still running)"});
              continue;
            }
            try {
              CompletedRun completed;
              completed.metrics = readRunMetrics(metrics_file);
              completed.id = {sweep.filename().string(), method.filename().string(),
                              lot.filename().string(), trajectory.filename().string(), *seed};
              completed.directory = run;
              scan.runs.push_back(std::move(completed));
            } catch (const std::exception& error) {
              scan.incomplete.push_back({run, error.what()});
            }
          }
        }
      }
    }
  }
  std::sort(
      scan.incomplete.begin(), scan.incomplete.end(),
      [](const IncompleteRun& a, const IncompleteRun& b) { return a.directory < b.directory; });
  // Directory order is already sorted level by level, except seeds ("seed10" < "seed2").
  std::sort(scan.runs.begin(), scan.runs.end(), [](const CompletedRun& a, const CompletedRun& b) {
    return std::tie(a.id.sweep, a.id.method, a.id.lot, a.id.trajectory, a.id.seed) <
           std::tie(b.id.sweep, b.id.method, b.id.lot, b.id.trajectory, b.id.seed);
  });
  return scan;
}

}  // namespace vipsodom::experiments
