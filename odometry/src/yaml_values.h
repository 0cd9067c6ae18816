// Private helpers of the odometry configs: typed reads of one YAML value with messages that
// name "<context>.<key>" and the line, as every config of the project does.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <stdexcept>
#include <string>

namespace vipsodom::odometry::yaml_values {

inline std::string where(const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  return mark.line >= 0 ? " (line " + std::to_string(mark.line + 1) + ")" : "";
}

// Reads node[key] into *value when present; a present key of the wrong type throws.
inline void readDouble(const YAML::Node& node, const std::string& key, const std::string& context,
                       double* value) {
  const YAML::Node item = node[key];
  if (!item) return;
  double parsed = 0.0;
  try {
    parsed = item.as<double>();
  } catch (const YAML::Exception&) {
    throw std::invalid_argument(context + "." + key + where(item) + ": expected a number");
  }
  if (!std::isfinite(parsed))
    throw std::invalid_argument(context + "." + key + where(item) + ": expected a finite number");
  *value = parsed;
}

inline void readBool(const YAML::Node& node, const std::string& key, const std::string& context,
                     bool* value) {
  const YAML::Node item = node[key];
  if (!item) return;
  try {
    *value = item.as<bool>();
  } catch (const YAML::Exception&) {
    throw std::invalid_argument(context + "." + key + where(item) + ": expected true or false");
  }
}

inline void readInt(const YAML::Node& node, const std::string& key, const std::string& context,
                    int* value) {
  const YAML::Node item = node[key];
  if (!item) return;
  try {
    *value = item.as<int>();
  } catch (const YAML::Exception&) {
    throw std::invalid_argument(context + "." + key + where(item) + ": expected an integer");
  }
}

}  // namespace vipsodom::odometry::yaml_values
