#include "vipsodom/experiments/shipped_files.h"

#include <cstdlib>
#include <stdexcept>
#include <vector>

namespace vipsodom::experiments {

namespace fs = std::filesystem;

fs::path findShippedDirectory(const std::string& name, const std::string& marker,
                              const std::string& env_var, const std::string& explicit_directory,
                              const std::string& what, const std::string& hint) {
  std::vector<fs::path> candidates;
  if (!explicit_directory.empty()) {
    candidates.push_back(explicit_directory);
  } else {
    if (const char* env = std::getenv(env_var.c_str())) candidates.push_back(env);
    std::error_code ec;
    const fs::path executable = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) {
      const fs::path bin = executable.parent_path();
      candidates.push_back(bin / ".." / "experiments" / name);
      candidates.push_back(bin / ".." / ".." / "experiments" / name);
      candidates.push_back(bin / ".." / "share" / "vipsodom" / name);
    }
    candidates.push_back(fs::current_path() / "experiments" / name);
  }
  std::string tried;
  for (const fs::path& candidate : candidates) {
    if (fs::exists(candidate / marker)) return fs::weakly_canonical(candidate);
    tried += "\n  " + candidate.string();
  }
  throw std::runtime_error(what + " not found; tried:" + tried + "\n" + hint);
}

}  // namespace vipsodom::experiments
