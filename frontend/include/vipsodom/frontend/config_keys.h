// A table of a config block's scalar keys (name → member), read from and written to YAML in one
// place, so that an options struct's reader, its writer and its "accepted keys" message cannot
// disagree. Used by the LOAM feature options and the A-LOAM estimator config.
#pragma once

#include <yaml-cpp/yaml.h>

#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace vipsodom::frontend {

struct ConfigKeyTable {
  std::vector<std::pair<std::string, double*>> numbers;
  std::vector<std::pair<std::string, int*>> integers;
  std::vector<std::pair<std::string, bool*>> flags;

  // Reads every key of `node` present in the table; a key neither in the table nor in
  // `handled_elsewhere` is an error "<context>.<key>: unknown key (accepted: ...)".
  void read(const YAML::Node& node, const std::string& context,
            const std::set<std::string>& handled_elsewhere = {}) const {
    if (!node) return;
    if (!node.IsMap()) throw std::invalid_argument(context + ": expected a map");
    for (const auto& item : node) {
      const std::string key = item.first.as<std::string>();
      if (handled_elsewhere.count(key)) continue;
      bool flag = false;
      try {
        if (double* n = find(numbers, key)) {
          *n = item.second.as<double>();
        } else if (int* i = find(integers, key)) {
          *i = item.second.as<int>();
        } else if (bool* f = find(flags, key)) {
          flag = true;
          *f = item.second.as<bool>();
        } else {
          throw std::invalid_argument(context + "." + key + ": unknown key (accepted: " +
                                      acceptedKeys(handled_elsewhere) + ")");
        }
      } catch (const YAML::Exception&) {
        throw std::invalid_argument(context + "." + key + ": expected a " +
                                    (flag ? "boolean" : "number"));
      }
    }
  }

  void write(YAML::Node* node) const {
    for (const auto& [name, value] : numbers) (*node)[name] = *value;
    for (const auto& [name, value] : integers) (*node)[name] = *value;
    for (const auto& [name, value] : flags) (*node)[name] = *value;
  }

  std::string acceptedKeys(const std::set<std::string>& extra = {}) const {
    std::string list;
    auto add = [&](const std::string& name) { list += (list.empty() ? "" : ", ") + name; };
    for (const std::string& name : extra) add(name);
    for (const auto& entry : numbers) add(entry.first);
    for (const auto& entry : integers) add(entry.first);
    for (const auto& entry : flags) add(entry.first);
    return list;
  }

 private:
  template <typename T>
  static T* find(const std::vector<std::pair<std::string, T*>>& table, const std::string& key) {
    for (const auto& [name, value] : table)
      if (name == key) return value;
    return nullptr;
  }
};

}  // namespace vipsodom::frontend
