// Private helper of the slot detector: reads a flat YAML map of numeric options, rejecting
// unknown keys and non-numeric values with a message naming the key and the accepted ones.
#pragma once

#include <yaml-cpp/yaml.h>
#include <string>
#include <utility>
#include <vector>

namespace vipsodom::perception::detail {

struct NumericOption {
  std::string key;
  double* value;
};

// Keys in `ignored` (e.g. `type`, handled by the caller) are skipped.
void readNumericOptions(const YAML::Node& node, const std::string& context,
                        const std::vector<NumericOption>& options,
                        const std::vector<std::string>& ignored = {});

}  // namespace vipsodom::perception::detail
