#include "cli_testing.h"

#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

namespace vipsodom::testing {

std::string cliPath() {
  const char* cli = std::getenv("VIPSODOM_CLI");
  return cli ? cli : "";
}

int runCli(const std::string& arguments, const std::filesystem::path& log) {
  const std::string command = "'" + cliPath() + "' " + arguments + " > '" + log.string() + "' 2>&1";
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string readAll(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

}  // namespace vipsodom::testing
