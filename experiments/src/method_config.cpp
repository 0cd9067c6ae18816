#include "vipsodom/experiments/method_config.h"
#include "vipsodom/experiments/shipped_files.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace vipsodom::experiments {
namespace fs = std::filesystem;

namespace {

bool isNamePart(const std::string& text) {
  return !text.empty() && std::all_of(text.begin(), text.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
}

std::vector<std::string> splitKey(const std::string& key) {
  std::vector<std::string> parts;
  std::stringstream stream(key);
  std::string part;
  while (std::getline(stream, part, '.')) parts.push_back(part);
  if (!key.empty() && key.back() == '.') parts.emplace_back();
  return parts;
}

std::string joinKeys(const YAML::Node& map) {
  std::string keys;
  for (const auto& entry : map) {
    keys += (keys.empty() ? "" : ", ") + entry.first.as<std::string>();
  }
  return keys.empty() ? "(none)" : keys;
}

bool endsWith(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

fs::path findConfigDirectory(const std::string& explicit_directory) {
  return findShippedDirectory("configs", "methods", "VIPSODOM_CONFIG_DIR", explicit_directory,
                              "method configs (a directory with methods/)",
                              "(set VIPSODOM_CONFIG_DIR or give the method as a path)");
}

bool looksLikeConfigPath(const std::string& text) {
  return text.find('/') != std::string::npos || endsWith(text, ".yaml") || endsWith(text, ".yml");
}

std::vector<std::string> availableMethods(const std::string& config_directory) {
  std::vector<std::string> names;
  const fs::path methods = findConfigDirectory(config_directory) / "methods";
  for (const auto& entry : fs::directory_iterator(methods)) {
    if (entry.is_regular_file() && entry.path().extension() == ".yaml") {
      names.push_back(entry.path().stem().string());
    }
  }
  std::sort(names.begin(), names.end());
  return names;
}

fs::path resolveMethodPath(const std::string& name_or_path, const std::string& config_directory) {
  if (looksLikeConfigPath(name_or_path)) {
    const fs::path file = fs::absolute(name_or_path).lexically_normal();
    if (!fs::is_regular_file(file)) {
      throw std::invalid_argument("method config '" + name_or_path + "': no such file");
    }
    return file;
  }
  if (!isNamePart(name_or_path)) {
    throw std::invalid_argument("method '" + name_or_path +
                                "': expected a method name ([A-Za-z0-9_-]) or a path to a YAML "
                                "file");
  }
  const fs::path directory = findConfigDirectory(config_directory);
  const fs::path file = directory / "methods" / (name_or_path + ".yaml");
  if (!fs::is_regular_file(file)) {
    std::string known;
    for (const std::string& name : availableMethods(directory.string())) {
      known += (known.empty() ? "" : ", ") + name;
    }
    throw std::invalid_argument("unknown method '" + name_or_path + "' (no " + file.string() +
                                "); available: " + (known.empty() ? "(none)" : known));
  }
  return file;
}

ConfigOverride parseOverride(const std::string& text) {
  const auto equals = text.find('=');
  if (equals == std::string::npos) {
    throw std::invalid_argument("override '" + text + "': expected key.path=value");
  }
  ConfigOverride parsed{text.substr(0, equals), text.substr(equals + 1)};
  const auto parts = splitKey(parsed.key);
  if (parts.empty() || !std::all_of(parts.begin(), parts.end(), isNamePart)) {
    throw std::invalid_argument("override '" + text + "': key '" + parsed.key +
                                "' is not a dotted config path (parts of [A-Za-z0-9_-] joined by "
                                "'.')");
  }
  if (parsed.value.empty()) {
    throw std::invalid_argument("override '" + text + "': empty value (write key=value)");
  }
  return parsed;
}

YAML::Node lookupKey(const YAML::Node& root, const std::string& key) {
  YAML::Node current;
  current.reset(root);  // lookups below go through const operator[], which never adds keys
  for (const std::string& part : splitKey(key)) {
    if (!current.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node& as_const = current;
    const YAML::Node child = as_const[part];
    if (!child.IsDefined()) return YAML::Node(YAML::NodeType::Undefined);
    current.reset(child);  // rebinds (operator= would overwrite the node itself)
  }
  return current;
}

void applyOverride(YAML::Node& root, const ConfigOverride& override_value,
                   const std::string& context) {
  const std::string where = context + ": --set " + override_value.key;
  YAML::Node value;
  try {
    value = YAML::Load(override_value.value);
  } catch (const YAML::Exception& error) {
    throw std::invalid_argument(where + "=" + override_value.value + ": invalid YAML value (" +
                                error.msg + ")");
  }
  const auto parts = splitKey(override_value.key);
  YAML::Node current;
  current.reset(root);
  std::string path;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const std::string parent = path.empty() ? "the top level" : "'" + path + "'";
    if (!current.IsMap()) {
      throw std::invalid_argument(where + ": " + parent + " is not a map, cannot set '" + parts[i] +
                                  "' in it");
    }
    const YAML::Node& as_const = current;
    if (!as_const[parts[i]].IsDefined()) {
      throw std::invalid_argument(where + ": no key '" + parts[i] + "' in " + parent +
                                  " (keys there: " + joinKeys(current) +
                                  "); an override may only change an existing key");
    }
    path += (path.empty() ? "" : ".") + parts[i];
    if (i + 1 == parts.size()) {
      current[parts[i]] = value;
    } else {
      current.reset(current[parts[i]]);
    }
  }
}

std::string MethodConfig::context() const { return "method " + name + " (" + file.string() + ")"; }

MethodConfig loadMethodConfig(const std::string& name_or_path,
                              const std::vector<ConfigOverride>& overrides,
                              const std::string& config_directory) {
  MethodConfig method;
  method.file = resolveMethodPath(name_or_path, config_directory);
  method.name = method.file.stem().string();
  try {
    method.config = YAML::LoadFile(method.file.string());
  } catch (const YAML::Exception& error) {
    throw std::runtime_error(method.file.string() + ":" + std::to_string(error.mark.line + 1) +
                             ": " + error.msg);
  }
  if (!method.config.IsMap()) {
    throw std::invalid_argument(method.context() + ": expected a YAML map at the top level");
  }
  for (const ConfigOverride& override_value : overrides) {
    applyOverride(method.config, override_value, method.context());
    method.overrides.push_back(override_value);
  }
  return method;
}

std::string resolvedConfigYaml(const YAML::Node& config, const std::string& header_comment) {
  std::string text;
  std::stringstream header(header_comment);
  std::string line;
  while (std::getline(header, line)) text += "# " + line + "\n";
  YAML::Emitter emitter;
  emitter << config;
  return text + emitter.c_str() + "\n";
}

std::string yamlValueText(const YAML::Node& value) {
  YAML::Emitter emitter;
  emitter << YAML::Flow << value;
  return emitter.c_str();
}

}  // namespace vipsodom::experiments
