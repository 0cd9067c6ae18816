#pragma once

#include <string>

#include "vipsodom/graph/variable_types.h"

namespace YAML {
class Node;
}

namespace vipsodom::factors {

// Parses `{translation: [x, y, z], rotation_xyzw: [x, y, z, w]}` (rotation optional,
// identity by default); `context` names the config key in error messages.
Pose3 parsePose3(const YAML::Node& node, const std::string& context);

}  // namespace vipsodom::factors
