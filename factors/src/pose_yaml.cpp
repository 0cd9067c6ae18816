#include "vipsodom/factors/pose_yaml.h"

#include <yaml-cpp/yaml.h>

#include <stdexcept>
#include <vector>

namespace vipsodom::factors {

Pose3 parsePose3(const YAML::Node& node, const std::string& context) {
  try {
    if (!node || !node.IsMap() || !node["translation"]) {
      throw std::invalid_argument("expected {translation: [x, y, z], rotation_xyzw: [x, y, z, w]}");
    }
    const auto t = node["translation"].as<std::vector<double>>();
    if (t.size() != 3) throw std::invalid_argument("translation needs 3 numbers");
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    if (node["rotation_xyzw"]) {
      const auto r = node["rotation_xyzw"].as<std::vector<double>>();
      if (r.size() != 4) throw std::invalid_argument("rotation_xyzw needs 4 numbers");
      q = Eigen::Quaterniond(r[3], r[0], r[1], r[2]);
      if (q.norm() < 1e-9) throw std::invalid_argument("rotation_xyzw is zero");
    }
    return Pose3(q.normalized(), Eigen::Vector3d(t[0], t[1], t[2]));
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(context + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(context + ": " + e.what());
  }
}

void checkAllowedKeys(const YAML::Node& node, const std::string& context,
                      const std::set<std::string>& allowed) {
  if (!node.IsMap()) throw std::invalid_argument(context + ": expected a map");
  for (const auto& item : node) {
    const auto key = item.first.as<std::string>();
    if (allowed.count(key)) continue;
    std::string accepted;
    for (const auto& name : allowed) accepted += (accepted.empty() ? "" : ", ") + name;
    throw std::invalid_argument(context + "." + key + ": unknown key; accepted keys: " + accepted);
  }
}

}  // namespace vipsodom::factors
