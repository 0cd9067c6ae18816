#pragma once

#include <set>
#include <string>

#include "vipsodom/graph/variable_types.h"

namespace YAML {
class Node;
}

namespace vipsodom::factors {

// YAML helpers shared by the factor configs.

// Parses `{translation: [x, y, z], rotation_xyzw: [x, y, z, w]}` (rotation optional,
// identity by default); `context` names the config key in error messages.
Pose3 parsePose3(const YAML::Node& node, const std::string& context);

// Throws std::invalid_argument("<context>.<key>: unknown key; accepted keys: ...") for a key
// of the map `node` outside `allowed` (and "<context>: expected a map" for a non-map).
void checkAllowedKeys(const YAML::Node& node, const std::string& context,
                      const std::set<std::string>& allowed);

}  // namespace vipsodom::factors
