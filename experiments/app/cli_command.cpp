#include "cli_command.h"

#include <iostream>

namespace po = boost::program_options;

namespace vipsodom::cli {

bool parseArguments(const std::string& command_name, const std::string& usage,
                    po::options_description& options,
                    const po::positional_options_description& positional,
                    const std::vector<std::string>& args, po::variables_map& vm) {
  options.add_options()("help,h", "show this help");
  po::store(po::command_line_parser(args).options(options).positional(positional).run(), vm);
  if (vm.count("help")) {
    std::cout << "usage: vipsodom " << command_name << " " << usage << "\n\n" << options << "\n";
    return false;
  }
  po::notify(vm);
  return true;
}

}  // namespace vipsodom::cli
