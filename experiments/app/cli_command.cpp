#include "cli_command.h"

#include <cstdint>
#include <iostream>
#include <typeinfo>
#include <vector>

namespace po = boost::program_options;

namespace vipsodom::cli {

bool parseArguments(const std::string& command_name, const std::string& usage,
                    po::options_description& options,
                    const po::positional_options_description& positional,
                    const std::vector<std::string>& args, po::variables_map& vm) {
  options.add_options()("help,h", "show this help");
  const po::parsed_options parsed =
      po::command_line_parser(args).options(options).positional(positional).run();
  po::store(parsed, vm);
  // Boost parses "-1" into an unsigned option as 2^64 - 1 (a seed that silently wraps).
  for (const po::option& option : parsed.options) {
    if (!vm.count(option.string_key)) continue;
    const std::type_info& type = vm[option.string_key].value().type();
    const bool is_unsigned = type == typeid(std::uint64_t) || type == typeid(unsigned) ||
                             type == typeid(unsigned long long) ||
                             type == typeid(std::vector<unsigned long long>) ||
                             type == typeid(std::vector<std::uint64_t>);
    for (const std::string& value : option.value) {
      if (is_unsigned && value.find('-') != std::string::npos)
        throw std::invalid_argument("--" + option.string_key + " '" + value +
                                    "': expected a whole number >= 0");
    }
  }
  if (vm.count("help")) {
    std::cout << "usage: vipsodom " << command_name << " " << usage << "\n\n" << options << "\n";
    return false;
  }
  po::notify(vm);
  return true;
}

}  // namespace vipsodom::cli
