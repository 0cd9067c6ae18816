// The vipsodom command-line interface: every subcommand is one CliCommand, and the list
// of all of them lives in one place (commands.cpp) so that a new subcommand is one file
// plus one line there.
#pragma once

#include <boost/program_options.hpp>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

namespace vipsodom::cli {

struct CliCommand {
  std::string name;     // e.g. "simulate"
  std::string summary;  // one line for `vipsodom --help`
  // Runs the command on its arguments (without the command name); returns the exit code.
  std::function<int(const std::vector<std::string>& args)> run;
};

// All registered subcommands, in the order `vipsodom --help` lists them.
const std::vector<CliCommand>& allCommands();

// Parses `args` against `options` (+ positional), handling `--help` for the command.
// Returns false when help was printed and the command should return 0.
// Throws boost::program_options::error on bad arguments (main() reports it).
bool parseArguments(const std::string& command_name, const std::string& usage,
                    boost::program_options::options_description& options,
                    const boost::program_options::positional_options_description& positional,
                    const std::vector<std::string>& args,
                    boost::program_options::variables_map& vm);

}  // namespace vipsodom::cli
